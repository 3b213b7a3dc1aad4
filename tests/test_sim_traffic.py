"""Physics invariants, traffic generation, CAV outcomes and determinism."""

from __future__ import annotations

import numpy as np
import pytest

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.road import AUX_LANE, FAST_LANE, SLOW_LANE
from mixed_autonomy_env.scripted import ScriptedDriver
from mixed_autonomy_env.sim import LaneOccupancy, Outcome, RampSimulator

EMPTY = RampConfig(hv_flows=(0.0, 0.0, 0.0), n_cavs=1)
KEEP = np.zeros(1, dtype=np.int64)


def _run(sim: RampSimulator, driver: ScriptedDriver, check=None) -> None:
    while not sim.done:
        accel, lane = driver.act(sim)
        before = sim.state.copy()
        sim.step(accel, lane)
        if check is not None:
            check(before, sim)


def test_lone_vehicle__approaches_its_desired_speed():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    hv = sim.add_vehicle(FAST_LANE, 0.0, 10.0, desired_speed=22.0)
    driver = ScriptedDriver("slow_lane")
    for _ in range(300):
        accel, lane = driver.act(sim)
        sim.step(accel, lane)
    assert sim.state.speed[hv] == pytest.approx(22.0, abs=0.5)
    assert sim.state.speed[hv] <= 22.0


def _invariants(before, sim: RampSimulator) -> None:
    s = sim.state
    both = before.active & s.active & (before.uid == s.uid)
    assert (s.x[both] >= before.x[both]).all(), "a vehicle moved backwards"
    assert (s.speed[s.active] >= 0).all()
    assert (s.speed[s.active] <= sim.cfg.speed_limit + 1e-9).all()


@pytest.mark.parametrize("seed", range(3))
def test_random_commands__speeds_in_range_and_nobody_moves_backwards(seed):
    sim = RampSimulator(RampConfig())
    sim.reset(seed)
    rng = np.random.default_rng(seed)
    while not sim.done:
        before = sim.state.copy()
        sim.step(rng.uniform(-8, 8, 5), rng.integers(-1, 2, 5))
        _invariants(before, sim)


def test_twenty_episodes__no_hv_hv_collision_with_scripted_cavs():
    sim = RampSimulator(RampConfig())
    for seed in range(20):
        sim.reset(seed)
        _run(sim, ScriptedDriver("fast_lane"), _invariants)
        assert sim.hv_collisions == 0, f"HV-HV collision in seed {seed}"


def _park_on_the_deceleration_lane(sim: RampSimulator) -> None:
    """Keep the one CAV out of the traffic: standing on the deceleration lane."""
    s = sim.state
    s.x[0] = sim.cfg.diverge_start + 10.0
    s.lane[0] = s.target_lane[0] = AUX_LANE
    s.speed[0] = 0.0


def test_inflow__poisson_arrival_rates_over_a_long_run():
    cfg = RampConfig(episode_seconds=1200.0, n_cavs=1, cav_spawn_window=0.0)
    sim = RampSimulator(cfg)
    sim.reset(3)
    _park_on_the_deceleration_lane(sim)
    while not sim.done:
        sim.step(np.zeros(1), KEEP)
    assert sim.outcome[0] == Outcome.TIMEOUT
    expected = np.asarray(cfg.hv_flows) * cfg.episode_seconds / 3600.0
    # Poisson counts: allow 4 standard deviations.
    assert (np.abs(sim.arrivals - expected) <= 4 * np.sqrt(expected)).all()
    inserted_rate = sim.inserted / cfg.episode_seconds * 3600.0
    assert inserted_rate == pytest.approx(cfg.hv_flows, rel=0.25)
    assert sim.inserted.sum() + sim.pending_insertions.sum() == sim.arrivals.sum()
    assert sim.hv_collisions == 0


def test_prefill__matches_density_with_safe_gaps():
    sim = RampSimulator(RampConfig())
    per_lane = []
    for seed in range(10):
        sim.reset(seed)
        s = sim.state
        hv = s.active & ~s.is_cav
        per_lane.append([np.sum(hv & (s.lane == k)) for k in range(3)])
        for k in range(3):
            xs = np.sort(s.x[hv & (s.lane == k)])
            gap = sim.driver.desired_gap(sim.cfg.hv_lane_speeds[k], 0.0)
            assert (np.diff(xs) >= gap - 1e-9).all()
    density = np.asarray(sim.cfg.hv_flows) / 3600 / np.asarray(sim.cfg.hv_lane_speeds)
    expected = density * sim.cfg.road_length
    assert np.mean(per_lane, axis=0) == pytest.approx(expected, rel=0.3)


def test_max_vehicles__respected_and_deferred_insertions_counted():
    cfg = RampConfig(max_vehicles=15, hv_flows=(2000.0, 2000.0, 2000.0))
    sim = RampSimulator(cfg)
    sim.reset(0)
    driver = ScriptedDriver("fast_lane")
    while not sim.done:
        sim.step(*driver.act(sim))
        assert sim.state.active.sum() <= 15
    assert sim.deferred_insertions > 0


def test_scripted_fast_lane_cav__merges_uses_fast_lane_and_exits():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    lanes = []
    driver = ScriptedDriver("fast_lane")
    while not sim.done:
        lanes.append(int(sim.state.lane[0]))
        sim.step(*driver.act(sim))
    assert sim.outcome[0] == Outcome.EXITED
    assert {AUX_LANE, SLOW_LANE, FAST_LANE} <= set(lanes)
    assert sim.outcome_time[0] < sim.cfg.episode_seconds


def test_scripted_middle_lane_cav__misses_the_exit():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    _run(sim, ScriptedDriver("middle_lane"))
    assert sim.outcome[0] == Outcome.MISSED_EXIT


def test_cav_that_never_merges__crashes_at_the_end_of_the_acceleration_lane():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.step(np.zeros(1), KEEP)
    while not sim.done:
        sim.step(np.zeros(1), KEEP)  # 15 m/s, never a lane command
    assert sim.outcome[0] == Outcome.CRASHED
    expected = sim.cfg.merge_end / sim.cfg.cav_initial_speed
    assert sim.outcome_time[0] == pytest.approx(expected, abs=2 * sim.cfg.dt)


def test_cav_still_driving_at_the_limit__times_out():
    cfg = RampConfig(
        hv_flows=(0.0, 0.0, 0.0), n_cavs=1, episode_seconds=20.0, cav_spawn_window=0
    )
    sim = RampSimulator(cfg)
    sim.reset(0)
    sim.state.x[0] = cfg.merge_start  # let it merge, then crawl
    sim.step(np.zeros(1), np.array([-1]))
    while not sim.done:
        sim.step(np.full(1, -5.0), KEEP)
    assert sim.outcome[0] == Outcome.TIMEOUT
    assert sim.outcome_time[0] == pytest.approx(20.0)


def test_cav_due_on_the_last_step__never_appears():
    # E.g. a CAV waiting behind a stalled one that the time limit removes.
    cfg = RampConfig(
        hv_flows=(0.0, 0.0, 0.0), n_cavs=2, episode_seconds=5.0, cav_spawn_window=0
    )
    sim = RampSimulator(cfg)
    sim.reset(0)
    sim.spawn_time[1] = cfg.episode_seconds
    while not sim.done:
        report = sim.step(np.zeros(2), np.zeros(2, dtype=np.int64))
    assert not report.appeared[1]
    assert sim.outcome.tolist() == [Outcome.TIMEOUT, Outcome.PENDING]
    assert np.isnan(sim.appear_time[1])


def test_rear_ending_an_hv__crashes_the_cav_only():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.state.x[0] = 100.0
    sim.step(np.zeros(1), np.array([-1]))  # merge into lane 0
    for _ in range(30):
        sim.step(np.zeros(1), KEEP)
    hv = sim.add_vehicle(SLOW_LANE, float(sim.state.x[0]) + 8.0, 0.0, 1.0)
    while not sim.done:
        sim.step(np.full(1, 3.0), KEEP)
    assert sim.outcome[0] == Outcome.CRASHED
    assert sim.state.active[hv]
    assert sim.hv_collisions == 0


def test_lane_change__takes_its_duration_and_occupies_both_lanes():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.state.x[0] = 100.0
    report = sim.step(np.zeros(1), np.array([-1]))
    assert report.lane_change_started[0]
    occ = LaneOccupancy.of(sim.state)
    assert 0 in occ.vehicles[occ.lanes == AUX_LANE]
    assert 0 in occ.vehicles[occ.lanes == SLOW_LANE]
    steps = 1
    while sim.state.changing[0]:
        report = sim.step(np.zeros(1), np.array([-1]))
        assert report.lane_command_ignored[0], "a command mid-change must be ignored"
        steps += 1
    assert steps * sim.cfg.dt == pytest.approx(sim.cfg.lane_change_duration, abs=0.11)
    assert sim.state.lane[0] == SLOW_LANE


@pytest.mark.parametrize(
    ("x", "lane", "command"),
    [
        (100.0, FAST_LANE, -1),  # left of the fast lane
        (400.0, SLOW_LANE, 1),  # right of lane 0 away from the off-ramp
        (30.0, AUX_LANE, -1),  # on the on-ramp, before the acceleration lane
        (100.0, AUX_LANE, 1),  # right of the acceleration lane
    ],
)
def test_lane_command_off_the_road__is_ignored_and_reported(x, lane, command):
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.state.x[0] = x
    sim.state.lane[0] = sim.state.target_lane[0] = lane
    report = sim.step(np.zeros(1), np.array([command]))
    assert report.lane_command_ignored[0]
    assert not sim.state.changing[0]


@pytest.mark.parametrize("locked", [False, True])
def test_deceleration_lane_locked__a_cav_on_it_cannot_change_back(locked):
    cfg = RampConfig(
        hv_flows=(0.0, 0.0, 0.0), n_cavs=1, deceleration_lane_locked=locked
    )
    sim = RampSimulator(cfg)
    sim.reset(0)
    sim.state.x[0] = 800.0
    sim.state.lane[0] = sim.state.target_lane[0] = AUX_LANE
    report = sim.step(np.zeros(1), np.array([-1]))  # back toward lane 0
    assert report.lane_change_started[0] == (not locked)
    assert report.lane_command_ignored[0] == locked
    assert not report.lane_change_refused[0]  # not the guard's refusal
    # The acceleration lane's merge is untouched by the lock.
    sim.reset(0)
    sim.state.x[0] = 100.0
    assert sim.step(np.zeros(1), np.array([-1])).lane_change_started[0]


@pytest.mark.parametrize("value", [1, "yes", None])
def test_deceleration_lane_locked__not_a_bool__raises(value):
    with pytest.raises(ValueError, match="deceleration_lane_locked"):
        RampConfig(deceleration_lane_locked=value)


# (x [m], lane, locked) -> allowed (left, keep, right); road of RampConfig().
ALLOWED_CASES = [
    ((40.0, AUX_LANE, False), (False, True, False)),  # on-ramp: before the merge
    ((100.0, AUX_LANE, False), (True, True, False)),  # acceleration lane
    ((100.0, SLOW_LANE, False), (True, True, False)),  # no lane right of lane 0
    ((500.0, FAST_LANE, False), (False, True, True)),  # no lane left of lane 2
    ((800.0, SLOW_LANE, False), (True, True, True)),  # onto the deceleration lane
    ((800.0, AUX_LANE, False), (True, True, False)),  # back off it
    ((800.0, AUX_LANE, True), (False, True, False)),  # ... unless locked
]


@pytest.mark.parametrize(("where", "expected"), ALLOWED_CASES)
def test_lane_commands_allowed__follows_the_road(where, expected):
    x, lane, locked = where
    cfg = RampConfig(
        hv_flows=(0.0, 0.0, 0.0), n_cavs=1, deceleration_lane_locked=locked
    )
    sim = RampSimulator(cfg)
    sim.reset(0)
    sim.state.x[0] = x
    sim.state.lane[0] = sim.state.target_lane[0] = lane
    assert tuple(sim.lane_commands_allowed()[0]) == expected
    for column, command in enumerate((-1, 0, 1)):  # what a step then does
        sim.reset(0)
        sim.state.x[0] = x
        sim.state.lane[0] = sim.state.target_lane[0] = lane
        report = sim.step(np.zeros(1), np.array([command]))
        assert report.lane_change_started[0] == (expected[column] and command != 0)
        assert report.lane_command_ignored[0] == (not expected[column])


def test_lane_commands_allowed__only_keep_while_changing_or_off_the_road():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.state.x[0] = 500.0
    sim.state.lane[0] = sim.state.target_lane[0] = 1
    assert sim.step(np.zeros(1), np.array([-1])).lane_change_started[0]
    assert tuple(sim.lane_commands_allowed()[0]) == (False, True, False)
    sim.state.active[0] = False
    assert tuple(sim.lane_commands_allowed()[0]) == (False, True, False)


GUARDED = RampConfig(hv_flows=(0.0, 0.0, 0.0), n_cavs=1, cav_safe_braking=4.0)


@pytest.mark.parametrize(
    ("hv_x", "hv_speed", "guarded_starts"),
    [
        (100.0, 15.0, False),  # right beside the CAV: an overlap
        (104.0, 15.0, False),  # centres 4 m apart: the bodies overlap by 1 m
        (107.0, 15.0, True),  # 2 m ahead at the CAV's speed: nothing closes
        (110.0, 5.0, False),  # 5 m ahead, 10 m/s slower: 10 m/s^2 to stop
        (88.0, 25.0, False),  # 7 m behind, 10 m/s faster: 8.3 m/s^2 to stop
        (60.0, 25.0, True),  # 35 m behind, 10 m/s faster: 1.5 m/s^2
        (160.0, 5.0, True),  # 55 m ahead, 10 m/s slower: 0.9 m/s^2
    ],
)
def test_cav_safe_braking__starts_only_changes_into_a_safe_gap(
    hv_x, hv_speed, guarded_starts
):
    for cfg, expected in ((EMPTY, True), (GUARDED, guarded_starts)):
        sim = RampSimulator(cfg)
        sim.reset(0)
        sim.state.x[0] = 100.0
        sim.add_vehicle(SLOW_LANE, hv_x, hv_speed, hv_speed)
        report = sim.step(np.zeros(1), np.array([-1]))  # merge into lane 0
        assert report.lane_change_started[0] == expected
        assert report.lane_command_ignored[0] == (not expected)
        assert report.lane_change_refused[0] == (not expected)
        assert sim.state.changing[0] == expected


def test_cav_safe_braking__reports_only_its_own_refusals():
    """A command ignored for another reason (mid-change) is not a refusal."""
    sim = RampSimulator(GUARDED)
    sim.reset(0)
    sim.state.x[0] = 100.0
    assert sim.step(np.zeros(1), np.array([-1])).lane_change_started[0]
    sim.add_vehicle(SLOW_LANE, sim.state.x[0], 15.0, 15.0)  # one the guard refuses
    report = sim.step(np.zeros(1), np.array([-1]))
    assert report.lane_command_ignored[0]
    assert not report.lane_change_refused[0]


@pytest.mark.parametrize("value", [0.0, -2.0, float("nan"), "2"])
def test_cav_safe_braking__bad_value__raises(value):
    with pytest.raises(ValueError, match="cav_safe_braking"):
        RampConfig(cav_safe_braking=value)


def test_energy__follows_the_power_model():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    v, a, dt = 15.0, 1.0, sim.cfg.dt
    report = sim.step(np.full(1, a), KEEP)
    m, g = 1200.0, 9.81
    power = m * v * a + m * g * 0.005 * v + 0.5 * 1.225 * 2.6 * 0.3 * v**3
    assert report.energy[0] == pytest.approx(power * dt)
    report = sim.step(np.full(1, -5.0), KEEP)
    assert report.energy[0] == 0.0  # braking: no negative power


def _rollout(seed: int, steps: int) -> dict[str, np.ndarray]:
    sim = RampSimulator(RampConfig(record_trajectories=True))
    sim.reset(seed)
    rng = np.random.default_rng(123)
    for _ in range(steps):
        if sim.done:
            break
        sim.step(rng.uniform(-2, 2, 5), rng.integers(-1, 2, 5))
    return {**sim.trajectories(), "x_now": sim.state.x.copy()}


def test_same_seed_and_commands__bit_identical_trajectories():
    a, b = _rollout(7, 1500), _rollout(7, 1500)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_different_seeds__differ():
    a, b = _rollout(7, 50), _rollout(8, 50)
    assert not np.array_equal(a["x_now"], b["x_now"])


@pytest.mark.parametrize(
    ("commands", "message"),
    [
        ((np.zeros(2), KEEP), "shape"),
        ((np.array([np.nan]), KEEP), "finite"),
        ((np.array([np.inf]), KEEP), "finite"),
        ((np.zeros(1), np.array([2])), "lane_command"),
        ((np.zeros(1), np.array([0.5])), "lane_command"),
    ],
)
def test_bad_commands__raise_value_error(commands, message):
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    with pytest.raises(ValueError, match=message):
        sim.step(*commands)


def test_step_after_the_episode__raises():
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    while not sim.done:
        sim.step(np.zeros(1), KEEP)
    with pytest.raises(ValueError, match="reset"):
        sim.step(np.zeros(1), KEEP)


def test_hv_hv_overlap__is_counted():
    # The counter the collision checks rely on must be able to fail.
    sim = RampSimulator(EMPTY)
    sim.reset(0)
    sim.add_vehicle(SLOW_LANE, 500.0, 10.0)
    sim.add_vehicle(SLOW_LANE, 502.0, 10.0)
    report = sim.step(np.zeros(1), KEEP)
    assert report.hv_collisions == 1
    assert sim.hv_collisions == 1
