"""Tianshou: the AEC conversion of the fixed-agent view, collected to the end.

Recipe: ``parallel_env(fixed_agents=True)``, ``ParallelAdapter`` with flat
observations and a ``Discrete(3K)`` action per agent (lane action · K +
acceleration index; ``mixed_autonomy_env.wrappers.actions``), PettingZoo's
``parallel_to_aec``, then Tianshou's ``PettingZooEnv``. Tianshou ends an
episode when the agent it last stepped is done; with the default agent set
that is the first CAV to finish, with fixed agents everybody finishes together
at the real episode end. One random policy per agent (Tianshou's masked random
algorithm, all actions legal) drives a ``Collector``.

    python examples/tianshou_aec.py --episodes 2

tests/test_examples.py collects one short episode.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
from pettingzoo.utils.conversions import parallel_to_aec
from tianshou.algorithm.multiagent.marl import MARLDispatcher
from tianshou.algorithm.random import MARLRandomDiscreteMaskedOffPolicyAlgorithm
from tianshou.data import Collector, VectorReplayBuffer
from tianshou.env import DummyVectorEnv, PettingZooEnv

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import ParallelAdapter


def make_env(
    episode_seconds: float, n_cavs: int, fixed_agents: bool = True, **config: object
) -> PettingZooEnv:
    """Tianshou's env over the AEC conversion of the adapted PettingZoo view.

    Args:
        episode_seconds: Time limit [s].
        n_cavs: M, the number of CAV agents.
        fixed_agents: Every agent from reset to the end (the recipe); False
            shows Tianshou stopping at the first CAV that finishes.
        **config: Further ``RampConfig`` fields.
    """
    config = {
        "n_cavs": n_cavs,
        "episode_seconds": episode_seconds,
        "cav_spawn_window": min(50.0, episode_seconds / 3),  # all CAVs appear
        **config,
    }
    penv = mixed_autonomy_env.parallel_env(config=config, fixed_agents=fixed_agents)
    penv = ParallelAdapter(penv, action="discrete", numeric_infos=True)
    return PettingZooEnv(parallel_to_aec(penv))


def main(argv: Sequence[str] | None = None) -> dict:
    """Collect episodes with random policies; return the collector's stats.

    Args:
        argv: Command-line arguments (``--help``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    np.random.seed(args.seed)  # noqa: NPY002 - Tianshou's random policy uses it
    env = make_env(args.episode_seconds, args.n_cavs)
    algorithms = [
        MARLRandomDiscreteMaskedOffPolicyAlgorithm(env.action_space) for _ in env.agents
    ]
    policy = MARLDispatcher(algorithms, env).create_policy()
    policy.agent_idx = env.agent_idx
    venv = DummyVectorEnv([lambda: make_env(args.episode_seconds, args.n_cavs)])
    collector = Collector(policy, venv, VectorReplayBuffer(20_000, 1))
    stats = collector.collect(n_episode=args.episodes, reset_before_collect=True)
    buffer = collector.buffer
    print(
        f"{stats.n_collected_episodes} episode(s), {stats.n_collected_steps} AEC "
        f"steps, lengths {stats.lens.tolist()}"
    )
    return {"stats": stats, "buffer": buffer, "n_agents": len(env.agents)}


if __name__ == "__main__":
    main()
