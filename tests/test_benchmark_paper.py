"""The paper's Table IV beside a run's: rows, budget and formatting."""

from __future__ import annotations

import csv
import io
import math

import pytest

from hierarchical_agents.benchmark.figures import success_beside_paper
from hierarchical_agents.benchmark.paper import (
    COLUMNS,
    PAPER_TABLE_IV,
    comparison_rows,
    to_csv,
    to_markdown,
)
from hierarchical_agents.benchmark.profiles import ALL_ALGORITHMS, RULE_BASED


def _table_row(algorithm: str, success: float, braking: float, episodes: int):
    return {
        "algorithm": algorithm,
        "episodes": episodes,
        "success_rate_mean": success,
        "success_rate_std": 0.1,
        "n_braking_exited_mean": braking,
    }


def test_paper_table__one_row_per_algorithm_in_the_papers_order():
    assert set(PAPER_TABLE_IV) == set(ALL_ALGORITHMS)
    # Table IV lists the rows from D3QN to PAH-MLGAT with success rising and
    # braking falling: a row copied into the wrong place breaks the order.
    order = ["D3QN", "PAH-DNN", "PAH-GCN", "PAH-GAT", "PAH-MLGCN", "PAH-MLGAT"]
    success = [PAPER_TABLE_IV[a].success_mean for a in order]
    braking = [PAPER_TABLE_IV[a].braking_mean for a in order]
    assert success == sorted(success) and braking == sorted(braking, reverse=True)
    assert PAPER_TABLE_IV["PAH-MLGAT"].success_mean == pytest.approx(0.952)


def test_comparison_rows__difference_and_budget_per_seed():
    rows = comparison_rows(
        [
            _table_row("PAH-MLGAT", 0.9, 2.0, episodes=150),
            _table_row(RULE_BASED, 0.97, 0.0, episodes=150),
        ],
        n_seeds={"PAH-MLGAT": 3, RULE_BASED: 3},
        train_episodes={"PAH-MLGAT": 100, RULE_BASED: 0},
    )
    mlgat, rule_based = rows
    assert mlgat["success_difference"] == pytest.approx(0.9 - 0.952)
    assert (mlgat["seeds"], mlgat["train_episodes"]) == (3, 100)
    assert mlgat["test_episodes_per_seed"] == 50
    assert math.isnan(rule_based["paper_success_mean"])
    assert math.isnan(rule_based["success_difference"])
    markdown = to_markdown(rows)
    assert "| PAH-MLGAT | 95.2 % (8.5 %) | 90.0 % (10.0 %) | -5.2 | 1.32 | 2 |" in (
        markdown
    )
    assert "| 3 × 100, 50 |" in markdown
    assert "| Rule-based (not learned, not in the paper) | – |" in markdown
    assert "| 3 (not trained), 50 |" in markdown


def test_comparison_rows__refuse_an_algorithm_without_seeds():
    with pytest.raises(ValueError, match="PAH-GAT: no seeds"):
        comparison_rows(
            [_table_row("PAH-GAT", 0.5, 3.0, episodes=10)],
            n_seeds={},
            train_episodes={"PAH-GAT": 10},
        )


def test_to_csv__one_line_per_algorithm_with_every_column():
    rows = comparison_rows(
        [_table_row("D3QN", 0.1, 7.0, episodes=20)],
        n_seeds={"D3QN": 2},
        train_episodes={"D3QN": 1000},
    )
    (line,) = csv.DictReader(io.StringIO(to_csv(rows)))
    assert tuple(line) == COLUMNS
    assert line["algorithm"] == "D3QN"
    assert float(line["paper_success_mean"]) == pytest.approx(0.104)
    assert float(line["success_difference"]) == pytest.approx(0.1 - 0.104)
    assert float(line["test_episodes_per_seed"]) == 10


def test_success_figure__drawn_per_algorithm_and_not_without_one(tmp_path):
    path = tmp_path / "success.png"
    assert success_beside_paper({"PAH-GAT": []}, {"PAH-GAT": 10}, path) is None
    assert not path.exists()
    drawn = success_beside_paper(
        {"PAH-GAT": [0.5, 0.7], RULE_BASED: [0.97]},
        {"PAH-GAT": 100, RULE_BASED: 0},
        path,
    )
    assert drawn == path and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
