"""Table IV: test metrics per algorithm, with improvements over PAH-DNN.

μ and σ are taken over every test episode of every seed of an algorithm. An
``Imp.`` row follows each graph algorithm: the relative improvement of μ and of
σ over PAH-DNN, signed so that positive is better (higher success and rewards,
fewer brakings, shorter travel, less energy; a smaller σ). The best μ of each
column is in bold, the second best underlined, as in the paper; the rule-based
reference row (not learned) is shown but not ranked.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

from hierarchical_agents.benchmark.cell import TEST_METRICS
from hierarchical_agents.benchmark.profiles import RULE_BASED

ZERO = 1e-6
"""Baseline magnitudes below this give no relative improvement (NaN)."""

BASELINE = "PAH-DNN"
"""The reference of the ``Imp.`` rows (the paper's choice)."""

HIGHER_IS_BETTER = {
    "success_rate": True,
    "n_braking": False,
    "travel_time": False,
    "energy": False,
    "reward_L": True,
    "reward_F": True,
}
HEADERS = {
    "success_rate": "p_success",
    "n_braking": "N_braking",
    "travel_time": "T_travel [s]",
    "energy": "Energy [MJ]",
    "reward_L": "L-Reward",
    "reward_F": "F-Reward",
}
IMPROVED_ALGORITHMS = ("PAH-GCN", "PAH-GAT", "PAH-MLGCN", "PAH-MLGAT")


def summarise(
    episodes: Mapping[str, Sequence[Mapping[str, float]]],
) -> dict[str, dict[str, tuple[float, float]]]:
    """μ and σ of every Table IV metric per algorithm.

    Args:
        episodes: Test-episode rows (with the keys of ``TEST_METRICS``) per
            algorithm, all seeds together.

    Returns:
        ``{algorithm: {metric: (mean, std)}}``; algorithms without rows are left
        out. An episode whose metric is NaN (no CAV it averages over) does not
        count for that metric; NaN when no episode has it.
    """
    out = {}
    for algorithm, rows in episodes.items():
        if not rows:
            continue
        out[algorithm] = {m: _mean_std([r[m] for r in rows]) for m in TEST_METRICS}
    return out


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    finite = np.asarray(values, dtype=float)
    finite = finite[~np.isnan(finite)]
    if finite.size == 0:
        return float("nan"), float("nan")
    return float(np.mean(finite)), float(np.std(finite))


def improvement(value: float, baseline: float, higher_is_better: bool) -> float:
    """Relative improvement over ``baseline`` [fraction], positive = better.

    NaN where the baseline is indistinguishable from zero (below
    :data:`ZERO`), where a ratio means nothing.
    """
    if abs(baseline) < ZERO:
        return float("nan")
    change = (value - baseline) / abs(baseline)
    return change if higher_is_better else -change


def table_rows(summary: Mapping[str, Mapping[str, tuple[float, float]]]) -> list[dict]:
    """Rows of Table IV: one per algorithm, plus Imp. rows when PAH-DNN ran."""
    rows = []
    base = summary.get(BASELINE)
    for algorithm, metrics in summary.items():
        row: dict = {"algorithm": algorithm}
        for m in TEST_METRICS:
            row[f"{m}_mean"], row[f"{m}_std"] = metrics[m]
        rows.append(row)
        if base is not None and algorithm in IMPROVED_ALGORITHMS:
            imp: dict = {"algorithm": "Imp."}
            for m in TEST_METRICS:
                imp[f"{m}_mean"] = improvement(
                    metrics[m][0], base[m][0], HIGHER_IS_BETTER[m]
                )
                imp[f"{m}_std"] = improvement(metrics[m][1], base[m][1], False)
            rows.append(imp)
    return rows


def to_csv(rows: Sequence[Mapping]) -> str:
    """Table IV as CSV (improvements as fractions)."""
    columns = ["algorithm"] + [
        f"{m}_{s}" for m in TEST_METRICS for s in ("mean", "std")
    ]
    buffer = io.StringIO()
    buffer.write(",".join(columns) + "\n")
    for row in rows:
        cells = [str(row["algorithm"])] + [f"{row[c]:.6g}" for c in columns[1:]]
        buffer.write(",".join(cells) + "\n")
    return buffer.getvalue()


def _ranks(rows: Sequence[Mapping]) -> dict[tuple[str, str], int]:
    """Rank (0 best, 1 second; ties share one) of each algorithm's μ per metric."""
    ranks = {}
    algorithms = [r for r in rows if r["algorithm"] not in ("Imp.", RULE_BASED)]
    for m in TEST_METRICS:
        sign = -1.0 if HIGHER_IS_BETTER[m] else 1.0
        ranked = [r for r in algorithms if not np.isnan(r[f"{m}_mean"])]
        levels = sorted({sign * r[f"{m}_mean"] for r in ranked})
        if len(levels) < 2:
            continue  # all equal: nobody is best
        for r in ranked:
            rank = levels.index(sign * r[f"{m}_mean"])
            if rank < 2:
                ranks[(r["algorithm"], m)] = rank
    return ranks


def to_markdown(rows: Sequence[Mapping]) -> str:
    """Table IV as Markdown: μ and σ per metric, best **bold**, second <u>u</u>."""
    head = ["Algorithm"] + [
        f"{HEADERS[m]} {s}" for m in TEST_METRICS for s in ("μ", "σ")
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ranks = _ranks(rows)
    for row in rows:
        cells = [row["algorithm"]]
        if row["algorithm"] == RULE_BASED:
            cells = [f"{RULE_BASED} (not learned)"]
        for m in TEST_METRICS:
            mean, std = row[f"{m}_mean"], row[f"{m}_std"]
            if row["algorithm"] == "Imp.":
                cells += [_percent(mean), _percent(std)]
                continue
            text = f"{100 * mean:.2f}%" if m == "success_rate" else f"{mean:.4g}"
            rank = ranks.get((row["algorithm"], m))
            text = (
                f"**{text}**" if rank == 0 else f"<u>{text}</u>" if rank == 1 else text
            )
            cells += [text, f"{std:.4g}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _percent(fraction: float) -> str:
    return "–" if not np.isfinite(fraction) else f"{100 * fraction:+.2f}%"
