"""Time the learners' updates and per-step cost on synthetic observations.

For each extractor: one L update (EG-GDDQN, batch 64), one F update (EN-GDPG
critic + actor, batch 64), one inference (L then F, batch 1) on graphs of
N = 50 nodes and M = 5 CAV slots, and the learner-side cost per env step under
the default update schedule (Table III interpretation, docs/agents.md):
inference + F updates × gradient_steps / train_freq + L updates ×
gradient_steps / (train_freq · Δ). Prints medians [ms], and the number of
top-level tensor operations (``aten::`` calls, forward and backward) of one L
and one F update, counted with ``torch.profiler``: at batch 64 an update's
cost is mostly the fixed cost per operation, not arithmetic.

With ``--end-to-end``, each algorithm of Table II instead runs ``learn`` on the
real env (the default traffic, the graph mode it needs): a warm-up past every
``learning_starts``, then ``--steps`` timed env steps, split into acting
(observation to tensors, the learners' ``act``: forward passes and
exploration), the env's ``step``, the updates (``_train``: sampling and
gradient steps) and the rest (replay writes, bookkeeping). Updates come in
bursts (F: 50 gradient steps every 200 env steps), so ``--steps`` should be a
multiple of 200.

    python benchmarks/perf_learner.py [--repeats 30] [--threads 1]
    python benchmarks/perf_learner.py --end-to-end [--steps 2000] [--algos ...]
    python benchmarks/perf_learner.py --end-to-end --rounds 3 --set KEY=VALUE

With ``--set`` (learner settings as the benchmark's ``--set`` takes them,
without an ``ALGO:`` prefix) each algorithm is also timed with those settings,
in turns with its defaults for ``--rounds`` rounds, and the ratio of the two
is printed: a setting's cost measured under one machine load.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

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
    make_env,
)
from hierarchical_agents.buffers import GraphReplayBuffer
from hierarchical_agents.gddqn import GDDQN
from hierarchical_agents.gdpg import GDPG
from hierarchical_agents.overrides import unprefixed_overrides
from hierarchical_agents.registry import (
    ALGORITHMS,
    algorithm_env_config,
    make_algorithm,
    resolved_overrides,
)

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


def top_level_ops(fn: Callable[[], object]) -> int:
    """``aten::`` calls of one ``fn()`` not nested inside another ``aten::`` call."""
    fn()
    with torch.profiler.profile() as prof:
        fn()
    return sum(
        1
        for event in prof.events()
        if event.name.startswith("aten::")
        and not (event.cpu_parent and event.cpu_parent.name.startswith("aten::"))
    )


class Stopwatch:
    """Sums the wall time of the calls to the functions it wraps [s]."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def wrap(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn``, timed into :attr:`seconds`."""

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start

        return timed


def timed_model(
    name: str, warmup: int, overrides: dict[str, Any]
) -> tuple[Any, list[Stopwatch]]:
    """A model of ``name`` warmed up for ``warmup`` steps, its parts timed.

    Returns:
        The model and its act, env-step and update stopwatches.
    """
    env = make_env(algorithm_env_config(name))
    model = make_algorithm(name, env, seed=0, **overrides)
    model.learn(warmup, progress_bar=False)
    act, env_step, update = Stopwatch(), Stopwatch(), Stopwatch()
    # Instance attributes shadow the methods for this model only. Acting is
    # the observation-to-tensor conversion and the learners' act().
    model.obs_tensor = act.wrap(model.obs_tensor)
    for learner in ("lane_agent", "follow_agent", "agent"):
        if hasattr(model, learner):
            agent = getattr(model, learner)
            agent.act = act.wrap(agent.act)
    model._train = update.wrap(model._train)
    env.step = env_step.wrap(env.step)
    return model, [act, env_step, update]


def end_to_end(
    algorithms: list[str],
    steps: int,
    warmup: int,
    overrides: dict[str, Any],
    rounds: int,
) -> None:
    """Time ``learn`` on the real env per algorithm; print ms per env step.

    With ``overrides``, each algorithm is timed at its defaults and with them,
    the two models taking turns for ``rounds`` rounds so that both see the
    same machine load; the ratio is the median of the rounds' ratios.
    """
    variants = {"defaults": {}, **({"--set": overrides} if overrides else {})}
    print(
        f"learn on the real env: {warmup} warm-up steps, then {rounds} x {steps}"
        " timed; medians over the rounds"
    )
    print(
        f"{'algorithm':<10} {'variant':<9} {'total':>7} {'act':>7} {'env':>7}"
        f" {'update':>7} {'other':>7}   [ms per env step]"
    )
    for name in algorithms:
        models = {v: timed_model(name, warmup, o) for v, o in variants.items()}
        rows: dict[str, list[list[float]]] = {v: [] for v in variants}
        for _ in range(rounds):
            for variant, (model, watches) in models.items():
                for watch in watches:
                    watch.seconds = 0.0
                start = time.perf_counter()
                model.learn(steps, progress_bar=False, reset_num_timesteps=False)
                total = time.perf_counter() - start
                parts = [watch.seconds for watch in watches]
                rows[variant].append(
                    [1e3 * x / steps for x in (total, *parts, total - sum(parts))]
                )
        for variant, per_round in rows.items():
            ms = [statistics.median(column) for column in zip(*per_round, strict=True)]
            print(f"{name:<10} {variant:<9} " + " ".join(f"{x:>7.2f}" for x in ms))
        if overrides:
            pairs = zip(rows["defaults"], rows["--set"], strict=True)
            ratio = statistics.median(b[0] / a[0] for a, b in pairs)
            print(f"{name:<10} total with --set / defaults: {ratio:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    parser.add_argument(
        "--end-to-end", action="store_true", help="time learn() on the real env"
    )
    parser.add_argument("--steps", type=int, default=2000, help="timed env steps")
    parser.add_argument(
        "--warmup", type=int, default=6000, help="env steps before timing"
    )
    parser.add_argument("--algos", nargs="+", choices=list(ALGORITHMS))
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="with --end-to-end: also time each algorithm with this learner "
        "setting (e.g. lane.action_masking=True), in turns with its defaults",
    )
    parser.add_argument(
        "--rounds", type=int, default=1, help="with --end-to-end: timed rounds"
    )
    args = parser.parse_args()
    if args.set and not args.end_to_end:
        parser.error("--set needs --end-to-end")
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    torch.set_num_threads(args.threads)
    if args.end_to_end:
        overrides = unprefixed_overrides(args.set, "--set")
        algorithms = args.algos or list(ALGORITHMS)
        for name in algorithms:
            try:
                resolved_overrides(name, overrides)
            except ValueError as error:
                parser.error(str(error))
        end_to_end(
            algorithms,
            args.steps,
            args.warmup,
            overrides,
            args.rounds,
        )
        return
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
    print(header + f" {'per env step':>13} {'L ops':>6} {'F ops':>6}")
    for name, cls in (
        ("DNN", MLPExtractor),
        ("GCN", GCNExtractor),
        ("MGAT", MGATExtractor),
        ("ML-MGAT", MLMGATExtractor),
    ):
        lane = GDDQN.from_hyperparams(space, 3, cls, {"dimension": "L"}, lp)
        follow = GDPG.from_hyperparams(space, cls, {"dimension": "F"}, fp)

        def lane_update(lane=lane) -> None:
            lane.train_step(lane_buffer.sample(64, rng))

        def follow_update(follow=follow) -> None:
            follow.train_step(follow_buffer.sample(64, rng))

        t_l = median_ms(lane_update, args.repeats)
        t_f = median_ms(follow_update, args.repeats)
        ops_l, ops_f = top_level_ops(lane_update), top_level_ops(follow_update)

        def act(lane=lane, follow=follow) -> None:
            lane.act(one["L"], 0.1, rng)
            follow.act(one["F"], 0.1, rng)

        t_a = median_ms(act, args.repeats * 5)
        per_step = t_a + f_rate * t_f + l_rate * t_l
        print(
            f"{name:<10} {t_l:>9.2f} {t_f:>9.2f} {t_a:>8.2f} {per_step:>13.2f}"
            f" {ops_l:>6} {ops_f:>6}"
        )


if __name__ == "__main__":
    main()
