"""Collect finished cells into Table IV and the figures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hierarchical_agents.benchmark import figures, outcomes, table
from hierarchical_agents.benchmark.cell import CellSpec, read_csv
from hierarchical_agents.benchmark.storage import write_text


def write_report(specs: Sequence[CellSpec], out_dir: Path) -> dict[str, Path]:
    """Write Table IV, the outcome table (CSV, Markdown) and every figure.

    Returns:
        The files written, by name.
    """
    by_seed: dict[str, dict[int, list[dict[str, float]]]] = {}
    logs: dict[str, list[list[dict[str, float]]]] = {}
    trajectories: dict[str, dict[str, np.ndarray]] = {}
    for spec in specs:
        folder = spec.folder
        if not (folder / "result.json").exists():
            continue
        by_seed.setdefault(spec.algorithm, {})[spec.seed] = read_csv(
            folder / "test_episodes.csv"
        )
        logs.setdefault(spec.algorithm, []).append(
            read_csv(folder / "train_episodes.csv")
        )
        if spec.algorithm not in trajectories:  # the first seed's median episode
            with np.load(folder / "median_trajectories.npz") as data:
                trajectories[spec.algorithm] = dict(data)
    tests = {
        algorithm: [row for rows in seeds.values() for row in rows]
        for algorithm, seeds in by_seed.items()
    }
    rows = table.table_rows(table.summarise(tests))
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        "table_csv": out_dir / "table_iv.csv",
        "table_md": out_dir / "table_iv.md",
        "outcomes_csv": out_dir / "outcomes.csv",
        "outcomes_md": out_dir / "outcomes.md",
    }
    write_text(files["table_csv"], table.to_csv(rows))
    write_text(files["table_md"], table.to_markdown(rows))
    outcome_rows = outcomes.outcome_rows(by_seed)
    write_text(files["outcomes_csv"], outcomes.to_csv(outcome_rows))
    write_text(files["outcomes_md"], outcomes.to_markdown(outcome_rows))
    if logs:
        files["training"] = figures.training_curves(
            logs, out_dir / "training_curves.png"
        )
    if trajectories:
        files["trajectories_3d"] = figures.trajectories_3d(
            trajectories, out_dir / "trajectories_3d.png"
        )
        files["trajectories_lanes"] = figures.trajectories_by_lane(
            trajectories, out_dir / "trajectories_lanes.png"
        )
    return files
