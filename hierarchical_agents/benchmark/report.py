"""Collect finished cells into Table IV, the outcome table and the figures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hierarchical_agents.benchmark import figures, outcomes, paper, stability, table
from hierarchical_agents.benchmark.cell import TEST_FILE, CellSpec, read_csv
from hierarchical_agents.benchmark.profiles import RULE_BASED
from hierarchical_agents.benchmark.storage import read_json, write_text
from mixed_autonomy_env.config import make_config


def write_report(
    specs: Sequence[CellSpec], out_dir: Path
) -> tuple[dict[str, Path], list[str]]:
    """Write Table IV, its improvements, the paper's beside it, outcomes, figures.

    Args:
        specs: The finished cells to report (others are skipped).
        out_dir: Output folder.

    Returns:
        The files written, by name, and one line per figure that was not
        written, saying why (an empty figure is never written).
    """
    by_seed: dict[str, dict[int, list[dict[str, float]]]] = {}
    logs: dict[str, dict[int, list[dict[str, float]]]] = {}
    trajectories: dict[str, dict[str, np.ndarray]] = {}
    selected: dict[str, dict[int, int]] = {}
    env_config: dict = {}
    train_episodes: dict[str, int] = {}
    for spec in specs:
        folder = spec.folder
        if not (folder / "result.json").exists():
            continue
        env_config = spec.env_config
        train_episodes[spec.algorithm] = (
            0 if spec.algorithm == RULE_BASED else spec.train_episodes
        )
        by_seed.setdefault(spec.algorithm, {})[spec.seed] = outcomes.with_not_entered(
            read_csv(folder / TEST_FILE)
        )
        if spec.validate_every:
            result = read_json(folder / "result.json")
            selected.setdefault(spec.algorithm, {})[spec.seed] = int(
                result["tested_episode"]
            )
        logs.setdefault(spec.algorithm, {})[spec.seed] = read_csv(
            folder / "train_episodes.csv"
        )
        if spec.algorithm not in trajectories:  # the first seed's median episode
            with np.load(folder / "median_trajectories.npz") as data:
                trajectories[spec.algorithm] = dict(data)
    tests = {
        algorithm: [row for rows in seeds.values() for row in rows]
        for algorithm, seeds in by_seed.items()
    }
    rows = table.table_rows(tests)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        "table_csv": out_dir / "table_iv.csv",
        "table_improvements_csv": out_dir / "table_iv_improvements.csv",
        "table_md": out_dir / "table_iv.md",
        "paper_csv": out_dir / "table_iv_vs_paper.csv",
        "paper_md": out_dir / "table_iv_vs_paper.md",
        "outcomes_csv": out_dir / "outcomes.csv",
        "outcomes_md": out_dir / "outcomes.md",
        "stability_csv": out_dir / "training_stability.csv",
        "stability_md": out_dir / "training_stability.md",
    }
    write_text(files["table_csv"], table.to_csv(rows))
    write_text(
        files["table_improvements_csv"],
        table.improvements_to_csv(table.improvement_rows(rows)),
    )
    write_text(files["table_md"], table.to_markdown(rows))
    outcome_rows = outcomes.outcome_rows(by_seed, selected, RULE_BASED)
    success_per_seed = {r["algorithm"]: r["success_per_seed"] for r in outcome_rows}
    beside_paper = paper.comparison_rows(
        rows, {a: len(s) for a, s in success_per_seed.items()}, train_episodes
    )
    write_text(files["paper_csv"], paper.to_csv(beside_paper))
    write_text(files["paper_md"], paper.to_markdown(beside_paper))
    write_text(files["outcomes_csv"], outcomes.to_csv(outcome_rows))
    write_text(files["outcomes_md"], outcomes.to_markdown(outcome_rows, RULE_BASED))
    stability_rows = stability.stability_rows(logs)
    write_text(files["stability_csv"], stability.to_csv(stability_rows))
    write_text(files["stability_md"], stability.to_markdown(stability_rows))
    not_drawn = []
    targets = {
        "training": out_dir / "training_curves.png",
        "trajectories_3d": out_dir / "trajectories_3d.png",
        "trajectories_lanes": out_dir / "trajectories_lanes.png",
        "success_beside_paper": out_dir / "success_beside_paper.png",
    }
    drawn = {
        "training": figures.training_curves(
            {a: list(seeds.values()) for a, seeds in logs.items()},
            out_dir / "training_curves.png",
        ),
        "trajectories_3d": figures.trajectories_3d(
            trajectories, out_dir / "trajectories_3d.png"
        ),
        "trajectories_lanes": figures.trajectories_by_lane(
            trajectories,
            out_dir / "trajectories_lanes.png",
            make_config(env_config),
        ),
        "success_beside_paper": figures.success_beside_paper(
            success_per_seed, train_episodes, out_dir / "success_beside_paper.png"
        ),
    }
    reasons = {
        "training": "no training episodes (only the rule-based row finished)",
        "trajectories_3d": figures.NOT_DRAWN,
        "trajectories_lanes": figures.NOT_DRAWN,
        "success_beside_paper": "no finished cell",
    }
    for name, path in drawn.items():
        if path is None:  # an older figure must not pass for this report's
            targets[name].unlink(missing_ok=True)
            not_drawn.append(f"{name}: not drawn, {reasons[name]}")
        else:
            files[name] = path
    return files, not_drawn
