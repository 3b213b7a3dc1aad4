"""Test outcomes per algorithm and seed, with a confidence interval over seeds.

Table IV averages over all test episodes; this table says what happened to the
CAVs (exited, crashed, missed the exit, timed out, never entered) seed by
seed, so a reader sees the spread between training runs. The success rate's
95 % confidence interval is Student's t over the per-seed means
(``n_seeds − 1`` degrees of freedom): with 3 seeds it is wide, and the table
says so by printing it.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

from mixed_autonomy_env.metrics import OUTCOME_RATES

OUTCOMES = tuple(OUTCOME_RATES)
"""Per-episode outcome shares of the M CAVs (``info["metrics"]`` keys); they
sum to 1."""
HEADERS = {
    "success_rate": "exit",
    "crash_rate": "crash",
    "missed_exit_rate": "missed exit",
    "timeout_rate": "timeout",
    "not_entered_rate": "not entered",
}


def with_not_entered(rows: Sequence[Mapping[str, float]]) -> list[dict[str, float]]:
    """Test-episode rows with ``not_entered_rate``, derived where it is missing.

    Cells tested before the env reported it recorded the other four shares,
    and a CAV that never appeared is in none of them: its share is what they
    leave of 1.
    """
    filled = []
    for row in rows:
        row = dict(row)
        if "not_entered_rate" not in row:
            left = 1.0 - sum(row[k] for k in OUTCOMES if k != "not_entered_rate")
            row["not_entered_rate"] = max(0.0, round(left, 12))
        filled.append(row)
    return filled


def seed_means(rows: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Mean of each outcome share over one seed's test episodes."""
    return {k: float(np.mean([r[k] for r in rows])) for k in OUTCOMES}


def confidence_interval(values: Sequence[float], level: float = 0.95) -> float:
    """Half-width of Student's t interval of the mean (NaN below 2 values)."""
    # Imported here, not at module level: ``scipy.stats`` takes seconds to
    # import, and every benchmark command (``--help`` included) imports this
    # module while only the table printing needs the t quantile.
    from scipy import stats

    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float("nan")
    t = stats.t.ppf(0.5 + level / 2, len(values) - 1)
    return float(t * values.std(ddof=1) / np.sqrt(len(values)))


def outcome_rows(
    tests: Mapping[str, Mapping[int, Sequence[Mapping[str, float]]]],
    selected: Mapping[str, Mapping[int, int]] | None = None,
    reference: str | None = None,
) -> list[dict]:
    """One row per algorithm: per-seed success, its mean and CI, outcome shares.

    Args:
        tests: ``{algorithm: {seed: test-episode rows}}``.
        selected: ``{algorithm: {seed: training episodes of the tested
            model}}`` for the cells that tested a validation-selected model
            (the others tested their final model).
        reference: An algorithm of ``tests`` (the rule-based row) that every
            other row is compared with, paired by seed: a seed's cells share
            their test episodes, so the difference of their exit shares is
            free of the episodes' own spread.

    Returns:
        Rows with ``algorithm``, ``seeds``, ``per_seed`` (each seed's
        :func:`seed_means`), ``success_per_seed``, ``success_mean``,
        ``success_ci95``, the mean of each outcome share over the seeds
        (``crash_rate``, ...), ``selected_per_seed`` (the tested model's
        episodes, None for a final model) and, with a reference, ``vs_reference``:
        None for the reference itself and for a row without a seed in common
        with it, else the shared ``seeds``, the ``per_seed`` differences of
        the exit share (row − reference) and their ``mean`` and ``ci95``.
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
    if reference is not None:
        theirs = next((r for r in rows if r["algorithm"] == reference), None)
        for row in rows:
            compared = theirs is not None and row is not theirs
            row["vs_reference"] = _paired(row, theirs) if compared else None
    return rows


def _success_by_seed(row: Mapping) -> dict[int, float]:
    """``{seed: exit share}`` of an outcome row."""
    return dict(zip(row["seeds"], row["success_per_seed"], strict=True))


def _paired(row: Mapping, reference: Mapping) -> dict | None:
    """The row's exit share minus the reference row's, seed by seed."""
    ours, theirs = _success_by_seed(row), _success_by_seed(reference)
    seeds = [s for s in ours if s in theirs]
    if not seeds:
        return None
    diffs = [ours[s] - theirs[s] for s in seeds]
    return {
        "seeds": seeds,
        "per_seed": diffs,
        "mean": float(np.mean(diffs)),
        "ci95": confidence_interval(diffs),
    }


def seed_count(n: int) -> str:
    """``"1 seed"``, ``"3 seeds"``: a number of seeds for a label or a cell."""
    return f"{n} seed" + ("" if n == 1 else "s")


def _versus(paired: Mapping | None) -> str:
    """``mean ± CI (n seeds)`` of a paired difference [points], or ``–``."""
    if paired is None:
        return "–"
    n = len(paired["seeds"])
    text = f"{100 * paired['mean']:+.1f}"
    if np.isfinite(paired["ci95"]):
        text += f" ± {100 * paired['ci95']:.1f}"
    return text + f" ({seed_count(n)})"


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


def to_markdown(rows: Sequence[Mapping], reference: str | None = None) -> str:
    """The outcome table as Markdown (shares in %).

    With ``reference`` (the name :func:`outcome_rows` compared the rows with)
    and a row compared, a column gives each row's exit share minus the
    reference's, paired by seed [points], with a legend under the table. When
    a cell tested a validation-selected model, a last column names the
    training episodes of each seed's tested model.
    """
    with_selection = any(
        e is not None for row in rows for e in row["selected_per_seed"]
    )
    with_reference = reference is not None and any(
        row.get("vs_reference") is not None for row in rows
    )
    head = ["Algorithm", "exit per seed", "exit mean ± 95 % CI"] + [
        HEADERS[k] for k in OUTCOMES[1:]
    ]
    if with_reference:
        head.append(f"exit − {reference} [points]")
    if with_selection:
        head.append("tested model [episode]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        per_seed = ", ".join(
            f"{s}: {100 * v:.1f}"  # 50 test episodes resolve 0.4 points
            for s, v in zip(row["seeds"], row["success_per_seed"], strict=True)
        )
        ci = row["success_ci95"]
        mean = f"{100 * row['success_mean']:.1f}"
        mean += f" ± {100 * ci:.1f} %" if np.isfinite(ci) else " % (1 seed)"
        cells = [row["algorithm"], per_seed, mean] + [
            f"{100 * row[k]:.1f} %" for k in OUTCOMES[1:]
        ]
        if with_reference:
            cells.append(_versus(row.get("vs_reference")))
        if with_selection:
            cells.append(_selected(row))
        lines.append("| " + " | ".join(cells) + " |")
    if with_reference:
        lines.append(
            f"\nexit − {reference}: each seed's exit share minus the "
            f"{reference} row's on the same test episodes, mean ± Student's t "
            "95 % interval over the seeds both rows have."
        )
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
