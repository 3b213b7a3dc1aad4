"""Seconds per replay checkpoint: one full pickle against incremental chunks.

Usage::

    python benchmarks/perf_replay_checkpoint.py            # half a paper run
    python benchmarks/perf_replay_checkpoint.py --episodes 1000 --repeats 3

Fills the replay buffers of a PAH-MLGAT model at the default hyperparameters
with as many snapshots as ``--episodes`` paper-budget episodes leave in them
(about :data:`F_SNAPSHOTS_PER_EPISODE` F and :data:`L_SNAPSHOTS_PER_EPISODE` L
snapshots per episode), cycling through observations of the default traffic,
then times, median over ``--repeats``:

- ``save_replay_buffer``: the single gzip pickle of every filled row (SB3's
  convention, what a benchmark cell wrote at each checkpoint before);
- ``ReplayCheckpoint``, first save: every filled row as one chunk;
- ``ReplayCheckpoint``, next save: the rows of ``--every`` more episodes (a
  cell checkpoints every 25 at the paper's budget);
- ``ReplayCheckpoint.load``: rebuilding the buffers from the chunks.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import hierarchical_agents as ha
from hierarchical_agents.benchmark.replay_checkpoint import ReplayCheckpoint
from hierarchical_agents.buffers import GraphReplayBuffer
from mixed_autonomy_env import MixedAutonomyRampEnv

F_SNAPSHOTS_PER_EPISODE = 880
"""F snapshots (env steps) per paper-budget episode [1/episode]."""
L_SNAPSHOTS_PER_EPISODE = 175
"""L snapshots (lane decisions) per paper-budget episode [1/episode]."""


def observations(n: int, seed: int = 0) -> list[dict[str, np.ndarray]]:
    """``n`` observations of the default traffic, CAVs keeping their lane."""
    env = MixedAutonomyRampEnv()
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    pool = []
    while len(pool) < n:
        action = {
            "lane": np.ones(env.cfg.n_cavs, dtype=np.int64),
            "accel": rng.uniform(-1.0, 1.0, env.cfg.n_cavs).astype(np.float32),
        }
        obs, _, terminated, truncated, _ = env.step(action)
        pool.append(obs)
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + len(pool))
    return pool


def fill(buffer: GraphReplayBuffer, pool: list, n: int) -> None:
    """Add ``n`` snapshots, each with a transition of every slot."""
    slots = np.ones(buffer.n_cavs, dtype=bool)
    ones = np.ones(buffer.n_cavs)
    for k in range(n):
        i = buffer.add_observation(pool[k % len(pool)])
        buffer.add_transitions(i, slots, ones, ones, 0 * ones, i + 1)


def time_checkpoints(
    model: ha.PAH, pool: list, episodes: int, every: int
) -> dict[str, float]:
    """One repeat: fill ``model``'s buffers and time the four operations [s]."""
    buffers = {"F": model.follow_buffer, "L": model.lane_buffer}
    per_episode = {"F": F_SNAPSHOTS_PER_EPISODE, "L": L_SNAPSHOTS_PER_EPISODE}
    for name, buffer in buffers.items():
        fill(buffer, pool, per_episode[name] * episodes)
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        model.save_replay_buffer(folder / "replay.pkl")
        times["save_replay_buffer (every row)"] = time.perf_counter() - start
        checkpoint = ReplayCheckpoint(folder / "replay")
        start = time.perf_counter()
        checkpoint.save(model.replay_buffer)
        times["ReplayCheckpoint, first save (every row)"] = time.perf_counter() - start
        for name, buffer in buffers.items():
            fill(buffer, pool, per_episode[name] * every)
        start = time.perf_counter()
        checkpoint.save(model.replay_buffer)
        label = f"ReplayCheckpoint, next save ({every} episodes of rows)"
        times[label] = time.perf_counter() - start
        start = time.perf_counter()
        ReplayCheckpoint(folder / "replay").load()
        times["ReplayCheckpoint.load"] = time.perf_counter() - start
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500, help="episodes filled")
    parser.add_argument("--every", type=int, default=25, help="episodes per chunk")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    pool = observations(3000)
    runs = [
        time_checkpoints(
            ha.make_algorithm("PAH-MLGAT", MixedAutonomyRampEnv(), seed=repeat),
            pool,
            args.episodes,
            args.every,
        )
        for repeat in range(args.repeats)
    ]
    print(
        f"Replay of {args.episodes} paper episodes "
        f"({F_SNAPSHOTS_PER_EPISODE * args.episodes} F and "
        f"{L_SNAPSHOTS_PER_EPISODE * args.episodes} L snapshots), "
        f"median of {args.repeats}:\n\n| operation | seconds |\n| --- | --- |"
    )
    for label in runs[0]:
        print(f"| {label} | {statistics.median(r[label] for r in runs):.2f} |")


if __name__ == "__main__":
    main()
