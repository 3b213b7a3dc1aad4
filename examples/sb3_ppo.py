"""Stock stable-baselines3 PPO on the centralised gymnasium view.

Recipe: ``FlatObservation`` (the Dict graph as one float32 ``Box``) and
``BoxAction`` (``Box(-1, 1, (4M,))``: M accelerations, then 3 lane scores per
CAV slot; docstring of ``mixed_autonomy_env.wrappers.actions``) or, with
``--action multidiscrete``, ``MultiDiscreteAction``. SB3's ``Monitor`` owns
``info["episode"]`` ({r, l, t}); the env's metrics stay in
``info["metrics"]``, and a callback logs them.

    python examples/sb3_ppo.py --timesteps 20000

A small ``--timesteps`` with ``--episode-seconds 5`` is a smoke run
(tests/test_examples.py runs it at 256 steps).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import gymnasium
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import BoxAction, FlatObservation, MultiDiscreteAction


class MetricsCallback(BaseCallback):
    """Collects ``info["metrics"]`` at each episode end and logs their means."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "metrics" in info and "episode" in info:
                self.episodes.append({**info["metrics"], **info["episode"]})
                for key in ("success_rate", "crash_rate", "energy"):
                    self.logger.record_mean(f"metrics/{key}", info["metrics"][key])
        return True


def make_env(episode_seconds: float, n_cavs: int, action: str) -> gymnasium.Env:
    """The wrapped env: flat observation, SB3 action, Monitor."""
    config = {
        "n_cavs": n_cavs,
        "episode_seconds": episode_seconds,
        "cav_spawn_window": min(50.0, episode_seconds / 3),  # all CAVs appear
    }
    env = gymnasium.make(mixed_autonomy_env.ENV_ID, config=config)
    env = FlatObservation(env)
    env = BoxAction(env) if action == "box" else MultiDiscreteAction(env)
    return Monitor(env)


def main(argv: Sequence[str] | None = None) -> dict:
    """Train PPO; return the model and the episodes' metrics.

    Args:
        argv: Command-line arguments (``--help``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=20_000)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--action", choices=("box", "multidiscrete"), default="box")
    parser.add_argument("--n-steps", type=int, default=512, help="PPO rollout")
    parser.add_argument("--hidden", type=int, default=64, help="MLP layer width")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)  # small nets: more threads only contend
    env = make_env(args.episode_seconds, args.n_cavs, args.action)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=min(64, args.n_steps),
        policy_kwargs={"net_arch": [args.hidden, args.hidden]},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    callback = MetricsCallback()
    model.learn(total_timesteps=args.timesteps, callback=callback)
    for episode in callback.episodes[-5:]:
        print(
            f"return {episode['r']:8.2f}  length {episode['l']:5d}  "
            f"success {episode['success_rate']:.2f}  crash {episode['crash_rate']:.2f}"
        )
    return {"model": model, "episodes": callback.episodes}


if __name__ == "__main__":
    main()
