"""IDM and MOBIL over arrays agree with highway-env's IDMVehicle."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle

from mixed_autonomy_env.sim.idm import (
    DriverParams,
    follower_acceleration,
    mobil_gain,
    mobil_pairs,
)
from mixed_autonomy_env.sim.lanes import LaneOccupancy
from mixed_autonomy_env.sim.state import TrafficState


def _road(lanes: int) -> Road:
    net = RoadNetwork.straight_road_network(lanes=lanes, length=10000, speed_limit=40)
    return Road(network=net, np_random=np.random.RandomState(0))


def test_driver_params__read_from_highway_env():
    p = DriverParams()
    assert p.time_wanted == IDMVehicle.TIME_WANTED
    assert p.distance_wanted == IDMVehicle.DISTANCE_WANTED
    assert p.politeness == IDMVehicle.POLITENESS
    assert p.lane_change_delay == IDMVehicle.LANE_CHANGE_DELAY


def test_idm_acceleration__equals_highway_env_on_random_pairs():
    rng = np.random.default_rng(0)
    road = _road(1)
    lane = road.network.get_lane(("0", "1", 0))
    p = DriverParams()
    for _ in range(300):
        x_f = rng.uniform(0, 500)
        x_l = x_f + rng.uniform(5.5, 150)
        v_f, v_l, v0 = rng.uniform(0, 35, 3)
        follower = IDMVehicle(road, lane.position(x_f, 0), speed=v_f, target_speed=v0)
        leader = IDMVehicle(road, lane.position(x_l, 0), speed=v_l)
        expected = follower.acceleration(follower, leader)
        free = follower.acceleration(follower, None)
        x = np.array([x_f, x_l])
        speed = np.array([v_f, v_l])
        target = np.array([v0, 30.0])
        ours = follower_acceleration(p, x, speed, target, np.array([0]), np.array([1]))
        ours_free = follower_acceleration(
            p, x, speed, target, np.array([0]), np.array([-1])
        )
        assert ours[0] == pytest.approx(expected, abs=1e-6)
        assert ours_free[0] == pytest.approx(free, abs=1e-6)


def test_follower_acceleration__no_follower_is_zero():
    p = DriverParams()
    a = follower_acceleration(
        p, np.zeros(1), np.zeros(1), np.ones(1), np.array([-1]), np.array([0])
    )
    assert a[0] == 0.0


def _our_mobil(xs, lanes, speeds, targets, ego: int, new_lane: int) -> bool:
    """Our MOBIL decision for vehicle ``ego`` of a hand-built state."""
    n = len(xs)
    s = TrafficState.empty(n, 0)
    s.active[:] = True
    s.x[:] = xs
    s.lane[:] = s.target_lane[:] = lanes
    s.speed[:] = speeds
    occ = LaneOccupancy.of(s)
    e = np.array([ego])
    old_front, old_rear = occ.neighbours(s.x[e], s.lane[e], exclude=e)
    new_front, new_rear = occ.neighbours(s.x[e], np.array([new_lane]), exclude=e)
    followers, leaders = mobil_pairs(e, old_front, old_rear, new_front, new_rear)
    p = DriverParams()
    a = follower_acceleration(p, s.x, s.speed, np.asarray(targets), followers, leaders)
    gain, safe = mobil_gain(p, a)
    return bool(safe[0] and gain[0] >= p.lane_change_min_acc_gain)


def _highway_env_mobil(xs, lanes, speeds, targets, ego: int, new_lane: int) -> bool:
    road = _road(2)
    # highway-env lane 0 is our lane 1 here: only the ordering matters. The
    # lane starts at 0, so shift everyone onto it.
    vehicles = [
        IDMVehicle(
            road,
            road.network.get_lane(("0", "1", 1 - ln)).position(x + 100.0, 0),
            speed=v,
            target_speed=t,
        )
        for x, ln, v, t in zip(xs, lanes, speeds, targets, strict=True)
    ]
    road.vehicles = vehicles
    return bool(vehicles[ego].mobil(("0", "1", 1 - new_lane)))


@pytest.mark.parametrize(
    "case",
    [
        # slow leader ahead, free lane beside: change
        ([0.0, 20.0], [0, 0], [20.0, 8.0], [25.0, 8.0], 0, 1),
        # slow leader but a fast follower right behind in the new lane: stay
        ([0.0, 20.0, -8.0], [0, 0, 1], [20.0, 8.0, 25.0], [25.0, 8.0, 25.0], 0, 1),
        # nothing to gain: free road ahead
        ([0.0], [0], [20.0], [20.0], 0, 1),
        # a slower leader in the new lane too
        ([0.0, 25.0, 15.0], [0, 0, 1], [20, 10, 5], [25, 10, 5], 0, 1),
    ],
)
def test_mobil__agrees_with_highway_env_on_hand_built_cases(case):
    assert _our_mobil(*case) == _highway_env_mobil(*case)


def test_mobil__agrees_with_highway_env_on_random_cases():
    rng = np.random.default_rng(1)
    agree = 0
    for _ in range(200):
        n = 5
        xs = np.sort(rng.uniform(0, 150, n))
        xs += np.arange(n) * 6.0  # no overlaps
        lanes = rng.integers(0, 2, n)
        speeds = rng.uniform(5, 30, n)
        targets = rng.uniform(15, 30, n)
        ego = int(rng.integers(n))
        new_lane = 1 - int(lanes[ego])
        args = (xs, lanes, speeds, targets, ego, new_lane)
        agree += _our_mobil(*args) == _highway_env_mobil(*args)
    assert agree == 200


def test_neighbours__a_vehicle_beside_at_the_same_position_is_seen():
    # Two HVs entering adjacent lanes in the same step sit at x = 0 both: each
    # must see the other (as ahead) when looking at the other's lane.
    s = TrafficState.empty(3, 0)
    s.active[:] = True
    s.x[:] = [0.0, 0.0, 30.0]
    s.lane[:] = s.target_lane[:] = [0, 1, 0]
    occ = LaneOccupancy.of(s)
    front, rear = occ.neighbours(s.x[:2], np.array([1, 0]), exclude=np.arange(2))
    assert front.tolist() == [1, 0]
    own_front, own_rear = occ.neighbours(s.x[:1], s.lane[:1], exclude=np.arange(1))
    assert own_front.tolist() == [2] and own_rear.tolist() == [-1]
