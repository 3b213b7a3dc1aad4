"""Time the learners' updates and per-step cost on synthetic observations.

For each extractor: one L update (EG-GDDQN, batch 64), one F update (EN-GDPG
critic + actor, batch 64), one inference (L then F, batch 1) on graphs of
N = 50 nodes and M = 5 CAV slots, and the learner-side cost per env step under
the default update schedule (Table III interpretation, docs/agents.md):
inference + F updates × gradient_steps / train_freq + L updates ×
gradient_steps / (train_freq · Δ). Prints medians [ms].

    python benchmarks/perf_learner.py [--repeats 30] [--threads 1]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch
from gymnasium import spaces

from hierarchical_agents import (
    DDPGHyperparams,
    DQNHyperparams,
    GCNExtractor,
    MGATExtractor,
    MLMGATExtractor,
    MLPExtractor,
)
from hierarchical_agents.buffers import GraphReplayBuffer
from hierarchical_agents.gddqn import GDDQN
from hierarchical_agents.gdpg import GDPG

N, M, F_L, F_F, DELTA = 50, 5, 10, 7, 5


def observation_space() -> spaces.Dict:
    box = lambda *shape: spaces.Box(-1.0, 1.0, shape, np.float32)  # noqa: E731
    return spaces.Dict(
        nodes_L=box(N, F_L),
        adj_L=spaces.Box(0.0, 1.0, (N, N), np.float32),
        nodes_F=box(N, F_F),
        adj_F=spaces.Box(0.0, 1.0, (N, N), np.float32),
        node_mask=spaces.Box(0, 1, (N,), np.int8),
        cav_mask=spaces.Box(0, 1, (M,), np.int8),
    )


def synthetic_obs(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A random graph: ~30 vehicles, CAV rows with ~8 weighted neighbours."""
    present = np.zeros(N, np.int8)
    present[: M + int(rng.integers(20, N - M))] = 1
    adj = np.zeros((N, N), np.float32)
    adj[:M] = rng.uniform(0.1, 1.0, (M, N)) * (rng.random((M, N)) < 0.16)
    np.fill_diagonal(adj, 1.0)
    adj *= present[None, :] * present[:, None]
    return {
        "nodes_L": rng.uniform(-1, 1, (N, F_L)).astype(np.float32),
        "adj_L": adj,
        "nodes_F": rng.uniform(-1, 1, (N, F_F)).astype(np.float32),
        "adj_F": adj.copy(),
        "node_mask": present,
        "cav_mask": present[:M],
    }


def fill(buffer: GraphReplayBuffer, rng: np.random.Generator, discrete: bool) -> None:
    index = buffer.add_observation(synthetic_obs(rng))
    for _ in range(buffer.buffer_size - 1):
        nxt = buffer.add_observation(synthetic_obs(rng))
        actions = rng.integers(0, 3, M) if discrete else rng.uniform(-1, 1, M)
        buffer.add_transitions(
            index, np.ones(M, bool), actions, rng.normal(size=M), np.zeros(M), nxt
        )
        index = nxt


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    space = observation_space()
    lp, fp = DQNHyperparams(), DDPGHyperparams()
    lane_buffer = GraphReplayBuffer(512, space, "L", discrete=True)
    follow_buffer = GraphReplayBuffer(512, space, "F", discrete=False)
    fill(lane_buffer, rng, True)
    fill(follow_buffer, rng, False)
    obs = synthetic_obs(rng)
    one = {
        d: {
            f"nodes_{d}": torch.as_tensor(obs[f"nodes_{d}"])[None],
            f"adj_{d}": torch.as_tensor(obs[f"adj_{d}"][:M])[None],
            "node_mask": torch.as_tensor(obs["node_mask"], dtype=torch.float32)[None],
        }
        for d in "LF"
    }
    f_rate = fp.gradient_steps / fp.train_freq
    l_rate = lp.gradient_steps / (lp.train_freq * DELTA)
    print(f"threads={args.threads}, batch={lp.batch_size}, N={N}, M={M} [ms]")
    header = f"{'extractor':<10} {'L update':>9} {'F update':>9} {'act L+F':>8}"
    print(header + f" {'per env step':>13}")
    for name, cls in (
        ("DNN", MLPExtractor),
        ("GCN", GCNExtractor),
        ("MGAT", MGATExtractor),
        ("ML-MGAT", MLMGATExtractor),
    ):
        lane = GDDQN.from_hyperparams(space, 3, cls, {"dimension": "L"}, lp)
        follow = GDPG.from_hyperparams(space, cls, {"dimension": "F"}, fp)
        t_l = median_ms(
            lambda lane=lane: lane.train_step(lane_buffer.sample(64, rng)),
            args.repeats,
        )
        t_f = median_ms(
            lambda follow=follow: follow.train_step(follow_buffer.sample(64, rng)),
            args.repeats,
        )

        def act(lane=lane, follow=follow) -> None:
            lane.act(one["L"], 0.1, rng)
            follow.act(one["F"], 0.1, rng)

        t_a = median_ms(act, args.repeats * 5)
        per_step = t_a + f_rate * t_f + l_rate * t_l
        print(f"{name:<10} {t_l:>9.2f} {t_f:>9.2f} {t_a:>8.2f} {per_step:>13.2f}")


if __name__ == "__main__":
    main()
