"""Episode metrics on a hand-made 3-CAV episode."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.metrics import EpisodeMetrics
from mixed_autonomy_env.scripted import ScriptedPolicy, drive_episode
from mixed_autonomy_env.sim.state import Outcome

D, P, X, C, T = (
    int(Outcome.DRIVING),
    int(Outcome.PENDING),
    int(Outcome.EXITED),
    int(Outcome.CRASHED),
    int(Outcome.TIMEOUT),
)


def report(
    outcome,
    finished=(0, 0, 0),
    appeared=(0, 0, 0),
    accel=(0, 0, 0),
    energy=0.0,
    started=(0, 0, 0),
):
    return SimpleNamespace(
        outcome=np.array(outcome),
        lane_change_started=np.array(started, dtype=bool),
        finished=np.array(finished, dtype=bool),
        appeared=np.array(appeared, dtype=bool),
        accel=np.array(accel, dtype=float),
        energy=np.full(3, energy),
    )


def test_metrics__hand_made_three_cav_episode():
    """CAV 0 exits, CAV 1 crashes, CAV 2 appears later and times out.

    Time steps of 1 s (dt is irrelevant to the accumulator). Appear at 0, 0, 2.
    """
    cfg = RampConfig(
        n_cavs=3,
        max_vehicles=5,
        lane_decision_interval=2,
        episode_seconds=6.0,
        cav_spawn_window=5.0,
    )
    metrics = EpisodeMetrics(cfg)
    sim = SimpleNamespace(
        appear_time=np.array([0.0, 0.0, np.nan]), outcome_time=np.full(3, np.nan)
    )
    metrics.appeared(np.array([True, True, False]), sim)
    steps = [
        # outcome after the step, finished, appeared, accel, lane change started
        ((D, D, P), (0, 0, 0), (0, 0, 0), (-4.0, 0.0, 0.0), (1, 0, 0)),  # t=1
        ((D, D, D), (0, 0, 0), (0, 0, 1), (-4.0, -3.0, 0.0), (0, 0, 0)),  # t=2
        ((D, D, D), (0, 0, 0), (0, 0, 0), (0.0, 0.0, -5.0), (1, 0, 0)),  # t=3
        ((X, C, D), (1, 1, 0), (0, 0, 0), (-3.5, 0.0, 0.0), (0, 1, 0)),  # t=4
        ((X, C, D), (0, 0, 0), (0, 0, 0), (0.0, 0.0, 0.0), (0, 0, 1)),  # t=5
        ((X, C, T), (0, 0, 1), (0, 0, 0), (0.0, 0.0, -3.0), (0, 0, 0)),  # t=6
    ]
    # t=1: CAV 0 brakes hard and changes lanes; t=2: CAV 0 still braking, CAV 1
    # brakes, CAV 2 appears; t=4: CAV 0 exits, CAV 1 changes lanes and crashes;
    # t=6: the time limit.
    for t, (outcome, finished, appeared, accel, started) in enumerate(steps, 1):
        sim.appear_time[2] = 2.0 if t >= 2 else np.nan
        for i in np.flatnonzero(finished):
            sim.outcome_time[i] = float(t)
        metrics.step(
            sim,
            report(outcome, finished, appeared, accel, 1.0e5, started),
            reward_l=np.array([1.0, 2.0, 4.0]),
            reward_f=np.array([0.5, 1.0, 2.0]),
        )
    result = metrics.summary()
    assert result["success_rate"] == pytest.approx(1 / 3)
    assert result["crash_rate"] == pytest.approx(1 / 3)
    assert result["timeout_rate"] == pytest.approx(1 / 3)
    assert result["not_entered_rate"] == 0.0
    assert result["n_appeared"] == 3
    # Onsets: CAV 0 at t=1 and t=4 (2), CAV 1 at t=2 (1), CAV 2 at t=3 and t=6 (2).
    assert result["n_braking"] == pytest.approx(5 / 3)
    # Travel: 4 - 0, 4 - 0, timeout 6 - 2.
    assert result["travel_time"] == pytest.approx(4.0)
    # Steps driven: CAV 0 and 1: t=1..4 (4), CAV 2: t=3..6 (4) -> 0.4 MJ each.
    assert result["energy"] == pytest.approx(0.4)
    # Lane changes: CAV 0 at t=1 and t=3, CAV 1 at t=4, CAV 2 at t=5.
    assert result["n_lane_changes"] == pytest.approx(4 / 3)
    # reward_F per step: 0.5, 1.0, 2.0; reward_L per decision (ceil(4/2) = 2 windows).
    assert result["reward_F"] == pytest.approx((0.5 + 1.0 + 2.0) / 3)
    assert result["reward_L"] == pytest.approx(
        (4 * 1.0 / 2 + 4 * 2.0 / 2 + 4 * 4.0 / 2) / 3
    )
    # Over the one exited trip (CAV 0) only.
    assert result["n_exited"] == 1
    assert result["n_braking_exited"] == pytest.approx(2.0)
    assert result["travel_time_exited"] == pytest.approx(4.0)
    assert result["energy_exited"] == pytest.approx(0.4)
    assert result["n_lane_changes_exited"] == pytest.approx(2.0)


def test_metrics__no_cav_appeared_gives_nan_averages():
    metrics = EpisodeMetrics(RampConfig(n_cavs=3, max_vehicles=5))
    result = metrics.summary()
    assert result["success_rate"] == 0.0 and result["n_appeared"] == 0
    assert result["not_entered_rate"] == 1.0  # every CAV still pending
    assert np.isnan(result["travel_time"]) and np.isnan(result["reward_F"])
    assert result["n_exited"] == 0 and np.isnan(result["travel_time_exited"])


def test_metrics__reset_clears_the_sums():
    cfg = RampConfig(n_cavs=3, max_vehicles=5)
    metrics = EpisodeMetrics(cfg)
    sim = SimpleNamespace(appear_time=np.zeros(3), outcome_time=np.full(3, np.nan))
    metrics.appeared(np.ones(3, dtype=bool), sim)
    metrics.step(sim, report((D, D, D), energy=5.0), np.ones(3), np.ones(3))
    metrics.reset()
    assert metrics.summary()["n_appeared"] == 0
    assert not metrics.energy.any() and not metrics.n_steps.any()


def test_metrics__lane_changes_add_up_to_the_simulators_counts():
    """In the default traffic the per-trip counts are the simulator's own."""
    env = MixedAutonomyRampEnv()
    policy = ScriptedPolicy(env, "slow_lane")
    result = drive_episode(policy, seed=3)
    started = env.simulator.state.n_lane_changes[: env.cfg.n_cavs]
    assert result["n_appeared"] == env.cfg.n_cavs
    assert result["n_lane_changes"] * result["n_appeared"] == pytest.approx(
        started.sum()
    )
    # the slow-lane driver merges and takes the exit: at least two per exit
    assert result["n_exited"] > 0 and result["n_lane_changes_exited"] >= 2.0
