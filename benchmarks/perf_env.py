"""Steps per second of the traffic simulator against highway-env's, by road size.

Usage::

    python benchmarks/perf_env.py                      # sizes 10 25 50 100 200
    python benchmarks/perf_env.py --sizes 50 200 --steps 300 --repeats 5
    python benchmarks/perf_env.py --sizes 50 --env-vehicles 50 --soak 200

For each size ``n`` both simulators run the same scenario, scaled so that the
traffic density stays that of the default 1 km road (which holds about 30
vehicles at the default flows): see :func:`scaled_config`. The contenders:

- ``ours``: :class:`~mixed_autonomy_env.sim.RampSimulator` with
  ``max_vehicles = n``; the CAVs merge as soon as they may (lane command left
  on the acceleration lane) and keep their speed (acceleration 0).
- ``highway_env``: :class:`highway_env_reference.HighwayEnvReference`, the same
  road with ``n`` highway-env ``IDMVehicle`` objects stepped with
  ``road.act(); road.step(dt)``.

Only the step call is timed (not the commands, the episode resets or the warm-
up). highway-env's step costs grow like n², so it runs ``reference_steps(steps,
n)`` timed steps per repeat (``steps · 10 / n``, at least 10, at most
``steps``: 300 at 10 vehicles, 60 at 50, 15 at 200) and as many warm-up steps
at most; steps/s is a rate, so the columns stay comparable and the default run
stays short. Each repeat builds a fresh simulation with its own seed; the table
shows the median steps/s over the repeats, the mean number of vehicles on the
road during the timed steps, the speed ratio ours / highway-env, and at the end
the cost growth ``cost(200) / cost(50)`` of each contender (cost = 1 /
steps/s). Goals for ours: at least 100x highway-env at 50 vehicles, and a cost
at 200 vehicles at most 5x the cost at 50.

A second table times the full environment step at ``--env-vehicles`` (50)
vehicles on the same scaled road:

- ``gymnasium env``: :meth:`MixedAutonomyRampEnv.step` (simulation, both graph
  observations, κ, both reward dimensions, metrics, infos), the CAVs driven by
  :class:`~mixed_autonomy_env.scripted.ScriptedDriver` (``"fast_lane"``), whose
  commands are computed outside the timed call.
- ``pettingzoo env``: the same through :class:`MixedAutonomyRampParallelEnv`.
- ``highway_env + obs``: :meth:`HighwayEnvReference.step` followed by
  :meth:`HighwayEnvGraphObserver.observe` for 5 controlled vehicles (the ramp
  vehicles): per vehicle a highway-env ``KinematicObservation`` of all N
  vehicles, its rows of an L and an F adjacency built from it, its six lane
  neighbours from ``road.neighbour_vehicles`` and a reward, i.e. what
  highway-env's ``MultiAgentObservation`` would hand a GNN (see
  ``highway_env_reference.py``). Both sides thus return, every 0.1 s, node
  features of all N vehicles, weighted adjacencies and safety inputs for 5
  controlled vehicles; ours also computes the full reward breakdown and the
  metrics. The goal: ours at least 50x highway-env's.

An env step that finds no CAV on the road runs the traffic on until the next
one appears (more than one simulation step); the table gives the mean number
of simulation steps per env step. Episode resets happen outside the timing.

``--soak EPISODES`` (off by default) then runs that many random-policy episodes
of the gymnasium env with the default configuration and checks every
observation (finite, inside the observation space) and that no two HVs ever
overlap (``simulator.hv_collisions`` and an independent overlap count); it
prints the process's peak and current resident memory at episode 10 and at the
last episode (goal: flat within 10%); the script exits with status 1 when a
check fails.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from highway_env_reference import (  # benchmarks/ is on sys.path
    HighwayEnvGraphObserver,
    HighwayEnvReference,
)

from mixed_autonomy_env import MixedAutonomyRampEnv, MixedAutonomyRampParallelEnv
from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.road import AUX_LANE
from mixed_autonomy_env.scripted import ScriptedDriver
from mixed_autonomy_env.sim.simulator import LANE_KEEP, LANE_LEFT, RampSimulator

DEFAULT_SIZES = (10, 25, 50, 100, 200)
REFERENCE_VEHICLES = 30
"""Vehicles the default 1 km road holds at the default flows (about)."""
WARMUP_STEPS = 20
GOAL_SPEEDUP_AT = 50  # vehicles
GOAL_SPEEDUP = 100.0  # ours / highway-env at GOAL_SPEEDUP_AT
GOAL_GROWTH_SIZES = (50, 200)  # vehicles
GOAL_GROWTH = 5.0  # cost(200) / cost(50), at most
ENV_STEP_VEHICLES = 50  # vehicles of the env-step table (default)
REFERENCE_SCALE = 10  # highway-env timed steps = steps * REFERENCE_SCALE / n
MIN_REFERENCE_STEPS = 10
GOAL_ENV_SPEEDUP = 50.0  # full env step, ours / highway-env + observation
OBSERVED_VEHICLES = 5  # controlled vehicles highway-env observes (= n_cavs)
SOAK_MEMORY_EPISODE = 10  # episode whose memory is the soak's baseline
GOAL_MEMORY_GROWTH = 0.10  # last / baseline memory - 1, at most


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


def reference_steps(steps: int, n: int) -> int:
    """Timed highway-env steps per repeat at ``n`` vehicles (module docstring)."""
    return min(steps, max(MIN_REFERENCE_STEPS, steps * REFERENCE_SCALE // n))


def time_highway_env(
    cfg: RampConfig, n: int, steps: int, repeats: int, seed: int
) -> Timing:
    """Time :meth:`HighwayEnvReference.step` with ``n`` vehicles."""
    rates, steps = [], reference_steps(steps, n)
    for r in range(repeats):
        reference = HighwayEnvReference(cfg, n, seed=seed + 1000 * r)
        for _ in range(min(WARMUP_STEPS, steps)):
            reference.step()
        t0 = time.perf_counter()
        for _ in range(steps):
            reference.step()
        rates.append(steps / (time.perf_counter() - t0))
    return Timing(statistics.median(rates), float(n))


@dataclass(frozen=True)
class EnvTiming:
    """Result of timing one full-environment-step contender.

    Attributes:
        steps_per_s: Median over the repeats of env steps per second [1/s].
        sim_steps: Mean simulation steps per env step (run-on included).
    """

    steps_per_s: float
    sim_steps: float


EnvContender = Callable[[RampConfig, int, int, int], EnvTiming]


def _time_env_steps(
    env: MixedAutonomyRampEnv | MixedAutonomyRampParallelEnv,
    act: Callable[[], Any],
    episode_over: Callable[[Any], bool],
    steps: int,
    repeats: int,
    seed: int,
) -> EnvTiming:
    """Median rate of ``env.step(act())``, timing the step call only.

    Args:
        env: Either API view.
        act: Builds the next action (not timed).
        episode_over: Whether a step's return ends the episode.
        steps: Steps per repeat.
        repeats: Repeats (each starts a new episode).
        seed: Seed of the first episode.
    """
    rates, sim_steps = [], []
    for r in range(repeats):
        episode = seed + 1000 * r
        env.reset(seed=episode)
        elapsed, ticks = 0.0, 0
        for _ in range(steps):
            action = act()
            before = env.simulator.step_count
            t0 = time.perf_counter()
            out = env.step(action)
            elapsed += time.perf_counter() - t0
            ticks += env.simulator.step_count - before
            if episode_over(out):
                episode += 1
                env.reset(seed=episode)
        rates.append(steps / elapsed)
        sim_steps.append(ticks / steps)
    env.close()
    return EnvTiming(statistics.median(rates), float(np.mean(sim_steps)))


def time_gym_env(cfg: RampConfig, steps: int, repeats: int, seed: int) -> EnvTiming:
    """Time :meth:`MixedAutonomyRampEnv.step` under the scripted driver."""
    env, driver = MixedAutonomyRampEnv(cfg), ScriptedDriver("fast_lane")
    return _time_env_steps(
        env,
        lambda: driver.env_action(env.simulator),
        lambda out: bool(out[2] or out[3]),
        steps,
        repeats,
        seed,
    )


def time_parallel_env(
    cfg: RampConfig, steps: int, repeats: int, seed: int
) -> EnvTiming:
    """Time :meth:`MixedAutonomyRampParallelEnv.step` under the scripted driver."""
    env, driver = MixedAutonomyRampParallelEnv(cfg), ScriptedDriver("fast_lane")

    def act() -> dict[str, dict[str, Any]]:
        joint = driver.env_action(env.simulator)
        actions = {}
        for agent in env.agents:
            i = env.possible_agents.index(agent)
            actions[agent] = {
                "lane": int(joint["lane"][i]),
                "accel": joint["accel"][i : i + 1],
            }
        return actions

    return _time_env_steps(env, act, lambda _: not env.agents, steps, repeats, seed)


def time_highway_env_observed(
    cfg: RampConfig, steps: int, repeats: int, seed: int
) -> EnvTiming:
    """Time highway-env's step plus a graph observation of 5 controlled vehicles."""
    rates, steps = [], reference_steps(steps, cfg.max_vehicles)
    for r in range(repeats):
        reference = HighwayEnvReference(cfg, cfg.max_vehicles, seed=seed + 1000 * r)
        observer = HighwayEnvGraphObserver(reference, OBSERVED_VEHICLES)
        for _ in range(min(WARMUP_STEPS, steps)):
            reference.step()
        t0 = time.perf_counter()
        for _ in range(steps):
            reference.step()
            observer.observe()
        rates.append(steps / (time.perf_counter() - t0))
    return EnvTiming(statistics.median(rates), 1.0)


ENV_CONTENDERS: dict[str, EnvContender] = {
    "gymnasium env": time_gym_env,
    "pettingzoo env": time_parallel_env,
    "highway_env + obs": time_highway_env_observed,
}
"""Everything timed in the env-step table, by row name (highway-env last)."""


def run_env_step(
    n: int, steps: int, repeats: int, seed: int = 0
) -> dict[str, EnvTiming]:
    """Time every env-step contender on the road scaled to ``n`` vehicles."""
    cfg = scaled_config(n)
    return {
        name: timer(cfg, steps, repeats, seed) for name, timer in ENV_CONTENDERS.items()
    }


def format_env_table(n: int, results: dict[str, EnvTiming]) -> str:
    """The env-step results as a plain-text table with the speed-up goal."""
    reference = results["highway_env + obs"].steps_per_s
    head = (
        f"{'full env step, ' + str(n) + ' vehicles':<30} {'steps/s':>10} "
        f"{'sim steps/step':>15} {'vs highway_env + obs':>21}"
    )
    lines = [head, "-" * len(head)]
    for name, timing in results.items():
        lines.append(
            f"{name:<30} {timing.steps_per_s:>10.1f} {timing.sim_steps:>15.3f} "
            f"{timing.steps_per_s / reference:>20.1f}x"
        )
    ratio = results["gymnasium env"].steps_per_s / reference
    met = "met" if ratio >= GOAL_ENV_SPEEDUP else "NOT met"
    lines += [
        "",
        f"env-step speed-up (gymnasium env / highway_env + obs): {ratio:.1f}x "
        f"(goal >= {GOAL_ENV_SPEEDUP:.0f}x: {met})",
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class SoakReport:
    """Summary of a soak run.

    Attributes:
        episodes: Episodes run.
        env_steps: Env steps over all episodes.
        seconds: Wall time of the run [s].
        peak_rss: Peak resident memory after episode ``SOAK_MEMORY_EPISODE``
            (or the first, for shorter runs) and after the last one [MiB].
        rss: Current resident memory at the same two points [MiB].
        outcomes: CAV outcome label -> count over all episodes.
        bad_observations: Observations with NaN/inf or outside their space.
        hv_collisions: HV–HV body overlaps: ``simulator.hv_collisions`` summed
            over the episodes, and the overlapping HV pairs counted here after
            every step, summed over the steps.
        collision_episodes: Episodes in which this count found an overlap.
    """

    episodes: int
    env_steps: int
    seconds: float
    peak_rss: tuple[float, float]
    rss: tuple[float, float]
    outcomes: dict[str, int]
    bad_observations: int
    hv_collisions: tuple[int, int]
    collision_episodes: int

    @property
    def passed(self) -> bool:
        """No bad observation and no HV–HV overlap by either count."""
        return self.bad_observations == 0 and self.hv_collisions == (0, 0)


def _rss_mib() -> tuple[float, float]:
    """Peak (``getrusage``) and current (``/proc/self/statm``) RSS [MiB].

    The kernel updates the peak lazily, so it can lag the current value by a
    little; the peak returned is at least the current one.
    """
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    current = pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    return max(peak, current), current


def _hv_overlaps(env: MixedAutonomyRampEnv) -> int:
    """HV–HV body overlaps in the env's current traffic state."""
    sim = env.simulator
    s = sim.state
    rear, front = sim.occupancy.overlapping_pairs(s.x, sim.cfg.vehicle_length)
    return int(np.count_nonzero(~s.is_cav[rear] & ~s.is_cav[front]))


def _observation_ok(env: MixedAutonomyRampEnv, obs: dict[str, np.ndarray]) -> bool:
    finite = all(np.isfinite(value).all() for value in obs.values())
    return finite and env.observation_space.contains(obs)


def soak(episodes: int, seed: int = 0) -> SoakReport:
    """Run random-policy episodes of the gymnasium env and check every step.

    Args:
        episodes: Episodes to run (seeds ``seed``, ``seed + 1``, ...).
        seed: First episode seed; also seeds the action sampler.

    Returns:
        The run's :class:`SoakReport`.
    """
    env = MixedAutonomyRampEnv()
    env.action_space.seed(seed)
    outcomes: dict[str, int] = {}
    bad = sim_collisions = own_collisions = collision_episodes = steps = 0
    memory = []
    t0 = time.perf_counter()
    for episode in range(1, episodes + 1):
        obs, _ = env.reset(seed=seed + episode - 1)
        bad += not _observation_ok(env, obs)
        done, overlaps = False, 0
        while not done:
            obs, _, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            bad += not _observation_ok(env, obs)
            overlaps += _hv_overlaps(env)
            done = terminated or truncated
        own_collisions += overlaps
        collision_episodes += overlaps > 0
        sim_collisions += env.simulator.hv_collisions
        for label in info["outcome"]:
            outcomes[label] = outcomes.get(label, 0) + 1
        if episode in (min(SOAK_MEMORY_EPISODE, episodes), episodes):
            memory.append(_rss_mib())
    env.close()
    (peak_first, rss_first), (peak_last, rss_last) = memory[0], memory[-1]
    return SoakReport(
        episodes=episodes,
        env_steps=steps,
        seconds=time.perf_counter() - t0,
        peak_rss=(peak_first, peak_last),
        rss=(rss_first, rss_last),
        outcomes=dict(sorted(outcomes.items())),
        bad_observations=bad,
        hv_collisions=(sim_collisions, own_collisions),
        collision_episodes=collision_episodes,
    )


def format_soak(report: SoakReport) -> str:
    """The soak summary, with the memory and correctness goals."""
    first = min(SOAK_MEMORY_EPISODE, report.episodes)
    growth = report.peak_rss[1] / report.peak_rss[0] - 1.0
    memory_met = "met" if growth <= GOAL_MEMORY_GROWTH else "NOT met"
    return "\n".join(
        [
            f"soak: {report.episodes} random-policy episodes, {report.env_steps} "
            f"env steps in {report.seconds:.0f} s",
            f"  peak RSS    episode {first}: {report.peak_rss[0]:.1f} MiB, "
            f"episode {report.episodes}: {report.peak_rss[1]:.1f} MiB "
            f"({growth:+.1%}; goal within {GOAL_MEMORY_GROWTH:.0%}: {memory_met})",
            f"  current RSS episode {first}: {report.rss[0]:.1f} MiB, "
            f"episode {report.episodes}: {report.rss[1]:.1f} MiB",
            f"  CAV outcomes: {report.outcomes}",
            f"  observations with NaN/inf or outside the space: "
            f"{report.bad_observations}",
            f"  HV-HV collisions: simulator.hv_collisions {report.hv_collisions[0]}; "
            f"overlapping HV pairs counted after each step {report.hv_collisions[1]} "
            f"(summed over steps), in {report.collision_episodes} episode(s)",
            f"  checks: {'passed' if report.passed else 'FAILED'}",
        ]
    )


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
    parser.add_argument(
        "--env-vehicles",
        type=int,
        default=ENV_STEP_VEHICLES,
        help="vehicles of the full env-step table; 0 skips it (%(default)s)",
    )
    parser.add_argument(
        "--soak",
        type=int,
        default=0,
        metavar="EPISODES",
        help="random-policy episodes of the soak run; 0 skips it (%(default)s)",
    )
    args = parser.parse_args(argv)
    n_cavs = RampConfig().n_cavs
    if min(args.sizes) < n_cavs or args.steps < 1 or args.repeats < 1:
        parser.error(f"sizes must be >= {n_cavs}; steps, repeats >= 1")
    if 0 < args.env_vehicles < 2 * OBSERVED_VEHICLES or args.soak < 0:
        parser.error(f"env-vehicles must be 0 or >= {2 * OBSERVED_VEHICLES}; soak >= 0")
    print(
        f"steps/s, median of {args.repeats} repeats of {args.steps} steps "
        f"(dt = {RampConfig().dt} s; highway-env: "
        + ", ".join(f"{reference_steps(args.steps, n)} at {n}" for n in args.sizes)
        + f"); road scaled to {REFERENCE_VEHICLES} veh/km"
    )
    print(format_table(run(args.sizes, args.steps, args.repeats, args.seed)))
    if args.env_vehicles:
        n = args.env_vehicles
        results = run_env_step(n, args.steps, args.repeats, args.seed)
        print(
            f"\nenv steps/s, median of {args.repeats} repeats of {args.steps} steps "
            f"({reference_steps(args.steps, n)} for highway-env) on the road scaled "
            f"to {n} vehicles"
        )
        print(format_env_table(n, results))
    if args.soak:
        report = soak(args.soak, args.seed)
        print()
        print(format_soak(report))
        return 0 if report.passed else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
