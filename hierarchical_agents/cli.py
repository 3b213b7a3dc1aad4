"""``mixed-autonomy`` console command: train and evaluate the Table II agents."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from stable_baselines3.common.logger import configure

from hierarchical_agents.adapter import lane_command_column, make_env
from hierarchical_agents.base import resolve_device, saved_class_name
from hierarchical_agents.callbacks import (
    EpisodeCheckpointCallback,
    ProgressBarCallback,
    StopTrainingOnEpisodes,
)
from hierarchical_agents.evaluation import TEST_SEED_BASE, evaluate
from hierarchical_agents.overrides import env_overrides, merge
from hierarchical_agents.registry import (
    ALGORITHMS,
    algorithm_env_config,
    load_algorithm,
    make_algorithm,
)
from mixed_autonomy_env import __version__
from mixed_autonomy_env.metrics import OUTCOME_RATES

EXAMPLES = """examples:
  mixed-autonomy train --algo PAH-MLGAT --episodes 1000 --seed 0 --out runs/x
      writes runs/x/model.zip, runs/x/model.replay.pkl (to resume), progress.csv,
      TensorBoard events and runs/x/checkpoints/PAH-MLGAT_<steps>_steps.zip
  mixed-autonomy train --algo PAH-MLGAT --episodes 500 --out runs/y \\
      --resume runs/x/model.zip
  mixed-autonomy evaluate --model runs/x/model.zip --episodes 10 --video ep.gif
  mixed-autonomy benchmark --profile smoke    (= benchmarks/run_baselines.py)
"""


class HelpFormatter(
    argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter
):
    """Defaults shown (unless the help says them), the examples kept on their lines."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if "default" in (action.help or "") or action.default in (None, [], False):
            return action.help
        return super()._get_help_string(action)


def env_config(base: dict, items: Sequence[str]) -> dict:
    """``base`` with the ``--env KEY=VALUE`` overrides merged in."""
    return merge(base, env_overrides(items))


def _train(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(env_config(algorithm_env_config(args.algo), args.env))
    if args.resume:
        model = load_algorithm(args.resume, env=env, device=args.device)
        expected = ALGORITHMS[args.algo].algorithm_class.__name__
        if saved_class_name(args.resume) != expected:
            raise SystemExit(f"{args.resume} was not trained with {args.algo}")
        buffer = replay_buffer_path(Path(args.resume))
        if buffer.exists():
            model.load_replay_buffer(buffer)
    else:
        model = make_algorithm(args.algo, env, seed=args.seed, device=args.device)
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


def has_display() -> bool:
    """Whether a pygame window can open (a display, or an SDL driver chosen)."""
    if os.environ.get("SDL_VIDEODRIVER"):
        return True
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True  # macOS and Windows have a display


def _evaluate(args: argparse.Namespace) -> None:
    from mixed_autonomy_env.wrappers import RecordFrames, check_video_path

    if args.render and not has_display():
        raise SystemExit(
            "--render opens a window, and there is no display here (no DISPLAY or "
            "WAYLAND_DISPLAY); use --video PATH.gif to record the episodes instead"
        )
    if args.render and args.video:
        raise SystemExit("--render and --video exclude each other: pick one")
    video = check_video_path(args.video) if args.video else None
    model = load_algorithm(args.model, device=args.device)
    # Multilevel F nodes carry a_L, basic ones do not (docs/environment.md).
    column = lane_command_column(model.observation_space)
    graph = "multilevel" if column is not None else "basic"
    config = env_config({"graph": graph}, args.env)
    render_mode = "human" if args.render else "rgb_array" if video else None
    env = make_env(config, render_mode=render_mode)
    if video is not None:
        env = RecordFrames(env)
    model.set_env(env)
    results = evaluate(
        model,
        env,
        n_episodes=args.episodes,
        seed=args.seed,
        render=args.render,
        progress_bar=True,
    )
    keys = tuple(OUTCOME_RATES)
    print("episode  seed     " + "  ".join(f"{k:>16}" for k in keys))
    for k, result in enumerate(results):
        values = "  ".join(f"{result.get(key, float('nan')):16.2f}" for key in keys)
        print(f"{k:7d}  {args.seed + k:7d}  {values}")
    summary = {
        key: _mean_of_finite([r[key] for r in results if key in r])
        for key in results[0]
    }
    print(json.dumps(summary, indent=2))
    if video is not None:
        frames = env.save_gif(video, fps=1.0 / env.unwrapped.cfg.dt)
        print(f"video: {video} ({frames} frames)")


def _mean_of_finite(values: Sequence[float]) -> float | None:
    """Mean over the episodes that have a value; None (JSON null) if none has.

    A trip metric is NaN in an episode without an exited CAV; averaging only
    NaNs would print NaN, which is not JSON, after a numpy warning.
    """
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def _add_device_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--device",
        default="cpu",
        help="torch device of the networks: cpu, cuda, cuda:N or auto (CUDA "
        "when present); a model saved on one device loads on any other",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mixed-autonomy``."""
    parser = argparse.ArgumentParser(
        prog="mixed-autonomy",
        description="Train and evaluate the algorithms of Table II on the "
        "MixedAutonomyRamp env;\nrun the benchmark that prints Table IV.",
        epilog=EXAMPLES,
        formatter_class=HelpFormatter,
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser(
        "train",
        help="train one algorithm of Table II",
        description="Train one algorithm of Table II; save the model, its replay "
        "buffer,\ncheckpoints and logs in --out.",
        formatter_class=HelpFormatter,
    )
    train.add_argument(
        "--algo", choices=list(ALGORITHMS), default="PAH-MLGAT", help="algorithm"
    )
    train.add_argument(
        "--episodes", type=int, default=1000, help="episodes to train (in this call)"
    )
    train.add_argument("--seed", type=int, default=0, help="training seed")
    train.add_argument(
        "--out",
        default="runs/train",
        help="folder for model.zip, model.replay.pkl, logs and checkpoints/",
    )
    train.add_argument(
        "--checkpoint-every",
        type=int,
        default=50,
        help="episodes between checkpoints (only the latest keeps its replay buffer)",
    )
    train.add_argument(
        "--resume",
        help="model or checkpoint zip to continue from (its replay "
        "buffer beside it is loaded when present)",
    )
    train.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env config override (repeatable), e.g. route_features=True; "
        "evaluate the model with the same",
    )
    _add_device_option(train)
    train.set_defaults(func=_train)

    ev = sub.add_parser(
        "evaluate",
        help="greedy test episodes of a saved model",
        description="Greedy test episodes of a saved model: one line per episode "
        "(seed and outcome\nshares), then the mean of every metric.",
        formatter_class=HelpFormatter,
    )
    ev.add_argument("--model", required=True, help="model zip (from train)")
    ev.add_argument("--episodes", type=int, default=10, help="test episodes")
    ev.add_argument(
        "--seed",
        type=int,
        default=TEST_SEED_BASE,
        help="seed of the first episode, episode k uses seed + k (default: the "
        "benchmark's test seeds of training seed 0, %(default)s)",
    )
    ev.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env config override, as the benchmark's (repeatable), e.g. "
        "route_features=True",
    )
    ev.add_argument(
        "--render", action="store_true", help="show the episodes in a window"
    )
    ev.add_argument(
        "--video",
        metavar="PATH.gif",
        help="record the episodes into an animated GIF (works headless)",
    )
    _add_device_option(ev)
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
    if hasattr(args, "device"):
        try:
            resolve_device(args.device)
        except (RuntimeError, ValueError) as error:  # torch: RuntimeError
            raise SystemExit(f"--device {args.device}: {error}") from None
    args.func(args)
