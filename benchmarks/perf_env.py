"""Steps per second of the traffic simulator against highway-env's, by road size.

Usage::

    python benchmarks/perf_env.py                      # sizes 10 25 50 100 200
    python benchmarks/perf_env.py --sizes 50 200 --steps 300 --repeats 5

For each size ``n`` both simulators run the same scenario, scaled so that the
traffic density stays that of the default 1 km road (which holds about 30
vehicles at the default flows): see :func:`scaled_config`. The contenders:

- ``ours``: :class:`~mixed_autonomy_env.sim.RampSimulator` with
  ``max_vehicles = n``; the CAVs merge as soon as they may (lane command left
  on the acceleration lane) and keep their speed (acceleration 0).
- ``highway_env``: :class:`highway_env_reference.HighwayEnvReference`, the same
  road with ``n`` highway-env ``IDMVehicle`` objects stepped with
  ``road.act(); road.step(dt)``.

Only the step call is timed (not the commands, the episode resets or the
warm-up). Each repeat builds a fresh simulation with its own seed; the table
shows the median steps/s over the repeats, the mean number of vehicles on the
road during the timed steps, the speed ratio ours / highway-env, and at the end
the cost growth ``cost(200) / cost(50)`` of each contender (cost = 1 / steps/s).
Goals for ours: at least 100x highway-env at 50 vehicles, and a cost at 200
vehicles at most 5x the cost at 50.

Extension point: a contender is a function ``(cfg, n, steps, repeats, seed) ->
Timing`` listed in :data:`CONTENDERS`; timing the full environment step
(simulation + graph observations + rewards) is one more such function, and a
soak run belongs in its own function called from :func:`main`.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from highway_env_reference import HighwayEnvReference  # benchmarks/ is on sys.path

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.road import AUX_LANE
from mixed_autonomy_env.sim.simulator import LANE_KEEP, LANE_LEFT, RampSimulator

DEFAULT_SIZES = (10, 25, 50, 100, 200)
REFERENCE_VEHICLES = 30
"""Vehicles the default 1 km road holds at the default flows (about)."""
WARMUP_STEPS = 20
GOAL_SPEEDUP_AT = 50  # vehicles
GOAL_SPEEDUP = 100.0  # ours / highway-env at GOAL_SPEEDUP_AT
GOAL_GROWTH_SIZES = (50, 200)  # vehicles
GOAL_GROWTH = 5.0  # cost(200) / cost(50), at most


@dataclass(frozen=True)
class Timing:
    """Result of timing one contender at one size.

    Attributes:
        steps_per_s: Median over the repeats of the steps per second [1/s].
        vehicles: Mean number of vehicles on the road in the timed steps.
    """

    steps_per_s: float
    vehicles: float


Contender = Callable[[RampConfig, int, int, int, int], Timing]


def scaled_config(n: int, base: RampConfig | None = None) -> RampConfig:
    """The scenario stretched to hold about ``n`` vehicles at the base density.

    The road and every ramp point scale by ``n / REFERENCE_VEHICLES``; flows
    and speeds stay, so the density does too; ``max_vehicles = n``.

    Args:
        n: Vehicles the road should hold.
        base: The scenario to stretch (the default one if None).
    """
    base = base or RampConfig()
    k = n / REFERENCE_VEHICLES
    return dataclasses.replace(
        base,
        max_vehicles=n,
        road_length=base.road_length * k,
        merge_start=base.merge_start * k,
        merge_end=base.merge_end * k,
        diverge_start=base.diverge_start * k,
        diverge_end=base.diverge_end * k,
    )


def merge_commands(sim: RampSimulator) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations [m/s^2] and lane commands of CAVs that merge at once."""
    s, m = sim.state, sim.cfg.n_cavs
    merge = (s.lane[:m] == AUX_LANE) & (s.x[:m] >= sim.cfg.merge_start)
    return np.zeros(m), np.where(merge, LANE_LEFT, LANE_KEEP)


def time_simulator(
    cfg: RampConfig, n: int, steps: int, repeats: int, seed: int
) -> Timing:
    """Time :meth:`RampSimulator.step` (a new episode whenever one ends)."""
    rates, counts = [], []
    sim = RampSimulator(cfg)
    for r in range(repeats):
        episode = seed + 1000 * r
        sim.reset(episode)
        for _ in range(WARMUP_STEPS):
            sim.step(*merge_commands(sim))
        elapsed = 0.0
        for _ in range(steps):
            if sim.done:
                episode += 1
                sim.reset(episode)
            accel, lane = merge_commands(sim)
            t0 = time.perf_counter()
            sim.step(accel, lane)
            elapsed += time.perf_counter() - t0
            counts.append(int(sim.state.active.sum()))
        rates.append(steps / elapsed)
    return Timing(statistics.median(rates), float(np.mean(counts)))


def time_highway_env(
    cfg: RampConfig, n: int, steps: int, repeats: int, seed: int
) -> Timing:
    """Time :meth:`HighwayEnvReference.step` with ``n`` vehicles."""
    rates = []
    for r in range(repeats):
        reference = HighwayEnvReference(cfg, n, seed=seed + 1000 * r)
        for _ in range(WARMUP_STEPS):
            reference.step()
        t0 = time.perf_counter()
        for _ in range(steps):
            reference.step()
        rates.append(steps / (time.perf_counter() - t0))
    return Timing(statistics.median(rates), float(n))


CONTENDERS: dict[str, Contender] = {
    "ours": time_simulator,
    "highway_env": time_highway_env,
}
"""Everything timed at each size, by column name."""


def run(
    sizes: Sequence[int], steps: int, repeats: int, seed: int = 0
) -> dict[int, dict[str, Timing]]:
    """Time every contender at every size; returns ``{n: {name: Timing}}``."""
    results: dict[int, dict[str, Timing]] = {}
    for n in sizes:
        cfg = scaled_config(n)
        results[n] = {
            name: timer(cfg, n, steps, repeats, seed)
            for name, timer in CONTENDERS.items()
        }
    return results


def format_table(results: dict[int, dict[str, Timing]]) -> str:
    """The results as a plain-text table with the ratio and the growth lines."""
    names = list(CONTENDERS)
    head = f"{'n':>5} {'road [m]':>9}"
    for name in names:
        head += f" {name + ' veh':>16} {name + ' steps/s':>20}"
    head += f" {'ours/highway_env':>17}"
    lines = [head, "-" * len(head)]
    for n, row in results.items():
        line = f"{n:>5} {scaled_config(n).road_length:>9.0f}"
        for name in names:
            line += f" {row[name].vehicles:>16.1f} {row[name].steps_per_s:>20.1f}"
        ratio = row["ours"].steps_per_s / row["highway_env"].steps_per_s
        lines.append(line + f" {ratio:>16.1f}x")
    lines.append("")
    if GOAL_SPEEDUP_AT in results:
        row = results[GOAL_SPEEDUP_AT]
        ratio = row["ours"].steps_per_s / row["highway_env"].steps_per_s
        met = "met" if ratio >= GOAL_SPEEDUP else "NOT met"
        lines.append(
            f"speed-up at {GOAL_SPEEDUP_AT} vehicles: {ratio:.1f}x "
            f"(goal >= {GOAL_SPEEDUP:.0f}x: {met})"
        )
    small, large = GOAL_GROWTH_SIZES
    if small in results and large in results:
        for name in names:
            growth = results[small][name].steps_per_s / results[large][name].steps_per_s
            goal = ""
            if name == "ours":
                met = "met" if growth <= GOAL_GROWTH else "NOT met"
                goal = f" (goal <= {GOAL_GROWTH:.0f}x: {met})"
            lines.append(
                f"cost growth {large} vs {small} vehicles, {name}: {growth:.2f}x{goal}"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=list(DEFAULT_SIZES),
        help="vehicle counts to time (default: %(default)s)",
    )
    parser.add_argument(
        "--steps", type=int, default=300, help="timed steps per repeat (%(default)s)"
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="repeats per size (%(default)s)"
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed (%(default)s)")
    args = parser.parse_args(argv)
    if min(args.sizes) < RampConfig().n_cavs or args.steps < 1 or args.repeats < 1:
        parser.error(f"sizes must be >= {RampConfig().n_cavs}; steps, repeats >= 1")
    print(
        f"steps/s, median of {args.repeats} repeats of {args.steps} steps "
        f"(dt = {RampConfig().dt} s); road scaled to {REFERENCE_VEHICLES} veh/km"
    )
    print(format_table(run(args.sizes, args.steps, args.repeats, args.seed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
