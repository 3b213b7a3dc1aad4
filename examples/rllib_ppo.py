"""RLlib: multi-agent PPO with one shared policy over ``ParallelPettingZooEnv``.

RLlib pins ``gymnasium==1.2.2`` (this project's dev environment has a newer
gymnasium), so it runs in an environment of its own::

    python3.11 -m venv .venv-rllib && . .venv-rllib/bin/activate
    pip install torch==2.13.0 && pip install -e ".[rllib]"
    python examples/rllib_ppo.py --iterations 2

Recipe: ``parallel_env(fixed_agents=True)`` (RLlib's wrapper reads the spaces
of the agents present after ``reset``, and builds them for ``cav_0`` only
otherwise) and ``ParallelAdapter`` (flat ``Box`` observation,
``Box(-1, 1, (4,))`` action, numeric infos), then RLlib's
``ParallelPettingZooEnv``. A callback reads ``metrics/<name>`` from the last
info of each episode. tests/test_examples.py runs one iteration when RLlib is
importable and skips otherwise.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import ParallelAdapter

ENV_NAME = "mixed_autonomy_ramp_fixed"


def make_env(env_config: dict):
    """RLlib env creator: the adapted fixed-agent PettingZoo view."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    penv = mixed_autonomy_env.parallel_env(config=env_config, fixed_agents=True)
    return ParallelPettingZooEnv(ParallelAdapter(penv, action="box"))


def main(argv: Sequence[str] | None = None) -> dict:
    """Train PPO for a few iterations; return the count and the last metrics.

    Args:
        argv: Command-line arguments (``--help``).
    """
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.callbacks.callbacks import RLlibCallback
    from ray.tune.registry import register_env

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--batch", type=int, default=200, help="env steps per update")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    env_config = {
        "n_cavs": args.n_cavs,
        "episode_seconds": args.episode_seconds,
        "cav_spawn_window": min(50.0, args.episode_seconds / 3),  # all CAVs appear
    }

    class EpisodeMetrics(RLlibCallback):
        """Logs the env's metrics from the last info of each episode."""

        def on_episode_end(self, *, episode, metrics_logger=None, **kwargs) -> None:
            infos = episode.get_infos(-1)
            info = next(iter(infos.values()))
            if info.get("metrics/final") and metrics_logger is not None:
                for name in ("success_rate", "crash_rate", "timeout_rate"):
                    metrics_logger.log_value(name, info[f"metrics/{name}"])

    register_env(ENV_NAME, make_env)
    ray.init(num_cpus=1, include_dashboard=False, ignore_reinit_error=True)
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_config)
        .env_runners(num_env_runners=0)
        .multi_agent(
            policies={"shared"},
            policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared",
        )
        .training(
            train_batch_size_per_learner=args.batch,
            minibatch_size=min(64, args.batch),
            num_epochs=1,
        )
        .callbacks(EpisodeMetrics)
        .debugging(seed=args.seed)
    )
    algo = config.build_algo()
    result = {}
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        print(
            f"iteration {i + 1}: {runners.get('num_env_steps_sampled_lifetime')} "
            f"env steps, success rate {runners.get('success_rate')}"
        )
    algo.stop()
    ray.shutdown()
    metrics = {
        key: value
        for key, value in result.get("env_runners", {}).items()
        if key in ("success_rate", "crash_rate", "timeout_rate")
    }
    return {"iterations": args.iterations, "metrics": metrics, "result": result}


if __name__ == "__main__":
    main()
