"""``python benchmarks/run_baselines.py`` / ``mixed-autonomy benchmark``.

Trains every algorithm × seed of a profile, tests each trained model on greedy
episodes with seeds disjoint from training, then writes Table IV (CSV and
Markdown) and the figures into ``--out`` and prints the table. Rerunning the
same command skips finished cells and resumes unfinished ones from their last
checkpoint; a failing cell is reported with its error while the others finish
(the exit status is then 1).
"""

from __future__ import annotations

import argparse
import ast
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from hierarchical_agents.benchmark.backends import BACKENDS, default_workers, runner
from hierarchical_agents.benchmark.cell import CellSpec
from hierarchical_agents.benchmark.profiles import (
    ALL_ROWS,
    PROFILES,
    RULE_BASED,
    exploration_overrides,
    get_profile,
)
from hierarchical_agents.benchmark.report import write_report


def build_parser() -> argparse.ArgumentParser:
    """The benchmark's command-line options."""
    p = argparse.ArgumentParser(
        prog="run_baselines",
        description="Train and test Table II's algorithms; print Table IV.",
    )
    p.add_argument("--profile", choices=list(PROFILES), default="smoke")
    p.add_argument(
        "--algos",
        nargs="+",
        choices=ALL_ROWS,
        help=f"default: the six algorithms and {RULE_BASED!r} (not learned)",
    )
    p.add_argument("--seeds", nargs="+", type=int, help="default: the profile's")
    p.add_argument("--out", type=Path, help="output folder (default results/<profile>)")
    p.add_argument("--train-episodes", type=int, help="override the profile's budget")
    p.add_argument("--test-episodes", type=int, help="override the profile's 10")
    p.add_argument("--checkpoint-every", type=int, help="episodes between checkpoints")
    p.add_argument("--backend", choices=BACKENDS, default="local")
    p.add_argument("--address", help="Ray cluster address (default: local Ray)")
    p.add_argument(
        "--workers",
        type=int,
        help=f"local processes (default: cores = {default_workers()})",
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
    return p


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_assignments(
    items: Sequence[str], what: str
) -> list[tuple[str | None, list[str], Any]]:
    """Parse ``[ALGO:]a.b=value`` items into (algorithm, key path, value).

    Raises:
        ValueError: On an item without ``=`` or with an unknown algorithm.
    """
    out = []
    for item in items:
        target, sep, value = item.partition("=")
        if not sep or not target:
            raise ValueError(f"{what} {item!r}: expected [ALGO:]KEY=VALUE")
        algorithm, colon, key = target.rpartition(":")
        if colon and algorithm not in ALL_ROWS:
            raise ValueError(f"{what} {item!r}: unknown algorithm {algorithm!r}")
        out.append((algorithm or None, key.split("."), _value(value)))
    return out


def _nested(path: list[str], value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {path[-1]: value}
    for key in reversed(path[:-1]):
        out = {key: out}
    return out


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def build_specs(args: argparse.Namespace) -> tuple[list[CellSpec], Path]:
    """The cells the arguments ask for, and the output folder."""
    profile = get_profile(args.profile)
    changes = {
        k: v
        for k, v in {
            "algorithms": tuple(args.algos) if args.algos else None,
            "seeds": tuple(args.seeds) if args.seeds else None,
            "train_episodes": args.train_episodes,
            "test_episodes": args.test_episodes,
            "checkpoint_every": args.checkpoint_every,
        }.items()
        if v is not None
    }
    profile = profile.with_changes(**changes)
    out = args.out or Path("results") / profile.name
    sets = parse_assignments(args.set, "--set")
    env_config: dict[str, Any] = {}
    for algorithm, path, value in parse_assignments(args.env, "--env"):
        if algorithm is not None:
            raise ValueError("--env applies to every cell: no ALGO: prefix")
        env_config = _merge(env_config, _nested(path, value))
    specs = []
    for algorithm in profile.algorithms:
        overrides = exploration_overrides(algorithm, profile)
        for target, path, value in sets:
            if target in (None, algorithm):
                overrides = _merge(overrides, _nested(path, value))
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
                )
            )
    return specs, out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; return the exit status (1 if any cell failed)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        specs, out = build_specs(args)
        run = runner(args.backend, args.workers, args.address)
    except ValueError as err:
        parser.error(str(err))
    start = time.perf_counter()
    print(f"{len(specs)} cells -> {out}", flush=True)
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
    files = write_report(specs, out)
    print(Path(files["table_md"]).read_text())
    print(Path(files["outcomes_md"]).read_text())
    for name, path in files.items():
        print(f"{name}: {path}")
    print(f"wall time: {time.perf_counter() - start:.0f} s")
    for result in failed:
        print(
            f"FAILED {result.algorithm} seed {result.seed}:\n{result.error}",
            file=sys.stderr,
        )
    return 1 if failed else 0
