"""Two benchmark runs side by side: the same cells under two settings.

A setting is measured by running the benchmark twice, once without it and
once with it, on the same seeds (docs/experiments.md). A seed's two cells
share their test episodes, so the difference of their exit shares is free of
the episodes' own spread: what is left is the setting's effect and the
spread of training itself. :func:`compare_runs` pairs every (algorithm, seed)
cell that both output folders finished and reads from the cells'
``settings.json`` what the two runs differ in, the CPU included: on another
CPU a learner trains to another model (docs/experiments.md § "The defaults on
a third machine"), so such a pair differs in more than the setting.

With a base algorithm, every row is paired with that one row of the base run
instead (e.g. each graph row against PAH-DNN, or a learner against the
rule-based driver): the test episodes of a seed are the same for every row,
so this pairing is free of their spread too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hierarchical_agents.benchmark.cell import (
    SETTINGS_FILE,
    TEST_FILE,
    comparable_settings,
    read_csv,
)
from hierarchical_agents.benchmark.outcomes import (
    OUTCOMES,
    confidence_interval,
    seed_means,
    with_not_entered,
)
from hierarchical_agents.benchmark.profiles import ALL_ROWS
from hierarchical_agents.benchmark.storage import read_json


@dataclass
class Run:
    """The finished cells of one output folder.

    Attributes:
        folder: The output folder (``--out`` of the benchmark).
        outcomes: ``{algorithm: {seed: mean outcome shares over its test
            episodes}}`` (:func:`~hierarchical_agents.benchmark.outcomes.seed_means`).
        settings: ``{algorithm: {seed: the cell's settings.json}}``.
    """

    folder: Path
    outcomes: dict[str, dict[int, dict[str, float]]] = field(default_factory=dict)
    settings: dict[str, dict[int, dict[str, Any]]] = field(default_factory=dict)


def read_run(folder: str | Path) -> Run:
    """Every finished cell (one with ``result.json``) of a benchmark folder.

    Raises:
        ValueError: if the folder holds no finished cell, or a finished cell
            without ``settings.json`` (run before cells recorded it), whose
            settings cannot be compared.
    """
    run = Run(Path(folder))
    for cell in sorted(run.folder.glob("cells/*/seed_*")):
        if not (cell / "result.json").exists():
            continue
        if not (cell / SETTINGS_FILE).exists():
            raise ValueError(
                f"{cell} holds results without {SETTINGS_FILE} (written before "
                "settings were recorded): its settings cannot be compared"
            )
        algorithm, seed = cell.parent.name, int(cell.name.removeprefix("seed_"))
        rows = with_not_entered(read_csv(cell / TEST_FILE))
        run.outcomes.setdefault(algorithm, {})[seed] = seed_means(rows)
        run.settings.setdefault(algorithm, {})[seed] = read_json(cell / SETTINGS_FILE)
    if not run.outcomes:
        raise ValueError(f"{run.folder} holds no finished cell (cells/*/seed_*)")
    return run


def setting_differences(
    base: Mapping[str, Any], variant: Mapping[str, Any]
) -> dict[str, tuple[Any, Any]]:
    """What two cells' ``settings.json`` record differently, by dotted key.

    The seed and the git commit are left out (the seed is the pairing, a
    commit names code, not behaviour); the CPU is kept (``platform.cpu``).
    The settings are compared as a rerun's settings check compares them
    (:func:`~hierarchical_agents.benchmark.cell.comparable_settings`): a field
    that a folder recorded before the field existed lacks counts at the value
    that folder ran.

    Returns:
        ``{key: (base value, variant value)}``, sorted by key; None stands for
        a key one side does not record.
    """
    base_settings, variant_settings = comparable_settings(
        base["settings"], variant["settings"]
    )
    flat_base = _flat_settings(base, base_settings)
    flat_variant = _flat_settings(variant, variant_settings)
    return {
        k: (flat_base.get(k), flat_variant.get(k))
        for k in sorted({*flat_base, *flat_variant})
        if flat_base.get(k) != flat_variant.get(k)
    }


def _flat_settings(
    record: Mapping[str, Any], settings: Mapping[str, Any]
) -> dict[str, Any]:
    """``settings`` by dotted key without the seed, with ``record``'s CPU."""
    flat = _flatten({k: v for k, v in settings.items() if k != "seed"})
    flat["platform.cpu"] = record.get("platform", {}).get("cpu")
    return flat


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts as ``{"a.b": leaf}``; lists are leaves."""
    if not isinstance(value, dict):
        return {prefix: value}
    flat: dict[str, Any] = {}
    for k, v in value.items():
        flat.update(_flatten(v, f"{prefix}.{k}" if prefix else k))
    return flat


def compare_runs(
    base: Run,
    variant: Run,
    algorithms: Sequence[str] | None = None,
    base_algorithm: str | None = None,
) -> list[dict[str, Any]]:
    """One row per algorithm both runs finished a seed of, paired by seed.

    Args:
        base: The run without the setting (e.g. the defaults).
        variant: The run with it.
        algorithms: Rows to compare, in this order (default: the base run's
            algorithms that the variant has, in Table IV's order; with
            ``base_algorithm``, the variant run's algorithms but that one).
        base_algorithm: The base run's row that every variant row is paired
            with (default: each variant row with the same row of the base).

    Returns:
        Rows with ``algorithm``, ``base_algorithm`` (the base row it is
        paired with), ``seeds`` (both runs finished), ``base`` and
        ``variant`` (``{seed: outcome shares}``), ``diff_per_seed`` (variant
        − base exit share per seed), ``diff_mean``, ``diff_ci95`` (Student's
        t over the seeds; NaN below 2), ``base_mean``/``variant_mean`` and
        ``base_ci95``/``variant_ci95`` of the exit share over those seeds,
        ``differences``: :func:`setting_differences` of the first shared
        seed's cells, and ``commits``: the sorted git commits each run's paired
        cells ran (base, variant). An algorithm without a shared seed is left
        out.

    Raises:
        ValueError: for a requested algorithm that either run lacks, or a
            ``base_algorithm`` the base run lacks.
    """
    if base_algorithm is not None and base_algorithm not in base.outcomes:
        raise ValueError(f"{base_algorithm} has no finished cell in {base.folder}")
    order = {name: k for k, name in enumerate(ALL_ROWS)}  # Table IV's, then others
    listed = base.outcomes if base_algorithm is None else variant.outcomes
    names = list(
        algorithms
        or sorted(
            (a for a in listed if a != base_algorithm),
            key=lambda a: (order.get(a, len(order)), a),
        )
    )
    rows = []
    for algorithm in names:
        theirs = algorithm if base_algorithm is None else base_algorithm
        sides = ((base, theirs), (variant, algorithm))
        missing = [r.folder for r, name in sides if name not in r.outcomes]
        if missing:
            if algorithms:
                where = ", ".join(map(str, missing))
                raise ValueError(f"{algorithm} has no finished cell in {where}")
            continue
        ours, reference = variant.outcomes[algorithm], base.outcomes[theirs]
        seeds = sorted(set(reference) & set(ours))
        if not seeds:
            continue
        variant_exit = [ours[s]["success_rate"] for s in seeds]
        base_exit = [reference[s]["success_rate"] for s in seeds]
        diffs = [v - b for v, b in zip(variant_exit, base_exit, strict=True)]
        rows.append(
            {
                "algorithm": algorithm,
                "base_algorithm": theirs,
                "seeds": seeds,
                "base": {s: reference[s] for s in seeds},
                "variant": {s: ours[s] for s in seeds},
                "diff_per_seed": diffs,
                "diff_mean": float(np.mean(diffs)),
                "diff_ci95": confidence_interval(diffs),
                "base_mean": float(np.mean(base_exit)),
                "base_ci95": confidence_interval(base_exit),
                "variant_mean": float(np.mean(variant_exit)),
                "variant_ci95": confidence_interval(variant_exit),
                "differences": setting_differences(
                    base.settings[theirs][seeds[0]],
                    variant.settings[algorithm][seeds[0]],
                ),
                "commits": tuple(
                    sorted({r.settings[name][s].get("git_commit") or "" for s in seeds})
                    for r, name in sides
                ),
            }
        )
    return rows


def pooled_difference(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The variant − base exit share over every paired cell of every row.

    Pools cells of different algorithms as if exchangeable: a summary of how
    often and how far the setting moves a cell, not a test of any one row.

    Returns:
        ``cells``, ``below`` (cells whose variant exits less), ``mean`` and
        ``ci95`` (Student's t over the cells).
    """
    diffs = [d for row in rows for d in row["diff_per_seed"]]
    return {
        "cells": len(diffs),
        "below": sum(d < 0 for d in diffs),
        "mean": float(np.mean(diffs)) if diffs else float("nan"),
        "ci95": confidence_interval(diffs),
    }


def to_markdown(rows: Sequence[Mapping[str, Any]], base: str, variant: str) -> str:
    """The comparison as Markdown: the settings that differ, then a table.

    Shares in %, differences in points. Each seed's cell reads ``exit /
    crash / missed exit / timeout``.
    """
    if not rows:
        return f"{base} and {variant} have no finished cell of one seed in common.\n"
    lines = [f"base: {base}", f"variant: {variant}", ""]
    lines += _difference_lines(rows)
    head = [
        "Algorithm",
        "seed: base exit / crash / missed / timeout",
        "seed: variant exit / crash / missed / timeout",
        "base exit ± 95 % CI",
        "variant exit ± 95 % CI",
        "variant − base per seed [points]",
        "variant − base ± 95 % CI [points]",
    ]
    lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        cells = [
            _label(row),
            _per_seed(row["base"]),
            _per_seed(row["variant"]),
            _mean(row["base_mean"], row["base_ci95"]),
            _mean(row["variant_mean"], row["variant_ci95"]),
            ", ".join(
                f"{s}: {100 * d:+.1f}"
                for s, d in zip(row["seeds"], row["diff_per_seed"], strict=True)
            ),
            _mean(row["diff_mean"], row["diff_ci95"], signed=True),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    pooled = pooled_difference(rows)
    pooled_mean = _mean(pooled["mean"], pooled["ci95"], signed=True)
    lines.append(
        f"\nEvery paired cell: variant − base {pooled_mean}"
        f" points over {pooled['cells']} cells, {pooled['below']} below their base "
        "cell (cells of all rows pooled). A seed's two cells share their test "
        "episodes; intervals are Student's t over the seeds."
    )
    return "\n".join(lines) + "\n"


def _difference_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The recorded settings that differ, one line per key and algorithms."""
    by_change: dict[tuple[str, str, str], list[str]] = {}
    for row in rows:
        for key, (old, new) in row["differences"].items():
            change = (key, repr(old), repr(new))
            by_change.setdefault(change, []).append(_label(row))
    if by_change:
        lines = ["What the runs record differently (base → variant):"]
    else:
        lines = ["The runs record the same settings, CPU included."]
    for (key, old, new), algorithms in by_change.items():
        lines.append(f"- `{key}`: {old} → {new} ({', '.join(algorithms)})")
    base_commits = sorted({c for row in rows for c in row["commits"][0]})
    variant_commits = sorted({c for row in rows for c in row["commits"][1]})
    if base_commits != variant_commits:
        lines.append(
            f"\nThe runs ran at other git commits ({_commits(base_commits)} → "
            f"{_commits(variant_commits)}): a change of behaviour between them "
            "would not show in the recorded settings."
        )
    if any(key == "platform.cpu" for key, _, _ in by_change):
        lines.append(
            "\nThe CPUs differ: on another CPU a learner trains to another model, "
            "so those pairs differ in more than the settings."
        )
    return lines


def _label(row: Mapping[str, Any]) -> str:
    """The row's algorithm, and the base row it is paired with if another."""
    if row["base_algorithm"] == row["algorithm"]:
        return row["algorithm"]
    return f"{row['algorithm']} vs base {row['base_algorithm']}"


def _commits(commits: Sequence[str]) -> str:
    """Short git commits, ``unrecorded`` for a cell without one."""
    return ", ".join(c[:8] or "unrecorded" for c in commits)


def _per_seed(outcomes: Mapping[int, Mapping[str, float]]) -> str:
    """``seed: exit / crash / missed / timeout`` [%] for each seed."""
    shown = [k for k in OUTCOMES if k != "not_entered_rate"]
    return "; ".join(
        f"{s}: " + " / ".join(f"{100 * shares[k]:.1f}" for k in shown)
        for s, shares in outcomes.items()
    )


def _mean(mean: float, ci95: float, signed: bool = False) -> str:
    """``mean ± ci`` in % (points when ``signed``); the mean alone for one seed."""
    value = round(100 * mean, 1) + 0.0  # + 0.0: no "-0.0" for a rounded-off -1e-15
    text = f"{value:+.1f}" if signed else f"{value:.1f}"
    if np.isfinite(ci95):
        text += f" ± {100 * ci95:.1f}"
    return text if signed else text + " %"
