"""``python benchmarks/run_baselines.py`` / ``mixed-autonomy benchmark``.

Trains every algorithm × seed of a profile, tests each trained model on greedy
episodes with seeds disjoint from training, then writes Table IV (CSV and
Markdown), the outcome and training-stability tables and the figures into
``--out`` and prints the tables. Rerunning the same command skips finished
cells and resumes unfinished ones from their last checkpoint; a failing cell
is reported with its error while the others finish (the exit status is then
1). A rerun that asks a cell folder for other settings than it records
(episodes, ``--set``, ``--env``, ...) is refused before anything runs (exit
status 2). The tables and the figures cover every finished cell of the folder
whose settings are those this command gives its algorithm and seed, so a run
of one algorithm keeps the others in the tables.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from tqdm.auto import tqdm

from hierarchical_agents.benchmark.backends import BACKENDS, default_workers, runner
from hierarchical_agents.benchmark.cell import (
    CellSpec,
    cell_settings,
    check_train_env,
    settings_conflict,
    settings_match,
    tested_by_older_version,
)
from hierarchical_agents.benchmark.profiles import (
    ALL_ALGORITHMS,
    ALL_ROWS,
    PROFILES,
    RULE_BASED,
    exploration_overrides,
    get_profile,
)
from hierarchical_agents.benchmark.report import write_report
from hierarchical_agents.benchmark.table import OutdatedTestError
from hierarchical_agents.cli import HelpFormatter
from hierarchical_agents.overrides import (
    env_overrides,
    merge,
    nested,
    parse_assignments,
)
from mixed_autonomy_env import __version__


def build_parser(prog: str = "run_baselines.py") -> argparse.ArgumentParser:
    """The benchmark's command-line options (``prog``: the name in --help)."""
    p = argparse.ArgumentParser(
        prog=prog,
        description="Train and test Table II's algorithms on greedy test "
        "episodes;\nprint Table IV, the paper's beside it, the outcome and "
        "training-stability tables and the figures' paths.",
        epilog="examples:\n"
        f"  {prog} --profile smoke                  # every row once, minutes\n"
        f"  {prog} --profile quick --workers 2      # 3 seeds x 100 episodes\n"
        f"  {prog} --profile quick --algos PAH-MLGAT --env route_features=True\n"
        "writes <out>/table_iv.md|csv, table_iv_vs_paper.md|csv, outcomes.md|csv, "
        "training_stability.md|csv, training_curves.png, success_beside_paper.png, "
        "trajectories_3d.png, trajectories_lanes.png and cells/<algo>/seed_<s>/",
        formatter_class=HelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    p.add_argument(
        "--profile",
        choices=list(PROFILES),
        default="smoke",
        help="budget: smoke (1 seed x 10 episodes), quick (3 x 100), "
        "paper (5 x 1000, Table III's exploration)",
    )
    p.add_argument(
        "--algos",
        nargs="+",
        choices=ALL_ROWS,
        help=f"rows to run (default: the six algorithms and {RULE_BASED!r}, "
        "not learned)",
    )
    p.add_argument(
        "--seeds", nargs="+", type=int, help="training seeds (default: the profile's)"
    )
    p.add_argument(
        "--out", type=Path, help="output folder (default: results/<profile>)"
    )
    p.add_argument(
        "--train-episodes",
        type=int,
        help="training episodes per cell (default: the profile's)",
    )
    p.add_argument(
        "--test-episodes",
        type=int,
        help="greedy test episodes per cell (default: the profile's, 10)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=int,
        help="episodes between resumable checkpoints (default: the profile's)",
    )
    p.add_argument(
        "--validate-every",
        type=int,
        help="validate greedily every N training episodes and test the best "
        "validated model (SB3 EvalCallback's best_model); 0: test the final "
        "model (default: the profile's)",
    )
    p.add_argument(
        "--validate-episodes",
        type=int,
        help="greedy episodes per validation, on seeds of their own "
        "(default: the profile's, 10)",
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: a process pool on this machine; ray: Ray tasks",
    )
    p.add_argument("--address", help="Ray cluster address (default: local Ray)")
    p.add_argument(
        "--workers",
        type=int,
        default=default_workers(),
        help="local processes, one cell each (default: the cores here, %(default)s)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="[ALGO:]KEY=VALUE",
        help="algorithm constructor override, e.g. lane.learning_rate=1e-3 or "
        "PAH-GAT:follow.batch_size=32 (repeatable)",
    )
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env config override for every cell, e.g. episode_seconds=60",
    )
    p.add_argument(
        "--train-env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env config override of the training episodes only, over --env; "
        "validation and tests keep --env's env (e.g. cav_safe_braking=5.0); "
        "it may not change the observation or action space",
    )
    return p


def build_specs(
    args: argparse.Namespace,
    algorithms: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
) -> tuple[list[CellSpec], Path]:
    """The cells the arguments ask for, and the output folder.

    Args:
        args: Parsed options.
        algorithms: Build the cells of these rows instead of ``--algos``'.
        seeds: Build the cells of these seeds instead of ``--seeds``'.
    """
    profile = get_profile(args.profile)
    algorithms = algorithms or args.algos
    seeds = seeds or args.seeds
    changes = {
        k: v
        for k, v in {
            "algorithms": tuple(algorithms) if algorithms else None,
            "seeds": tuple(seeds) if seeds else None,
            "train_episodes": args.train_episodes,
            "test_episodes": args.test_episodes,
            "checkpoint_every": args.checkpoint_every,
            "validate_every": args.validate_every,
            "validate_episodes": args.validate_episodes,
        }.items()
        if v is not None
    }
    profile = profile.with_changes(**changes)
    out = args.out or Path("results") / profile.name
    # The rule-based row has no learner: no --set prefix of its own.
    sets = parse_assignments(args.set, "--set", ALL_ALGORITHMS)
    env_config = env_overrides(args.env)
    train_env_config = env_overrides(args.train_env)
    specs = []
    for algorithm in profile.algorithms:
        # the rule-based row is not trained: no hyperparameters, no training
        # env and nothing to select
        trains_nothing = algorithm == RULE_BASED
        overrides = exploration_overrides(algorithm, profile)
        for target, path, value in sets:
            if target in (None, algorithm) and not trains_nothing:
                overrides = merge(overrides, nested(path, value))
        for seed in profile.seeds:
            specs.append(
                CellSpec(
                    algorithm=algorithm,
                    seed=seed,
                    out_dir=str(out),
                    train_episodes=profile.train_episodes,
                    test_episodes=profile.test_episodes,
                    checkpoint_every=profile.checkpoint_every,
                    overrides=overrides,
                    env_config=env_config,
                    train_env_config={} if trains_nothing else train_env_config,
                    validate_every=0 if trains_nothing else profile.validate_every,
                    validate_episodes=profile.validate_episodes,
                )
            )
    return specs, out


def finished_cells(out: Path) -> list[tuple[str, int]]:
    """(algorithm, seed) of every finished cell in an output folder."""
    cells = []
    for result in sorted((out / "cells").glob("*/seed_*/result.json")):
        algorithm, seed = result.parent.parent.name, result.parent.name[5:]
        if algorithm in ALL_ROWS and seed.isdigit():
            cells.append((algorithm, int(seed)))
    return cells


def report_specs(
    args: argparse.Namespace, out: Path
) -> tuple[list[CellSpec], list[CellSpec]]:
    """The finished cells of ``out`` that these arguments would have produced.

    Returns:
        (matching, other): cells whose recorded settings are those the
        arguments give their algorithm and seed, in Table II's order, and the
        finished cells recorded with other settings (left out of the report).
    """
    matching, other = [], []
    cells = finished_cells(out)
    for algorithm in ALL_ROWS:
        for seed in sorted(s for a, s in cells if a == algorithm):
            (spec,), _ = build_specs(args, [algorithm], [seed])
            (matching if settings_match(spec) else other).append(spec)
    return matching, other


def main(argv: Sequence[str] | None = None, prog: str = "run_baselines.py") -> int:
    """Run the benchmark; return the exit status.

    Returns:
        0 when every cell finished, 1 when a cell failed or the report
        cannot be written (a cell tested by an older version), 2 when a cell
        folder records other settings than asked (nothing is run then).
    """
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    try:
        specs, out = build_specs(args)
        for spec in specs:
            cell_settings(spec)  # raises on an unknown hyperparameter key
            check_train_env(spec)
        run = runner(args.backend, args.workers, args.address)
    except ValueError as err:
        parser.error(str(err))
    conflicts = [c for c in map(settings_conflict, specs) if c is not None]
    if conflicts:
        print("refused, nothing was run:", *conflicts, sep="\n", file=sys.stderr)
        return 2
    start = time.perf_counter()
    reused = sum(
        (s.folder / "result.json").exists()
        and settings_match(s)
        and not tested_by_older_version(s)
        for s in specs
    )
    print(
        f"{len(specs)} cells -> {out}"
        + (f" (reused {reused} finished cells)" if reused else ""),
        flush=True,
    )
    failed = []
    with tqdm(total=len(specs), unit="cell", dynamic_ncols=True) as bar:
        for result in run(specs):
            bar.update(1)
            line = (
                f"{result.algorithm} seed {result.seed}: {result.status}"
                f" ({result.train_episodes} episodes, {result.train_seconds:.0f} s"
                f" training, {result.test_seconds:.0f} s testing"
                + (
                    f", resumed at episode {result.resumed_from}"
                    if result.resumed_from
                    else ""
                )
                + ")"
            )
            if result.status != "done":
                failed.append(result)
                line += "\n" + result.error.strip().splitlines()[-1]
            tqdm.write(line)
    matching, other = report_specs(args, out)
    if other:
        print(
            f"left out of the report: {len(other)} finished cells of {out} "
            "recorded with other settings",
            flush=True,
        )
    try:
        files, not_drawn = write_report(matching, out)
    except OutdatedTestError as err:
        print(f"report not written: {err}", file=sys.stderr)
        return 1
    print(Path(files["table_md"]).read_text())
    print(Path(files["paper_md"]).read_text())
    print(Path(files["outcomes_md"]).read_text())
    print(Path(files["stability_md"]).read_text())
    for name, path in files.items():
        print(f"{name}: {path}")
    for line in not_drawn:
        print(line)
    print(f"wall time: {time.perf_counter() - start:.0f} s")
    for result in failed:
        print(
            f"FAILED {result.algorithm} seed {result.seed}:\n{result.error}",
            file=sys.stderr,
        )
    return 1 if failed else 0
