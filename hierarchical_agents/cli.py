"""``mixed-autonomy`` console command: train and evaluate the Table II agents.

mixed-autonomy train --algo PAH-MLGAT --episodes 1000 --seed 0 --out runs/x
mixed-autonomy train --algo PAH-MLGAT --episodes 500 --resume runs/x/ckpt.zip
mixed-autonomy evaluate --model runs/x/model.zip --episodes 10 [--render]
mixed-autonomy benchmark --profile smoke ...   (= benchmarks/run_baselines.py)
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from stable_baselines3.common.logger import configure

from hierarchical_agents.adapter import lane_command_column, make_env
from hierarchical_agents.base import saved_class_name
from hierarchical_agents.callbacks import (
    EpisodeCheckpointCallback,
    ProgressBarCallback,
    StopTrainingOnEpisodes,
)
from hierarchical_agents.evaluation import evaluate
from hierarchical_agents.registry import (
    ALGORITHMS,
    algorithm_env_config,
    load_algorithm,
    make_algorithm,
)


def _train(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(algorithm_env_config(args.algo))
    if args.resume:
        model = load_algorithm(args.resume, env=env)
        expected = ALGORITHMS[args.algo].algorithm_class.__name__
        if saved_class_name(args.resume) != expected:
            raise SystemExit(f"{args.resume} was not trained with {args.algo}")
        buffer = replay_buffer_path(Path(args.resume))
        if buffer.exists():
            model.load_replay_buffer(buffer)
    else:
        model = make_algorithm(args.algo, env, seed=args.seed)
    model.set_logger(configure(str(out), ["stdout", "csv", "tensorboard"]))
    callbacks = [
        EpisodeCheckpointCallback(
            args.checkpoint_every,
            save_path=str(out / "checkpoints"),
            name_prefix=args.algo,
            save_replay_buffer=True,
        ),
        StopTrainingOnEpisodes(args.episodes),
        ProgressBarCallback(args.episodes, unit="episode"),
    ]
    model.learn(
        sys.maxsize,  # StopTrainingOnEpisodes ends the call
        callback=callbacks,
        progress_bar=False,
        reset_num_timesteps=not args.resume,
    )
    model.save(out / "model.zip")
    model.save_replay_buffer(out / "model.replay.pkl")
    print(f"saved {out / 'model.zip'}")


def replay_buffer_path(model_path: Path) -> Path:
    """The replay buffer file saved beside a model file.

    ``X_<n>_steps.zip`` (``CheckpointCallback``) → ``X_replay_buffer_<n>_steps.pkl``;
    ``model.zip`` → ``model.replay.pkl``.
    """
    match = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_path.name)
    if match:
        prefix, steps = match.groups()
        return model_path.with_name(f"{prefix}_replay_buffer_{steps}_steps.pkl")
    return model_path.with_suffix(".replay.pkl")


def _evaluate(args: argparse.Namespace) -> None:
    model = load_algorithm(args.model)
    # Multilevel F nodes carry a_L, basic ones do not (docs/environment.md).
    column = lane_command_column(model.observation_space)
    graph = "multilevel" if column is not None else "basic"
    env = make_env({"graph": graph}, render_mode="human" if args.render else None)
    model.set_env(env)
    results = evaluate(
        model,
        env,
        n_episodes=args.episodes,
        seed=args.seed,
        render=args.render,
        progress_bar=True,
    )
    summary = {
        key: float(np.mean([r[key] for r in results if key in r])) for key in results[0]
    }
    print(json.dumps(summary, indent=2))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mixed-autonomy``."""
    parser = argparse.ArgumentParser(prog="mixed-autonomy", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="train one algorithm of Table II")
    train.add_argument("--algo", choices=list(ALGORITHMS), default="PAH-MLGAT")
    train.add_argument(
        "--episodes", type=int, default=1000, help="episodes to train (in this call)"
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--out", default="runs/train")
    train.add_argument("--checkpoint-every", type=int, default=50, help="episodes")
    train.add_argument("--resume", help="checkpoint zip to continue from")
    train.set_defaults(func=_train)

    ev = sub.add_parser("evaluate", help="greedy test episodes of a saved model")
    ev.add_argument("--model", required=True)
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--seed", type=int, default=1000)
    ev.add_argument("--render", action="store_true")
    ev.set_defaults(func=_evaluate)

    bench = sub.add_parser(
        "benchmark",
        help="train and test the six algorithms, print Table IV (see --help there)",
        add_help=False,
    )
    bench.add_argument("rest", nargs=argparse.REMAINDER)  # main() hands it over
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``mixed-autonomy`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["benchmark"]:  # its own parser takes every option
        from hierarchical_agents.benchmark import main as benchmark_main

        raise SystemExit(benchmark_main(argv[1:], prog="mixed-autonomy benchmark"))
    args = build_parser().parse_args(argv)
    if getattr(args, "episodes", 1) < 1:
        raise SystemExit("--episodes must be >= 1")
    args.func(args)
