"""Stock stable-baselines3 SAC (or TD3) on the centralised gymnasium view.

Recipe: ``FlatObservation`` and ``BoxAction`` (``Box(-1, 1, (4M,))``, the
range SAC's squashed Gaussian and TD3's tanh actor produce), then gymnasium's
``RecordEpisodeStatistics``, which owns ``info["episode"]`` ({r, l, t}); the
env's metrics stay in ``info["metrics"]``.

Replay memory: one flat observation is 6105 float32 values at the defaults
(24.4 KB), and SAC keeps two per transition unless
``optimize_memory_usage`` (not combinable with timeout handling), so SB3's
default ``buffer_size`` of 1e6 would need about 49 GB. ``--buffer-size``
defaults to 20 000 transitions, about 0.98 GB.

    python examples/sb3_sac.py --timesteps 20000

tests/test_examples.py runs it at 200 steps.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import gymnasium
import torch
from gymnasium.wrappers import RecordEpisodeStatistics
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import BoxAction, FlatObservation

OBS_BYTES = 4  # float32


class MetricsCallback(BaseCallback):
    """Collects ``info["metrics"]`` with ``info["episode"]`` at episode ends."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "metrics" in info and "episode" in info:
                self.episodes.append({**info["metrics"], **info["episode"]})
                self.logger.record_mean(
                    "metrics/success_rate", info["metrics"]["success_rate"]
                )
        return True


def replay_gigabytes(env: gymnasium.Env, buffer_size: int) -> float:
    """Memory of the replay buffer's observations [GB] (obs and next obs)."""
    size = env.observation_space.shape[0]
    return 2 * OBS_BYTES * size * buffer_size / 1e9


def main(argv: Sequence[str] | None = None) -> dict:
    """Train SAC (or TD3); return the model and the episodes' metrics.

    Args:
        argv: Command-line arguments (``--help``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=("sac", "td3"), default="sac")
    parser.add_argument("--timesteps", type=int, default=20_000)
    parser.add_argument("--buffer-size", type=int, default=20_000)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--hidden", type=int, default=256, help="MLP layer width")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)  # small nets: more threads only contend
    config = {
        "n_cavs": args.n_cavs,
        "episode_seconds": args.episode_seconds,
        "cav_spawn_window": min(50.0, args.episode_seconds / 3),  # all CAVs appear
    }
    env = gymnasium.make(mixed_autonomy_env.ENV_ID, config=config)
    env = RecordEpisodeStatistics(BoxAction(FlatObservation(env)))
    print(f"replay observations: {replay_gigabytes(env, args.buffer_size):.2f} GB")
    algo = SAC if args.algo == "sac" else TD3
    model = algo(
        "MlpPolicy",
        env,
        buffer_size=args.buffer_size,
        learning_starts=args.learning_starts,
        batch_size=64,
        policy_kwargs={"net_arch": [args.hidden, args.hidden]},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    callback = MetricsCallback()
    model.learn(total_timesteps=args.timesteps, callback=callback)
    for episode in callback.episodes[-5:]:
        print(
            f"return {float(episode['r']):8.2f}  length {int(episode['l']):5d}  "
            f"success {episode['success_rate']:.2f}"
        )
    return {"model": model, "episodes": callback.episodes}


if __name__ == "__main__":
    main()
