"""Test outcomes per algorithm and seed, with a confidence interval over seeds.

Table IV averages over all test episodes; this table says what happened to the
CAVs (exited, crashed, missed the exit, timed out) seed by seed, so a reader
sees the spread between training runs. The success rate's 95 % confidence
interval is Student's t over the per-seed means (``n_seeds − 1`` degrees of
freedom): with 3 seeds it is wide, and the table says so by printing it.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

OUTCOMES = ("success_rate", "crash_rate", "missed_exit_rate", "timeout_rate")
"""Per-episode outcome shares of the M CAVs (``info["metrics"]`` keys)."""
HEADERS = {
    "success_rate": "exit",
    "crash_rate": "crash",
    "missed_exit_rate": "missed exit",
    "timeout_rate": "timeout",
}


def seed_means(rows: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Mean of each outcome share over one seed's test episodes."""
    return {k: float(np.mean([r[k] for r in rows])) for k in OUTCOMES}


def confidence_interval(values: Sequence[float], level: float = 0.95) -> float:
    """Half-width of Student's t interval of the mean (NaN below 2 values)."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float("nan")
    t = stats.t.ppf(0.5 + level / 2, len(values) - 1)
    return float(t * values.std(ddof=1) / np.sqrt(len(values)))


def outcome_rows(
    tests: Mapping[str, Mapping[int, Sequence[Mapping[str, float]]]],
    selected: Mapping[str, Mapping[int, int]] | None = None,
) -> list[dict]:
    """One row per algorithm: per-seed success, its mean and CI, outcome shares.

    Args:
        tests: ``{algorithm: {seed: test-episode rows}}``.
        selected: ``{algorithm: {seed: training episodes of the tested
            model}}`` for the cells that tested a validation-selected model
            (the others tested their final model).

    Returns:
        Rows with ``algorithm``, ``seeds``, ``per_seed`` (each seed's
        :func:`seed_means`), ``success_per_seed``, ``success_mean``,
        ``success_ci95``, the mean of each outcome share over the seeds
        (``crash_rate``, ...) and ``selected_per_seed`` (the tested model's
        episodes, None for a final model).
    """
    selected = selected or {}
    rows = []
    for algorithm, by_seed in tests.items():
        seeds = sorted(by_seed)
        chosen = selected.get(algorithm, {})
        means = [seed_means(by_seed[s]) for s in seeds]
        success = [m["success_rate"] for m in means]
        row: dict = {
            "algorithm": algorithm,
            "seeds": seeds,
            "per_seed": means,
            "success_per_seed": success,
            "success_mean": float(np.mean(success)),
            "success_ci95": confidence_interval(success),
            "selected_per_seed": [chosen.get(s) for s in seeds],
        }
        for key in OUTCOMES:
            row[key] = float(np.mean([m[key] for m in means]))
        rows.append(row)
    return rows


def _selected(row: Mapping) -> str:
    """``seed: episode`` of the validation-selected models, or ``–``.

    ``–``: no selection (final models, or the rule-based row: not trained).
    """
    pairs = [
        f"{s}: {e}"
        for s, e in zip(row["seeds"], row["selected_per_seed"], strict=True)
        if e is not None
    ]
    return ", ".join(pairs) if pairs else "–"


def to_markdown(rows: Sequence[Mapping]) -> str:
    """The outcome table as Markdown (shares in %).

    When a cell tested a validation-selected model, a last column names the
    training episodes of each seed's tested model.
    """
    with_selection = any(
        e is not None for row in rows for e in row["selected_per_seed"]
    )
    head = ["Algorithm", "exit per seed", "exit mean ± 95 % CI"] + [
        HEADERS[k] for k in OUTCOMES[1:]
    ]
    if with_selection:
        head.append("tested model [episode]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        per_seed = ", ".join(
            f"{s}: {100 * v:.0f}"
            for s, v in zip(row["seeds"], row["success_per_seed"], strict=True)
        )
        ci = row["success_ci95"]
        mean = f"{100 * row['success_mean']:.1f}"
        mean += f" ± {100 * ci:.1f} %" if np.isfinite(ci) else " % (1 seed)"
        cells = [row["algorithm"], per_seed, mean] + [
            f"{100 * row[k]:.1f} %" for k in OUTCOMES[1:]
        ]
        if with_selection:
            cells.append(_selected(row))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def to_csv(rows: Sequence[Mapping]) -> str:
    """The outcome shares as CSV, one line per algorithm and seed.

    ``tested_episode`` is the training episodes of a validation-selected
    tested model, empty for a final model.
    """
    buffer = io.StringIO()
    buffer.write(",".join(["algorithm", "seed", *OUTCOMES, "tested_episode"]) + "\n")
    for row in rows:
        for seed, means, episode in zip(
            row["seeds"], row["per_seed"], row["selected_per_seed"], strict=True
        ):
            values = [f"{means[k]:.6g}" for k in OUTCOMES]
            values.append("" if episode is None else str(episode))
            buffer.write(",".join([row["algorithm"], str(seed), *values]) + "\n")
    return buffer.getvalue()
