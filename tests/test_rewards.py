"""Reward terms of both dimensions on hand-made cases."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from mixed_autonomy_env.config import RampConfig, from_mapping
from mixed_autonomy_env.rewards import (
    F_TERMS,
    L_TERMS,
    LaneChangeHistory,
    RewardConfig,
    RewardTracker,
    follow_reward_terms,
    lane_reward_terms,
    safety_penalty,
    total,
)
from mixed_autonomy_env.sim.state import Outcome, TrafficState

M = 3
CFG = RampConfig(n_cavs=M, max_vehicles=6, reward=RewardConfig())
NO_RISK = -np.ones((M, 6))
DRIVING = np.full(M, int(Outcome.DRIVING))
NONE = np.zeros(M, dtype=bool)


def make_state(cavs):
    """CAVs (x, lane, speed) in slots 0..; None leaves a slot empty."""
    state = TrafficState.empty(6, M)
    for slot, cav in enumerate(cavs):
        if cav is not None:
            x, lane, speed = cav
            state.active[slot] = True
            state.x[slot], state.speed[slot] = x, speed
            state.lane[slot] = state.target_lane[slot] = lane
    return state


def lane_terms(
    state,
    kappa=NO_RISK,
    recent=None,
    finished=NONE,
    outcome=DRIVING,
    refused=NONE,
    cfg=CFG,
):
    recent = np.zeros(M) if recent is None else recent
    return lane_reward_terms(state, kappa, recent, refused, finished, outcome, cfg)


def follow_terms(
    state, kappa=NO_RISK, accel=None, energy=None, finished=NONE, outcome=DRIVING
):
    accel = np.zeros(M) if accel is None else accel
    energy = np.zeros(M) if energy is None else energy
    return follow_reward_terms(state, kappa, accel, energy, finished, outcome, CFG)


def test_safety_penalty__zero_without_risk_and_weight_at_full_risk():
    assert safety_penalty(np.array([-1.0, -1.0]), 3.0, 0.5) == pytest.approx(0.0)
    assert safety_penalty(np.array([1.0, -1.0]), 3.0, 0.5) == pytest.approx(-0.5)
    # κ = 0: (3^1 - 1) / (3^2 - 1) = 0.25 of the weight.
    assert safety_penalty(np.array([0.0]), 3.0, 1.0) == pytest.approx(-0.25)


def test_terms__have_the_documented_names_and_shapes():
    state = make_state([(300.0, 1, 20.0)] * M)
    assert tuple(lane_terms(state)) == L_TERMS
    assert tuple(follow_terms(state)) == F_TERMS
    assert all(v.shape == (M,) for v in lane_terms(state).values())


def test_lane_safety__uses_only_the_adjacent_lane_neighbours():
    state = make_state([(300.0, 1, 20.0)] * M)
    kappa = NO_RISK.copy()
    kappa[0, [0, 3]] = 1.0  # front and rear: F's business
    kappa[1, 1] = 1.0  # left front
    l_safety = lane_terms(state, kappa)["safety"]
    f_safety = follow_terms(state, kappa)["safety"]
    r = CFG.reward
    assert l_safety.tolist() == pytest.approx([0.0, -r.lane_safety_weight, 0.0])
    assert f_safety.tolist() == pytest.approx([-2 * r.follow_safety_weight, 0.0, 0.0])


def test_fast_lane_reward__paid_per_metre_in_lane_2_within_the_zone():
    r = CFG.reward
    state = make_state(
        [(300.0, 2, 25.0), (300.0, 1, 25.0), (CFG.merge_start + 460.0, 2, 25.0)]
    )
    f1 = lane_terms(state)["fast_lane"]
    assert f1[0] == pytest.approx(r.fast_lane_reward * 25.0 * CFG.dt / r.fast_lane_zone)
    assert f1[1] == 0.0 and f1[2] == 0.0  # other lane; past the zone


def test_slow_lane_reward__lane_0_or_deceleration_lane_near_the_exit():
    r = CFG.reward
    state = make_state([(800.0, 0, 15.0), (800.0, -1, 15.0), (800.0, 1, 15.0)])
    f2 = lane_terms(state)["slow_lane"]
    expected = r.slow_lane_reward * 15.0 * CFG.dt / r.slow_lane_zone
    assert f2.tolist() == pytest.approx([expected, expected, 0.0])
    far = make_state([(300.0, 0, 15.0)] * M)
    assert not lane_terms(far)["slow_lane"].any()


def test_lane_change_comfort__linear_in_recent_lane_changes():
    state = make_state([(300.0, 1, 20.0)] * M)
    f3 = lane_terms(state, recent=np.array([0, 1, 2]))["lane_change"]
    w = CFG.reward.lane_change_penalty
    assert f3.tolist() == pytest.approx([0.0, -w, -2 * w])


def test_guard_refusal__charged_per_refused_command_only_when_set():
    state = make_state([(300.0, 1, 20.0)] * M)
    refused = np.array([True, False, True])
    assert not np.any(lane_terms(state, refused=refused)["guard_refusal"])
    cfg = RampConfig(
        n_cavs=M,
        max_vehicles=6,
        cav_safe_braking=5.0,
        reward=RewardConfig(guard_refusal_penalty=7.0),
    )
    terms = lane_terms(state, refused=refused, cfg=cfg)
    assert terms["guard_refusal"].tolist() == [-7.0, 0.0, -7.0]


def test_guard_refusal_penalty__without_the_guard__raises():
    with pytest.raises(ValueError, match="guard_refusal_penalty.*cav_safe_braking"):
        RampConfig(reward=RewardConfig(guard_refusal_penalty=5.0))
    with pytest.raises(ValueError, match="guard_refusal_penalty.*cav_safe_braking"):
        from_mapping(RampConfig, {"reward": {"guard_refusal_penalty": 5.0}})


def test_terminal_terms__on_the_finishing_step_only():
    r = CFG.reward
    state = make_state([None, None, None])
    outcome = np.array([Outcome.EXITED, Outcome.MISSED_EXIT, Outcome.CRASHED])
    finished = np.ones(M, dtype=bool)
    lane = lane_terms(state, finished=finished, outcome=outcome)
    follow = follow_terms(state, finished=finished, outcome=outcome)
    assert lane["exit"].tolist() == [r.exit_bonus, 0.0, 0.0]
    assert lane["missed_exit"].tolist() == [0.0, -r.missed_exit_penalty, 0.0]
    assert lane["crash"].tolist() == [0.0, 0.0, -r.lane_crash_penalty]
    assert follow["crash"].tolist() == [0.0, 0.0, -r.follow_crash_penalty]
    assert total(lane)[0] == r.exit_bonus  # nothing else for a CAV off the road
    later = lane_terms(state, finished=NONE, outcome=outcome)
    assert not total(later).any()


def test_speed_reward__inside_the_lane_range_rewarded_outside_penalised():
    r = CFG.reward
    # lane 0 (10-20): 15 inside; lane 1 (15-27): 12 is 3 below; lane 2: 34 inside
    state = make_state([(300.0, 0, 15.0), (300.0, 1, 12.0), (300.0, 2, 34.0)])
    f4 = follow_terms(state)["speed"]
    assert f4[0] == pytest.approx(r.speed_reward * (15.0 - 10.0) / (35.0 - 10.0))
    assert f4[1] == pytest.approx(-3.0 * r.speed_range_penalty)
    assert f4[2] > f4[0] > 0.0 > f4[1]
    speeding = make_state([(300.0, 0, 25.0), (800.0, -1, 25.0), (300.0, 0, 20.0)])
    f4 = follow_terms(speeding)["speed"]
    assert f4[0] == f4[1] == pytest.approx(-5.0 * r.speed_range_penalty)
    assert f4[2] > 0.0  # the bound itself is inside


def test_comfort_and_energy__penalties_grow_linearly():
    r = CFG.reward
    state = make_state([(300.0, 1, 20.0)] * M)
    terms = follow_terms(
        state, accel=np.array([1.5, -4.0, 3.0]), energy=np.array([0.0, 1.0e6, 5.0e5])
    )
    assert terms["comfort"].tolist() == pytest.approx(
        [0.0, -2.0 * r.comfort_penalty, -1.0 * r.comfort_penalty]
    )
    assert terms["energy"].tolist() == pytest.approx(
        [0.0, -r.energy_penalty, -0.5 * r.energy_penalty]
    )


def test_no_risk_cruise__has_no_penalty_at_all():
    state = make_state([(300.0, 2, 25.0)] * M)
    lane, follow = lane_terms(state), follow_terms(state)
    for name in ("safety", "lane_change", "missed_exit", "crash"):
        assert not lane[name].any()
    for name in ("safety", "comfort", "energy", "crash"):
        assert not follow[name].any()
    assert (follow["speed"] > 0).all() and (lane["fast_lane"] > 0).all()


def test_lane_change_history__counts_changes_within_the_window():
    history = LaneChangeHistory(M)
    history.record(np.array([True, True, False]), 1.0)
    history.record(np.array([True, False, False]), 4.0)
    assert history.count(4.0, 5.0).tolist() == [2, 1, 0]
    assert history.count(6.5, 5.0).tolist() == [1, 0, 0]
    history.forget(np.array([True, False, False]))
    assert history.count(4.0, 5.0).tolist() == [0, 1, 0]


def test_tracker__pays_l_terms_summed_over_the_window_and_f_every_step():
    tracker = RewardTracker(CFG)
    state = make_state([(300.0, 2, 25.0)] * M)
    sim = SimpleNamespace(state=state, time=0.0)
    report = SimpleNamespace(
        appeared=np.array([False, False, True]),
        lane_change_started=NONE,
        lane_change_refused=NONE,
        finished=NONE,
        outcome=DRIVING,
        accel=np.zeros(M),
        energy=np.zeros(M),
    )
    f1 = lane_terms(state)["fast_lane"][0]
    paid = []
    for step in range(5):
        sim.time = 0.1 * (step + 1)
        closes = np.full(M, step == 4)
        reward_l, reward_f, terms = tracker.step(sim, report, NO_RISK, closes)
        paid.append(reward_l)
        assert reward_f[0] == pytest.approx(follow_terms(state)["speed"][0])
        assert reward_f[2] == 0.0  # appeared this step: did not act
        assert sum(terms[f"L/{n}"] for n in L_TERMS) == pytest.approx(reward_l)
    assert not np.any(paid[:4])
    assert paid[4][0] == pytest.approx(5 * f1)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("c1", 1.0),
        ("c2", 0.5),
        ("exit_bonus", -1.0),
        ("fast_lane_zone", 0.0),
        ("energy_penalty", float("nan")),
        ("lane_speed_ranges", ((10.0, 20.0), (15.0, 27.0))),
        ("lane_speed_ranges", ((20.0, 10.0), (15.0, 27.0), (20.0, 35.0))),
    ],
)
def test_reward_config__bad_values_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        RewardConfig(**{field: value})


def test_reward_config__ranges_from_lists_become_tuples():
    cfg = RewardConfig(lane_speed_ranges=[[10, 20], [15, 27], [20, 35]])
    assert cfg.lane_speed_ranges == ((10.0, 20.0), (15.0, 27.0), (20.0, 35.0))
