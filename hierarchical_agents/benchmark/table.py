"""Table IV: test metrics per algorithm, with improvements over PAH-DNN.

Every column is a per-episode metric of the env (docs/environment.md
§ Metrics); μ and σ are taken over the test episodes of every seed of an
algorithm. The columns:

- ``p_success`` and the other outcome shares (crash, missed exit, timeout) of
  the M CAVs, so that a reader sees what the CAVs that did not exit did;
- ``N_braking``, ``T_travel``, ``Energy`` and ``N_lane`` (lane changes per
  trip, not in the paper: it tells a direct route from weaving): trip metrics
  over the *exited* CAVs only (per episode the mean over its exited CAVs;
  episodes without an exit do not count). Over all CAVs a crash would look
  like a short, cheap trip and a stall like a long one. ``trips`` is the
  number of exited trips they cover;
- ``L-Reward``, ``F-Reward``: per decision and per step, over every CAV.

An ``Imp. over PAH-DNN`` row follows each graph algorithm: the relative change
of μ against PAH-DNN, signed so that positive is better (higher success and
rewards, fewer crashes, brakings and lane changes, shorter travel, less
energy). The best μ of a column is in bold and the second best underlined, as
in the paper, with competition ranking: equal values share a rank, and two best
values leave no second. The rule-based reference row (not learned) is shown, not ranked.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

from hierarchical_agents.benchmark.outcomes import OUTCOMES
from hierarchical_agents.benchmark.profiles import RULE_BASED

ZERO = 1e-6
"""Baseline magnitudes below this give no relative improvement (NaN)."""

BASELINE = "PAH-DNN"
"""The reference of the ``Imp.`` rows (the paper's choice)."""

OUTCOME_METRICS = OUTCOMES
"""Shares of the M CAVs per outcome; only ``success_rate`` gets a σ column."""
TRIP_METRICS = (
    "n_braking_exited",
    "travel_time_exited",
    "energy_exited",
    "n_lane_changes_exited",
)
"""Trip metrics over the exited CAVs."""
REWARD_METRICS = ("reward_L", "reward_F")
TABLE_METRICS = OUTCOME_METRICS + TRIP_METRICS + REWARD_METRICS
"""Every metric of the table, in column order."""

HIGHER_IS_BETTER = {
    "success_rate": True,
    "crash_rate": False,
    "missed_exit_rate": False,
    "timeout_rate": False,
    "not_entered_rate": False,
    "n_braking_exited": False,
    "travel_time_exited": False,
    "energy_exited": False,
    "n_lane_changes_exited": False,  # f3 charges each change (comfort)
    "reward_L": True,
    "reward_F": True,
}
HEADERS = {
    "success_rate": "p_success",
    "crash_rate": "crash",
    "missed_exit_rate": "missed",
    "timeout_rate": "timeout",
    "not_entered_rate": "not entered",
    "n_braking_exited": "N_braking",
    "travel_time_exited": "T_travel [s]",
    "energy_exited": "Energy [MJ]",
    "n_lane_changes_exited": "N_lane",
    "reward_L": "L-Reward",
    "reward_F": "F-Reward",
}
SHARES = frozenset(OUTCOME_METRICS)
"""Columns printed in percent."""
WITH_STD = ("success_rate", *TRIP_METRICS, *REWARD_METRICS)
"""Columns with a σ beside μ in the Markdown table."""
IMPROVED_ALGORITHMS = ("PAH-GCN", "PAH-GAT", "PAH-MLGCN", "PAH-MLGAT")


class OutdatedTestError(ValueError):
    """Test episodes lack a metric of the table (tested by an older version)."""


def table_rows(
    episodes: Mapping[str, Sequence[Mapping[str, float]]],
) -> list[dict]:
    """One row per algorithm: μ and σ of every metric, episodes and trips.

    Args:
        episodes: Test-episode rows (the env's metrics, see
            :data:`TABLE_METRICS` and ``n_exited``) per algorithm, all seeds
            together. Algorithms without rows are left out.

    Returns:
        Rows with ``algorithm``, ``episodes``, ``trips`` (exited CAVs) and
        ``<metric>_mean``, ``<metric>_std``. An episode whose metric is NaN (no
        CAV it averages over) does not count for that metric; NaN when none has
        it.

    Raises:
        OutdatedTestError: If a row lacks a metric (a cell tested by an older
            version, before one of the table's metrics existed).
    """
    rows = []
    for algorithm, episode_rows in episodes.items():
        if not episode_rows:
            continue
        missing = sorted({*TABLE_METRICS, "n_exited"} - set(episode_rows[0]))
        if missing:
            raise OutdatedTestError(
                f"{algorithm}: test episodes lack {missing} (tested by an older "
                "version); rerun the benchmark with that algorithm and seed to "
                "test its model again (it is not retrained)"
            )
        row: dict = {
            "algorithm": algorithm,
            "episodes": len(episode_rows),
            "trips": int(sum(r["n_exited"] for r in episode_rows)),
        }
        for m in TABLE_METRICS:
            row[f"{m}_mean"], row[f"{m}_std"] = _mean_std([r[m] for r in episode_rows])
        rows.append(row)
    return rows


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


def improvement_rows(rows: Sequence[Mapping]) -> list[dict]:
    """Improvement of μ over PAH-DNN per graph algorithm; [] without PAH-DNN.

    Returns:
        Rows with ``algorithm``, ``baseline`` and one improvement [fraction]
        per metric of :data:`TABLE_METRICS`.
    """
    base = next((r for r in rows if r["algorithm"] == BASELINE), None)
    if base is None:
        return []
    out = []
    for row in rows:
        if row["algorithm"] not in IMPROVED_ALGORITHMS:
            continue
        imp: dict = {"algorithm": row["algorithm"], "baseline": BASELINE}
        for m in TABLE_METRICS:
            imp[m] = improvement(
                row[f"{m}_mean"], base[f"{m}_mean"], HIGHER_IS_BETTER[m]
            )
        out.append(imp)
    return out


def to_csv(rows: Sequence[Mapping]) -> str:
    """Table IV as CSV: one line per algorithm, shares as fractions."""
    columns = ["algorithm", "episodes", "trips"] + [
        f"{m}_{s}" for m in TABLE_METRICS for s in ("mean", "std")
    ]
    buffer = io.StringIO()
    buffer.write(",".join(columns) + "\n")
    for row in rows:
        cells = [str(row["algorithm"]), str(row["episodes"]), str(row["trips"])]
        cells += [f"{row[c]:.6g}" for c in columns[3:]]
        buffer.write(",".join(cells) + "\n")
    return buffer.getvalue()


def improvements_to_csv(imp_rows: Sequence[Mapping]) -> str:
    """The improvements over PAH-DNN as CSV [fractions]."""
    columns = ["algorithm", "baseline", *TABLE_METRICS]
    buffer = io.StringIO()
    buffer.write(",".join(columns) + "\n")
    for row in imp_rows:
        cells = [row["algorithm"], row["baseline"]]
        cells += [f"{row[m]:.6g}" for m in TABLE_METRICS]
        buffer.write(",".join(cells) + "\n")
    return buffer.getvalue()


def _ranks(rows: Sequence[Mapping]) -> dict[tuple[str, str], int]:
    """Competition rank (0 best) of each learned algorithm's μ per metric."""
    ranks = {}
    learned = [r for r in rows if r["algorithm"] != RULE_BASED]
    for m in TABLE_METRICS:
        sign = -1.0 if HIGHER_IS_BETTER[m] else 1.0
        values = {
            r["algorithm"]: sign * r[f"{m}_mean"]
            for r in learned
            if not np.isnan(r[f"{m}_mean"])
        }
        if len(set(values.values())) < 2:
            continue  # all equal: nobody is best
        for algorithm, value in values.items():
            ranks[(algorithm, m)] = sum(v < value for v in values.values())
    return ranks


def _format(metric: str, value: float) -> str:
    if not np.isfinite(value):
        return "–"
    return f"{100 * value:.1f}%" if metric in SHARES else f"{value:.4g}"


def to_markdown(rows: Sequence[Mapping]) -> str:
    """Table IV as Markdown: best μ **bold**, second <u>underlined</u>."""
    head = ["Algorithm"]
    for m in TABLE_METRICS:
        head.append(f"{HEADERS[m]} μ" if m in WITH_STD else HEADERS[m])
        if m in WITH_STD:
            head.append(f"{HEADERS[m]} σ")
        if m == TRIP_METRICS[-1]:
            head.append("trips")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ranks = _ranks(rows)
    improvements = {r["algorithm"]: r for r in improvement_rows(rows)}
    for row in rows:
        name = row["algorithm"]
        cells = [f"{RULE_BASED} (not learned)" if name == RULE_BASED else name]
        for m in TABLE_METRICS:
            text = _format(m, row[f"{m}_mean"])
            rank = ranks.get((name, m))
            text = (
                f"**{text}**" if rank == 0 else f"<u>{text}</u>" if rank == 1 else text
            )
            cells.append(text)
            if m in WITH_STD:
                cells.append(_format(m, row[f"{m}_std"]))
            if m == TRIP_METRICS[-1]:
                cells.append(str(row["trips"]))
        lines.append("| " + " | ".join(cells) + " |")
        if name in improvements:
            cells = [f"Imp. over {BASELINE}"]
            for m in TABLE_METRICS:
                cells.append(_percent(improvements[name][m]))
                if m in WITH_STD:
                    cells.append("")  # no improvement of a σ
                if m == TRIP_METRICS[-1]:
                    cells.append("")
            lines.append("| " + " | ".join(cells) + " |")
    legend = (
        "\nμ, σ over test episodes (all seeds). N_braking, T_travel, Energy, "
        "N_lane (lane changes per trip, not in the paper): over the exited CAVs "
        "only (per episode the mean over its exits; `trips` = exited CAV trips); "
        "L-/F-Reward over every CAV. Imp.: relative change of μ against "
        f"{BASELINE}, positive = better.\n"
    )
    return "\n".join(lines) + "\n" + legend


def _percent(fraction: float) -> str:
    if not np.isfinite(fraction):
        return "–"
    return f"{100 * fraction + 0.0:+.1f}%"  # + 0.0: no "-0.0%" for a tie
