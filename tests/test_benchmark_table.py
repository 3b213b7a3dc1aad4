"""Table IV arithmetic on hand-made test episodes."""

from __future__ import annotations

import pytest

from hierarchical_agents.benchmark import table


def _rows(success, braking, travel, energy, r_l, r_f):
    keys = table.TEST_METRICS
    return [
        dict(zip(keys, values, strict=True))
        for values in zip(success, braking, travel, energy, r_l, r_f, strict=True)
    ]


def test_improvement__positive_means_better_in_both_directions():
    assert table.improvement(0.6, 0.5, True) == pytest.approx(0.2)
    assert table.improvement(80.0, 100.0, False) == pytest.approx(0.2)
    assert table.improvement(1.0, 0.0, True) != table.improvement(1.0, 0.0, True)  # nan
    assert str(table.improvement(0.1, 5e-11, False)) == "nan"


def test_table_rows__imp_row_against_pah_dnn_and_bold_best():
    episodes = {
        "PAH-DNN": _rows(
            [0.2, 0.4], [4, 6], [100, 120], [1.0, 1.2], [0.1, 0.3], [0.2, 0.2]
        ),
        "PAH-MLGAT": _rows(
            [0.8, 1.0], [1, 1], [90, 90], [0.9, 0.9], [0.5, 0.7], [0.4, 0.4]
        ),
    }
    rows = table.table_rows(table.summarise(episodes))
    assert [r["algorithm"] for r in rows] == ["PAH-DNN", "PAH-MLGAT", "Imp."]
    imp = rows[2]
    assert imp["success_rate_mean"] == pytest.approx((0.9 - 0.3) / 0.3)
    assert imp["n_braking_mean"] == pytest.approx((5 - 1) / 5)
    assert imp["travel_time_mean"] == pytest.approx((110 - 90) / 110)
    assert imp["travel_time_std"] == pytest.approx(1.0)  # σ 10 -> 0
    md = table.to_markdown(rows)
    assert "**90.00%**" in md and "<u>30.00%</u>" in md
    assert "+200.00%" in md


def test_summarise__nan_episodes_skipped_and_nan_means_not_ranked():
    nan = float("nan")
    episodes = {
        "PAH-DNN": _rows([0.0, 0.2], [1, 1], [nan, 50], [1, 1], [0, 0], [0, 0]),
        "PAH-GCN": _rows([0.0, 0.0], [1, 1], [nan, nan], [1, 1], [0, 0], [0, 0]),
        "PAH-MLGAT": _rows([0.4, 0.2], [0, 1], [60, 80], [1, 1], [0, 0], [0, 0]),
    }
    summary = table.summarise(episodes)
    assert summary["PAH-DNN"]["travel_time"] == (50.0, 0.0)
    assert str(summary["PAH-GCN"]["travel_time"][0]) == "nan"
    md = table.to_markdown(table.table_rows(summary))
    assert "**50**" in md and "<u>70</u>" in md
