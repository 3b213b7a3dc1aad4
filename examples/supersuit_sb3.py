"""SuperSuit: the PettingZoo view as an SB3 VecEnv, one shared PPO policy.

Recipe: ``parallel_env(fixed_agents=True)`` (SuperSuit's vector env refuses
agents that join or leave), ``ParallelAdapter`` (flat ``Box`` observation and
``Box(-1, 1, (4,))`` action per agent; infos kept as the env returns them, so
``info["metrics"]`` is readable), then ``pettingzoo_env_to_vec_env_v1`` (each
agent one VecEnv slot) and ``concat_vec_envs_v1(base_class=
"stable_baselines3")``. SB3's ``VecMonitor`` adds ``info["episode"]``.
Padded agents (``info["padded"]``) step with zero reward; their actions are
ignored. SuperSuit 3.11's SB3 VecEnv has no ``seed()`` (SB3's ``seed=``
argument fails on it): this script seeds NumPy and torch only, and the episodes
draw fresh seeds.

    python examples/supersuit_sb3.py --timesteps 20000

tests/test_examples.py runs it at 256 steps.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import supersuit
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecMonitor

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import ParallelAdapter


class MetricsCallback(BaseCallback):
    """Collects ``info["metrics"]`` of every agent slot at episode ends."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict] = []
        self.padded_steps = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.padded_steps += bool(info.get("padded", False))
            if "metrics" in info:
                self.episodes.append(dict(info["metrics"]))
        return True


def make_vec_env(episode_seconds: float, n_cavs: int, n_copies: int):
    """SB3 VecEnv of ``n_copies`` envs × ``n_cavs`` agents."""
    config = {
        "n_cavs": n_cavs,
        "episode_seconds": episode_seconds,
        "cav_spawn_window": min(50.0, episode_seconds / 3),  # all CAVs appear
    }
    penv = mixed_autonomy_env.parallel_env(config=config, fixed_agents=True)
    penv = ParallelAdapter(penv, action="box", numeric_infos=False)
    venv = supersuit.pettingzoo_env_to_vec_env_v1(penv)
    venv = supersuit.concat_vec_envs_v1(
        venv, n_copies, num_cpus=0, base_class="stable_baselines3"
    )
    return VecMonitor(venv)


def main(argv: Sequence[str] | None = None) -> dict:
    """Train a shared PPO policy; return the model and the episodes' metrics.

    Args:
        argv: Command-line arguments (``--help``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=20_000)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--copies", type=int, default=1, help="env copies")
    parser.add_argument("--n-steps", type=int, default=256, help="per VecEnv slot")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    set_random_seed(args.seed)  # not PPO(seed=...): it calls the missing seed()
    venv = make_vec_env(args.episode_seconds, args.n_cavs, args.copies)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=64,
        policy_kwargs={"net_arch": [64, 64]},
        device="cpu",
        verbose=0,
    )
    callback = MetricsCallback()
    model.learn(total_timesteps=args.timesteps, callback=callback)
    for episode in callback.episodes[-3:]:
        print(
            f"success {episode['success_rate']:.2f}  crash {episode['crash_rate']:.2f}"
        )
    venv.close()
    return {"model": model, "episodes": callback.episodes, "callback": callback}


if __name__ == "__main__":
    main()
