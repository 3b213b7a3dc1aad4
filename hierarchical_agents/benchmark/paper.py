"""The paper's Table IV beside a run's: what it reports against what ran here.

The paper trains every algorithm for 1000 episodes; Table III lists 5 seeds.
Its Table IV (§VI-B) gives μ and σ per algorithm of six metrics; only the
success rate and N_braking are set beside the run's here: the paper does not
state the units of T_travel and Energy, and its reward columns are left out.
A run's budget (seeds × training episodes, test episodes per seed) is printed
with it, so that a quick run is not read as the paper's.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from hierarchical_agents.benchmark.profiles import PAPER_EPISODES, RULE_BASED

PAPER_SEEDS = 5
"""Seeds per algorithm in the paper (Table III)."""


class PaperRow(NamedTuple):
    """One algorithm's row of the paper's Table IV.

    Attributes:
        success_mean: μ of p_success [fraction].
        success_std: σ of p_success [fraction].
        braking_mean: μ of N_braking [brakings per trip].
        braking_std: σ of N_braking [brakings per trip].
    """

    success_mean: float
    success_std: float
    braking_mean: float
    braking_std: float


PAPER_TABLE_IV: dict[str, PaperRow] = {
    "D3QN": PaperRow(0.104, 0.098, 7.560, 1.215),
    "PAH-DNN": PaperRow(0.136, 0.135, 5.920, 1.383),
    "PAH-GCN": PaperRow(0.208, 0.132, 5.160, 0.967),
    "PAH-GAT": PaperRow(0.544, 0.223, 3.360, 0.889),
    "PAH-MLGCN": PaperRow(0.744, 0.174, 2.320, 0.733),
    "PAH-MLGAT": PaperRow(0.952, 0.085, 1.320, 0.835),
}
"""The paper's Table IV, success and braking columns, by algorithm."""

COLUMNS = (
    "algorithm",
    "paper_success_mean",
    "paper_success_std",
    "success_mean",
    "success_std",
    "success_difference",
    "paper_braking_mean",
    "braking_mean",
    "seeds",
    "train_episodes",
    "test_episodes_per_seed",
)
"""Columns of the CSV; shares and the difference in fractions."""


def comparison_rows(
    table_rows: Sequence[Mapping],
    n_seeds: Mapping[str, int],
    train_episodes: Mapping[str, int],
) -> list[dict]:
    """The run's success and braking beside the paper's, one row per algorithm.

    Args:
        table_rows: Rows of :func:`hierarchical_agents.benchmark.table.table_rows`
            (``episodes`` counts the test episodes of every seed together).
        n_seeds: The number of seeds each algorithm's rows cover.
        train_episodes: Training episodes per cell of each algorithm (0 for
            the rule-based driver).

    Returns:
        Rows with the keys of :data:`COLUMNS`; the paper's values and the
        difference are NaN for an algorithm the paper does not have (the
        rule-based driver).

    Raises:
        ValueError: If an algorithm has no seeds.
    """
    nan = float("nan")
    rows = []
    for row in table_rows:
        name = row["algorithm"]
        seeds = n_seeds.get(name, 0)
        if seeds == 0:
            raise ValueError(f"{name}: no seeds given for its table row")
        paper = PAPER_TABLE_IV.get(name, PaperRow(nan, nan, nan, nan))
        success = row["success_rate_mean"]
        rows.append(
            {
                "algorithm": name,
                "paper_success_mean": paper.success_mean,
                "paper_success_std": paper.success_std,
                "success_mean": success,
                "success_std": row["success_rate_std"],
                "success_difference": success - paper.success_mean,
                "paper_braking_mean": paper.braking_mean,
                "braking_mean": row["n_braking_exited_mean"],
                "seeds": seeds,
                "train_episodes": train_episodes[name],
                "test_episodes_per_seed": row["episodes"] / seeds,
            }
        )
    return rows


def to_csv(rows: Sequence[Mapping]) -> str:
    """The comparison as CSV, shares and differences as fractions."""
    buffer = io.StringIO()
    buffer.write(",".join(COLUMNS) + "\n")
    for row in rows:
        cells = [row["algorithm"]] + [f"{row[c]:.6g}" for c in COLUMNS[1:]]
        buffer.write(",".join(cells) + "\n")
    return buffer.getvalue()


def to_markdown(rows: Sequence[Mapping]) -> str:
    """The comparison as Markdown, with each side's budget."""
    lines = [
        "| Algorithm | paper p_success μ (σ) | here p_success μ (σ) | here − paper "
        "[points] | paper N_braking μ | here N_braking μ | here: seeds × training "
        "episodes, test episodes per seed |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        name = row["algorithm"]
        learned = name != RULE_BASED
        trained = f"× {row['train_episodes']}" if learned else "(not trained)"
        cells = [
            f"{RULE_BASED} (not learned, not in the paper)" if not learned else name,
            _share(row["paper_success_mean"], row["paper_success_std"]),
            _share(row["success_mean"], row["success_std"]),
            _points(row["success_difference"]),
            _number(row["paper_braking_mean"]),
            _number(row["braking_mean"]),
            f"{row['seeds']} {trained}, {row['test_episodes_per_seed']:g}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    legend = (
        f"\nThe paper: {PAPER_EPISODES} training episodes per algorithm, "
        f"{PAPER_SEEDS} seeds (Table III), μ and σ as its Table IV prints them. "
        "Here: μ and σ over the test episodes of every seed, N_braking "
        "over the exited CAVs (as table_iv.md). A run of fewer episodes is not "
        "the paper's experiment; its difference says where the run stands, not "
        "whether the paper reproduces.\n"
    )
    return "\n".join(lines) + "\n" + legend


def _share(mean: float, std: float) -> str:
    if not np.isfinite(mean):
        return "–"
    return f"{100 * mean:.1f} % ({100 * std:.1f} %)"


def _points(difference: float) -> str:
    if not np.isfinite(difference):
        return "–"
    return f"{100 * difference + 0.0:+.1f}"  # + 0.0: no "-0.0" for a tie


def _number(value: float) -> str:
    return f"{value:.3g}" if np.isfinite(value) else "–"
