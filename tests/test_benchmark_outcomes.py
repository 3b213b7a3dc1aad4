"""The outcome table: per-seed shares, means and Student's t interval."""

from __future__ import annotations

import math

import pytest

from hierarchical_agents.benchmark.outcomes import (
    confidence_interval,
    outcome_rows,
    to_csv,
    to_markdown,
    with_not_entered,
)


def _episode(success: float, crash: float, missed: float = 0.0) -> dict[str, float]:
    timeout = 1.0 - success - crash - missed
    return {
        "success_rate": success,
        "crash_rate": crash,
        "missed_exit_rate": missed,
        "timeout_rate": timeout,
        "not_entered_rate": 0.0,
    }


def test_confidence_interval__student_t_by_hand():
    # mean 0.5, sample std 0.1, n = 3: t(0.975, 2) = 4.3027 -> 4.3027·0.1/√3.
    assert confidence_interval([0.4, 0.5, 0.6]) == pytest.approx(0.248418, rel=1e-4)
    assert math.isnan(confidence_interval([0.7]))


def test_outcome_rows__per_seed_means_and_shares():
    tests = {
        "A": {
            0: [_episode(1.0, 0.0), _episode(0.6, 0.4)],  # seed mean 0.8
            1: [_episode(0.4, 0.2, 0.4)],
        },
        "B": {0: [_episode(0.2, 0.8)]},
    }
    a, b = outcome_rows(tests)
    assert a["seeds"] == [0, 1]
    assert a["success_per_seed"] == pytest.approx([0.8, 0.4])
    assert a["success_mean"] == pytest.approx(0.6)
    assert a["crash_rate"] == pytest.approx((0.2 + 0.2) / 2)
    assert a["missed_exit_rate"] == pytest.approx(0.2)
    assert a["success_ci95"] > 0.0 and math.isnan(b["success_ci95"])
    markdown = to_markdown([a, b])
    assert "| A | 0: 80.0, 1: 40.0 | 60.0 ± " in markdown
    assert "| B | 0: 20.0 | 20.0 % (1 seed) | 80.0 % |" in markdown
    lines = to_csv([a, b]).splitlines()
    assert (
        lines[0]
        == "algorithm,seed,success_rate,crash_rate,missed_exit_rate,timeout_rate,"
        "not_entered_rate,tested_episode"
    )
    assert lines[1].startswith("A,0,0.8,0.2,0,") and len(lines) == 4
    assert lines[1].endswith(",") and "tested model" not in markdown  # final models


def test_outcome_rows__name_the_validation_selected_models():
    tests = {"A": {0: [_episode(1.0, 0.0)], 1: [_episode(0.5, 0.5)]}}
    (row,) = outcome_rows(tests, {"A": {1: 700}})
    assert row["selected_per_seed"] == [None, 700]
    markdown = to_markdown([row])
    assert "tested model [episode]" in markdown and "| 1: 700 |" in markdown
    assert to_csv([row]).splitlines()[2].endswith(",700")


def test_outcome_rows__compare_each_row_with_the_reference_paired_by_seed():
    tests = {
        "A": {0: [_episode(0.9, 0.1)], 1: [_episode(0.7, 0.3)], 2: [_episode(1.0, 0)]},
        "B": {5: [_episode(0.5, 0.5)]},
        "Rule-based": {0: [_episode(1.0, 0.0)], 1: [_episode(0.8, 0.2)]},
    }
    a, b, rule = outcome_rows(tests, reference="Rule-based")
    paired = a["vs_reference"]
    assert paired["seeds"] == [0, 1]  # seed 2 has no rule-based cell
    assert paired["per_seed"] == pytest.approx([-0.1, -0.1])
    assert paired["mean"] == pytest.approx(-0.1)
    assert paired["ci95"] == pytest.approx(0.0, abs=1e-12)
    assert b["vs_reference"] is None and rule["vs_reference"] is None
    markdown = to_markdown([a, b, rule], "Rule-based")
    assert "exit − Rule-based [points]" in markdown
    assert "| -10.0 ± 0.0 (2 seeds) |" in markdown
    assert markdown.count("| – |") == 2
    assert "same test episodes" in markdown
    assert "exit − " not in to_markdown(outcome_rows(tests))  # no reference


def test_outcome_rows__without_the_reference_row_compare_nothing():
    tests = {"A": {0: [_episode(0.9, 0.1)]}}
    (row,) = outcome_rows(tests, reference="Rule-based")
    assert row["vs_reference"] is None
    assert "exit − " not in to_markdown([row], "Rule-based")


def test_with_not_entered__derives_the_share_of_rows_recorded_without_it():
    # An older cell's row: one CAV of five exited, one timed out, three never
    # appeared (a CAV stopped at the ramp's start blocked the entry).
    old = {"success_rate": 0.2, "crash_rate": 0.0, "missed_exit_rate": 0.0}
    old["timeout_rate"] = 0.2
    new = dict(_episode(0.4, 0.2), timeout_rate=0.0, not_entered_rate=0.4)
    filled = with_not_entered([old, new])
    assert filled[0]["not_entered_rate"] == pytest.approx(0.6)
    assert filled[1] == new and "not_entered_rate" not in old  # copies
    (row,) = outcome_rows({"A": {0: filled}})
    assert row["not_entered_rate"] == pytest.approx(0.5)
    assert to_markdown([row]).splitlines()[0].endswith("| timeout | not entered |")
