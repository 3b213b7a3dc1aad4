"""TorchRL: ``PettingZooWrapper`` on the fixed-agent view, a collector's batches.

Recipe: ``parallel_env(fixed_agents=True)`` and ``ParallelAdapter`` with flat
``Box`` observations, ``Box(-1, 1, (4,))`` actions and numeric infos (TorchRL
builds its info spec from the reset's info, so the keys must never change and
every value must be a number). The wrapper groups ``cav_0 .. cav_{M-1}`` into
one group ``"cav"``; without agents that join or leave, ``use_mask`` is not
needed. The episode metrics are at ``("next", "cav", "info",
"metrics/<name>")``, valid where ``("next", "cav", "info", "metrics/final")``
is 1.

    python examples/torchrl_collect.py --batches 10

tests/test_examples.py collects 3 batches of 64 frames.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import torch
from torchrl.collectors import Collector
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import mixed_autonomy_env
from mixed_autonomy_env.wrappers import ParallelAdapter


def make_env(episode_seconds: float, n_cavs: int, seed: int) -> PettingZooWrapper:
    """The TorchRL env over the adapted fixed-agent PettingZoo view."""
    config = {
        "n_cavs": n_cavs,
        "episode_seconds": episode_seconds,
        "cav_spawn_window": min(50.0, episode_seconds / 3),  # all CAVs appear
    }
    penv = mixed_autonomy_env.parallel_env(config=config, fixed_agents=True)
    penv = ParallelAdapter(penv, action="box", numeric_infos=True)
    return PettingZooWrapper(penv, use_mask=False, seed=seed, device="cpu")


def main(argv: Sequence[str] | None = None) -> dict:
    """Collect batches with a random policy; return them and the metrics.

    Args:
        argv: Command-line arguments (``--help``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=10)
    parser.add_argument("--frames-per-batch", type=int, default=256)
    parser.add_argument("--episode-seconds", type=float, default=150.0)
    parser.add_argument("--n-cavs", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.manual_seed(args.seed)
    env = make_env(args.episode_seconds, args.n_cavs, args.seed)
    collector = Collector(
        env,
        policy=None,  # random actions from the action spec
        frames_per_batch=args.frames_per_batch,
        total_frames=args.batches * args.frames_per_batch,
    )
    batches, metrics = [], []
    for batch in collector:
        batches.append(batch)
        info = batch["next", "cav", "info"]
        final = info["metrics/final"][:, 0] > 0  # the same for every agent
        for row in info["metrics/success_rate"][final, 0].tolist():
            metrics.append({"success_rate": row})
        print(
            f"batch {len(batches)}: {batch.numel()} frames, "
            f"{int(final.sum())} episode end(s), "
            f"mean reward {batch['next', 'cav', 'reward'].mean().item():.3f}"
        )
    collector.shutdown()
    env.close()
    return {"batches": batches, "episodes": metrics}


if __name__ == "__main__":
    main()
