"""Table IV arithmetic on hand-made test episodes."""

from __future__ import annotations

import pytest

from hierarchical_agents.benchmark import table


def _episode(
    success, crash=0.0, braking=1.0, travel=60.0, energy=0.5, changes=2.0, exited=None
):
    """One test episode's metrics; trip metrics are those of the exited CAVs."""
    n_exited = round(5 * success) if exited is None else exited
    return {
        "success_rate": success,
        "crash_rate": crash,
        "missed_exit_rate": 1.0 - success - crash,
        "timeout_rate": 0.0,
        "not_entered_rate": 0.0,
        "n_exited": n_exited,
        "n_braking_exited": braking if n_exited else float("nan"),
        "travel_time_exited": travel if n_exited else float("nan"),
        "energy_exited": energy if n_exited else float("nan"),
        "n_lane_changes_exited": changes if n_exited else float("nan"),
        "reward_L": 0.1,
        "reward_F": 0.2,
    }


def test_improvement__positive_means_better_in_both_directions():
    assert table.improvement(0.6, 0.5, True) == pytest.approx(0.2)
    assert table.improvement(80.0, 100.0, False) == pytest.approx(0.2)
    assert table.improvement(1.0, 0.0, True) != table.improvement(1.0, 0.0, True)  # nan
    assert str(table.improvement(0.1, 5e-11, False)) == "nan"


def test_table_rows__outcome_columns_trip_counts_and_improvements():
    episodes = {
        "PAH-DNN": [
            _episode(0.2, crash=0.4, travel=100, changes=4.0),
            _episode(0.4, travel=120, changes=2.0),
        ],
        "PAH-MLGAT": [_episode(0.8, crash=0.2, travel=90), _episode(1.0, travel=90)],
    }
    rows = table.table_rows(episodes)
    assert [r["algorithm"] for r in rows] == ["PAH-DNN", "PAH-MLGAT"]
    dnn, mlgat = rows
    assert dnn["crash_rate_mean"] == pytest.approx(0.2)
    assert dnn["missed_exit_rate_mean"] == pytest.approx((0.4 + 0.6) / 2)
    assert (dnn["trips"], mlgat["trips"]) == (3, 9)
    assert dnn["episodes"] == 2
    (imp,) = table.improvement_rows(rows)
    assert imp["algorithm"] == "PAH-MLGAT" and imp["baseline"] == "PAH-DNN"
    assert imp["success_rate"] == pytest.approx((0.9 - 0.3) / 0.3)
    assert imp["crash_rate"] == pytest.approx(0.5)  # 0.2 -> 0.1 crashes
    assert imp["travel_time_exited"] == pytest.approx((110 - 90) / 110)
    assert imp["n_lane_changes_exited"] == pytest.approx(1 / 3)  # 3 -> 2 changes
    md = table.to_markdown(rows)
    assert "N_lane μ" in md and "**2**" in md  # fewer lane changes rank first
    assert "**90.0%**" in md and "<u>30.0%</u>" in md
    assert "| Imp. over PAH-DNN | +200.0% |  |" in md  # no improvement of σ
    assert "exited CAVs" in md  # the legend says what the trip metrics cover
    csv_text = table.to_csv(rows)
    assert "Imp." not in csv_text  # improvements have their own file
    assert csv_text.splitlines()[0].startswith("algorithm,episodes,trips,")
    imp_csv = table.improvements_to_csv([imp]).splitlines()
    assert imp_csv[0].startswith("algorithm,baseline,success_rate,crash_rate")
    assert imp_csv[1].startswith("PAH-MLGAT,PAH-DNN,2,0.5")


def test_trip_metrics__episodes_without_an_exit_do_not_count():
    episodes = {
        "PAH-DNN": [_episode(0.0, crash=1.0, travel=5.0), _episode(0.2, travel=50)],
        "PAH-GCN": [_episode(0.0, crash=1.0), _episode(0.0, crash=1.0)],
        "PAH-MLGAT": [_episode(0.4, travel=60), _episode(0.2, travel=80)],
    }
    rows = {r["algorithm"]: r for r in table.table_rows(episodes)}
    assert rows["PAH-DNN"]["travel_time_exited_mean"] == 50.0  # the crash is out
    assert rows["PAH-DNN"]["travel_time_exited_std"] == 0.0
    assert str(rows["PAH-GCN"]["travel_time_exited_mean"]) == "nan"
    assert rows["PAH-GCN"]["trips"] == 0
    md = table.to_markdown(list(rows.values()))
    assert "**50**" in md and "<u>70</u>" in md  # the NaN is not ranked


def test_ranks__ties_share_a_rank_and_leave_no_second():
    episodes = {
        "PAH-DNN": [_episode(0.8)],
        "PAH-GAT": [_episode(0.8)],
        "PAH-GCN": [_episode(0.6)],
    }
    md = table.to_markdown(table.table_rows(episodes))
    assert md.count("**80.0%**") == 2
    assert "<u>60.0%</u>" not in md and "| 60.0% |" in md


def test_rule_based_row__shown_not_ranked():
    episodes = {"PAH-DNN": [_episode(0.4)], "Rule-based": [_episode(1.0)]}
    md = table.to_markdown(table.table_rows(episodes))
    assert "| Rule-based (not learned) | 100.0% |" in md


def test_old_test_rows__refused_with_the_fix():
    old = {k: v for k, v in _episode(0.4).items() if k != "n_exited"}
    with pytest.raises(ValueError, match="n_exited.*rerun"):
        table.table_rows({"PAH-DNN": [old]})
    before_lane_changes = {
        k: v for k, v in _episode(0.4).items() if k != "n_lane_changes_exited"
    }
    with pytest.raises(ValueError, match="n_lane_changes_exited.*rerun"):
        table.table_rows({"PAH-DNN": [before_lane_changes]})
