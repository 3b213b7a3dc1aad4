"""κ, the standard safety distance coefficient, on hand-built traffic states."""

from __future__ import annotations

import numpy as np
import pytest

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.observation.safety import (
    FRONT,
    LEFT_FRONT,
    LEFT_REAR,
    REAR,
    RIGHT_FRONT,
    RIGHT_REAR,
    SafetyDistanceParams,
    neighbour_slots,
    safety_coefficient,
    safety_coefficients,
    safety_distance,
)
from mixed_autonomy_env.sim.lanes import LaneOccupancy
from mixed_autonomy_env.sim.state import TrafficState

CFG = RampConfig()


def make_state(vehicles: list[tuple[float, int, float]], n_slots: int = 8, m: int = 2):
    """Vehicles (x, lane, speed) in slots 0.. (the first m are CAV slots)."""
    state = TrafficState.empty(n_slots, m)
    for slot, (x, lane, speed) in enumerate(vehicles):
        state.active[slot] = True
        state.uid[slot] = slot
        state.x[slot] = x
        state.lane[slot] = state.target_lane[slot] = lane
        state.speed[slot] = speed
    return state


def kappa_of(state: TrafficState) -> np.ndarray:
    return safety_coefficients(state, LaneOccupancy.of(state), CFG)


def test_safety_distance__matches_the_four_stage_formula_by_hand():
    # v_e = 20, v_f = 10: 0.4*20 + 0.12*10 + (400 - 100)/12 + 0.6 = 34.8 m
    assert safety_distance(20.0, 10.0) == pytest.approx(34.8)
    # A faster leader adds nothing beyond the reaction distance and d.
    assert safety_distance(10.0, 20.0) == pytest.approx(0.4 * 10.0 + 0.6)


def test_safety_coefficient__hand_computed_gap_overlap_and_clip():
    # Equal speeds 20 m/s: D_sf = 8.6 m; gap 17.2 m -> 8.6/17.2 - 1 = -0.5.
    assert safety_coefficient(20.0, 20.0, 17.2) == pytest.approx(-0.5)
    assert safety_coefficient(20.0, 20.0, 0.0) == 1.0
    assert safety_coefficient(20.0, 20.0, -3.0) == 1.0
    assert safety_coefficient(20.0, 20.0, 4.0) == 1.0  # 8.6/4 - 1 clips to 1
    assert -1.0 < safety_coefficient(0.0, 0.0, 1e6) < -0.99


def test_kappa__same_lane_leader_and_follower_by_hand():
    # Ego (slot 0) at 100 m, 20 m/s; leader 22.2 m ahead at 10 m/s (gap 17.2).
    # Follower 25 m behind at 20 m/s (gap 20): D_sf = 8.6 -> 8.6/20 - 1.
    state = make_state([(100.0, 1, 20.0), (122.2, 1, 10.0), (75.0, 1, 20.0)])
    kappa = kappa_of(state)
    assert kappa[0, FRONT] == pytest.approx(min(34.8 / 17.2 - 1.0, 1.0))
    assert kappa[0, REAR] == pytest.approx(8.6 / 20.0 - 1.0)
    for j in (LEFT_FRONT, RIGHT_FRONT, LEFT_REAR, RIGHT_REAR):
        assert kappa[0, j] == -1.0  # no vehicle on lanes 0 and 2


def test_kappa__missing_neighbour_is_minus_one_and_empty_slots_too():
    state = make_state([(100.0, 1, 20.0)])
    kappa = kappa_of(state)
    assert np.all(kappa == -1.0)


def test_kappa__overlapping_side_vehicle_counts_as_full_risk():
    # HV on the left lane 3 m ahead: bumpers overlap (gap -2 m) -> κ = 1.
    state = make_state([(100.0, 1, 20.0), (103.0, 2, 20.0)])
    kappa = kappa_of(state)
    assert kappa[0, LEFT_FRONT] == 1.0
    assert kappa[1, RIGHT_REAR] == 1.0  # and the other way round


def test_kappa__left_of_fast_lane_does_not_exist():
    state = make_state([(100.0, 2, 20.0), (130.0, 1, 20.0)])
    nb = neighbour_slots(state, LaneOccupancy.of(state), CFG)
    assert nb[LEFT_FRONT, 0] == -1 and nb[LEFT_REAR, 0] == -1
    assert nb[RIGHT_FRONT, 0] == 1


def test_kappa__aux_lane_only_where_it_exists_and_in_the_same_part():
    # Ego in lane 0 at 200 m (beside the acceleration lane): a CAV on it counts.
    state = make_state([(200.0, 0, 15.0), (220.0, -1, 15.0), (800.0, -1, 15.0)])
    nb = neighbour_slots(state, LaneOccupancy.of(state), CFG)
    assert nb[RIGHT_FRONT, 0] == 1
    # Ego in lane 0 at 500 m: no auxiliary lane there, so no right neighbours.
    state = make_state([(500.0, 0, 15.0), (220.0, -1, 15.0), (800.0, -1, 15.0)])
    nb = neighbour_slots(state, LaneOccupancy.of(state), CFG)
    assert nb[RIGHT_FRONT, 0] == -1 and nb[RIGHT_REAR, 0] == -1
    # On the acceleration lane, the deceleration lane's vehicle is no leader.
    assert nb[FRONT, 1] == -1


def test_kappa__lane_changer_is_seen_in_both_lanes():
    # Slot 1 moves from lane 1 to lane 2 (30 % done): it is ego's leader in
    # lane 2 and still the leader of slot 2 in lane 1.
    state = make_state([(100.0, 2, 20.0), (120.0, 1, 20.0), (90.0, 1, 20.0)])
    state.target_lane[1] = 2
    state.lc_progress[1] = 0.3
    nb = neighbour_slots(state, LaneOccupancy.of(state), CFG)
    assert nb[FRONT, 0] == 1  # ego's own lane
    assert nb[FRONT, 2] == 1
    assert nb[LEFT_FRONT, 2] == 0  # nearer than the changer in lane 2


def test_safety_params__bad_value_raises_naming_it():
    with pytest.raises(ValueError, match="max_decel"):
        SafetyDistanceParams(max_decel=0.0)


def test_kappa__a_lane_changer_sees_the_leaders_of_both_its_lanes():
    # A CAV merging from the acceleration lane (x 100, 20 m/s) has just started
    # its change into lane 0, where an HV drives 12 m ahead at 12 m/s, while a
    # car on the acceleration lane is farther ahead. Its reference lane is
    # still the acceleration lane, but it already occupies lane 0 too: its
    # front κ is the HV's (the nearer leader), and its rear κ the nearer
    # follower of both lanes.
    state = make_state(
        [
            (100.0, -1, 20.0),
            (0.0, 0, 0.0),
            (112.0, 0, 12.0),
            (150.0, -1, 15.0),
            (90.0, 0, 12.0),
            (60.0, -1, 15.0),
        ]
    )
    state.active[1] = False
    state.target_lane[0] = 0
    state.lc_progress[0] = 0.2
    assert state.reference_lane[0] == -1
    kappa = kappa_of(state)
    expected_front = safety_coefficient(20.0, 12.0, 12.0 - CFG.vehicle_length)
    assert kappa[0, FRONT] == pytest.approx(float(expected_front))
    assert kappa[0, FRONT] == 1.0  # closing at 8 m/s on a 7 m gap
    expected_rear = safety_coefficient(12.0, 20.0, 10.0 - CFG.vehicle_length)
    assert kappa[0, REAR] == pytest.approx(float(expected_rear))
    # Not changing lanes: only the reference lane counts.
    state.target_lane[0], state.lc_progress[0] = -1, 0.0
    kappa = kappa_of(state)
    expected_front = safety_coefficient(20.0, 15.0, 50.0 - CFG.vehicle_length)
    assert kappa[0, FRONT] == pytest.approx(float(expected_front))
    expected_rear = safety_coefficient(15.0, 20.0, 40.0 - CFG.vehicle_length)
    assert kappa[0, REAR] == pytest.approx(float(expected_rear))
