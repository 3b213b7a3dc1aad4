"""The training-stability table: last against best sliding window per run."""

from __future__ import annotations

import pytest

from hierarchical_agents.benchmark.stability import (
    SUCCESS,
    seed_stability,
    stability_rows,
    to_csv,
    to_markdown,
    window_length,
)


def _log(success: list[float]) -> list[dict[str, float]]:
    return [{"episode": i + 1.0, SUCCESS: s} for i, s in enumerate(success)]


def test_window_length__a_tenth_of_the_run():
    assert [window_length(n) for n in (1, 9, 10, 100, 1000, 1005)] == [
        1,
        1,
        1,
        10,
        100,
        100,
    ]


def test_seed_stability__late_decline_by_hand():
    # 20 episodes, windows of 2: the best window is episodes 9-10 (1.0, 1.0),
    # the last 19-20 (0.2, 0.4).
    success = [0.0] * 8 + [1.0, 1.0] + [0.6] * 8 + [0.2, 0.4]
    result = seed_stability(_log(success))
    assert (result["episodes"], result["window"]) == (20, 2)
    assert result["best"] == pytest.approx(1.0)
    assert result["last"] == pytest.approx(0.3)
    assert result["drop"] == pytest.approx(0.7)


def test_seed_stability__a_run_still_rising_has_no_drop():
    result = seed_stability(_log([i / 30 for i in range(30)]))
    assert result["last"] == result["best"] == pytest.approx((27 + 28 + 29) / 90)
    assert result["drop"] == 0.0


def test_seed_stability__refuses_an_empty_run():
    with pytest.raises(ValueError, match="without episodes"):
        seed_stability([])


def test_stability_rows__skip_untrained_rows_and_order_seeds():
    logs = {
        "PAH-MLGAT": {1: _log([0.5, 1.0]), 0: _log([1.0, 0.0])},
        "Rule-based": {0: []},
    }
    rows = stability_rows(logs)
    assert [(r["algorithm"], r["seed"]) for r in rows] == [
        ("PAH-MLGAT", 0),
        ("PAH-MLGAT", 1),
    ]
    assert rows[0]["drop"] == pytest.approx(1.0) and rows[1]["drop"] == 0.0
    markdown = to_markdown(rows)
    assert "| PAH-MLGAT | 0 | 2 | 1 | 0.0 % | 100.0 % | 100.0 |" in markdown
    lines = to_csv(rows).splitlines()
    assert lines[0] == "algorithm,seed,episodes,window,last,best,drop"
    assert lines[2] == "PAH-MLGAT,1,2,1,1,1,0"
