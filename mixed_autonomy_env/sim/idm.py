"""Vectorised IDM car following and MOBIL lane changes for the human drivers.

The formulas are those of :class:`highway_env.vehicle.behavior.IDMVehicle`
(``acceleration``, ``desired_gap``, ``mobil``) and so are the constants, which
:class:`DriverParams` reads from that class rather than copying them. They are
rewritten here over arrays because highway-env evaluates them one vehicle at a
time, with an all-pairs neighbour search, which is the scenario's bottleneck.
Distances are centre to centre, as in highway-env (its jam distance
``DISTANCE_WANTED`` includes one vehicle length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle

_NOT_ZERO = 1e-2  # highway_env.utils.not_zero's epsilon


@dataclass(frozen=True)
class DriverParams:
    """IDM and MOBIL constants (defaults read from highway-env's IDMVehicle).

    Attributes:
        acc_max: Bound on any IDM acceleration [m/s^2].
        comfort_acc_max: Desired maximum acceleration a [m/s^2].
        comfort_acc_min: Desired maximum deceleration -b [m/s^2].
        distance_wanted: Jam distance, centre to centre [m].
        time_wanted: Desired time gap [s].
        delta: Velocity exponent [].
        politeness: MOBIL politeness factor [].
        lane_change_min_acc_gain: MOBIL incentive threshold [m/s^2].
        lane_change_max_braking_imposed: MOBIL safety bound [m/s^2].
        lane_change_delay: Time between MOBIL decisions of one vehicle [s].
    """

    acc_max: float = IDMVehicle.ACC_MAX
    comfort_acc_max: float = IDMVehicle.COMFORT_ACC_MAX
    comfort_acc_min: float = IDMVehicle.COMFORT_ACC_MIN
    distance_wanted: float = IDMVehicle.DISTANCE_WANTED
    time_wanted: float = IDMVehicle.TIME_WANTED
    delta: float = IDMVehicle.DELTA
    politeness: float = IDMVehicle.POLITENESS
    lane_change_min_acc_gain: float = IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN
    lane_change_max_braking_imposed: float = IDMVehicle.LANE_CHANGE_MAX_BRAKING_IMPOSED
    lane_change_delay: float = IDMVehicle.LANE_CHANGE_DELAY

    def desired_gap(self, speed: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """IDM desired distance d* to the leader [m] for closing speed ``dv``."""
        ab = -self.comfort_acc_max * self.comfort_acc_min
        return (
            self.distance_wanted
            + speed * self.time_wanted
            + speed * dv / (2.0 * np.sqrt(ab))
        )


def idm_acceleration(
    p: DriverParams,
    speed: np.ndarray,
    target_speed: np.ndarray,
    distance: np.ndarray,
    leader_speed: np.ndarray,
    has_leader: np.ndarray,
) -> np.ndarray:
    """IDM acceleration, as ``IDMVehicle.acceleration`` before its final clip.

    Args:
        p: Driver constants.
        speed: Follower speed [m/s].
        target_speed: Follower desired speed [m/s], already within the limit.
        distance: Centre-to-centre distance to the leader [m].
        leader_speed: Leader speed [m/s] (ignored without a leader).
        has_leader: Whether there is a leader.

    Returns:
        Acceleration [m/s^2].
    """
    # |not_zero(v)| = max(|v|, eps), and not_zero's sign vanishes in a square.
    ratio = np.maximum(speed, 0.0) / np.maximum(np.abs(target_speed), _NOT_ZERO)
    free = p.comfort_acc_max * (1.0 - np.power(ratio, p.delta))
    gap = p.desired_gap(speed, speed - leader_speed)
    closeness = gap / np.maximum(np.abs(distance), _NOT_ZERO)
    interaction = p.comfort_acc_max * closeness * closeness
    return free - np.where(has_leader, interaction, 0.0)


def follower_acceleration(
    p: DriverParams,
    x: np.ndarray,
    speed: np.ndarray,
    target_speed: np.ndarray,
    follower: np.ndarray,
    leader: np.ndarray,
) -> np.ndarray:
    """IDM acceleration of vehicle slots ``follower`` behind slots ``leader``.

    ``follower == -1`` (nobody) gives 0, as ``IDMVehicle.acceleration(None)``;
    ``leader == -1`` gives the free-road acceleration.
    """
    f = np.maximum(follower, 0)
    ld = np.maximum(leader, 0)
    acc = idm_acceleration(
        p, speed[f], target_speed[f], x[ld] - x[f], speed[ld], leader >= 0
    )
    return np.where(follower >= 0, acc, 0.0)


def mobil_pairs(
    ego: np.ndarray,
    old_front: np.ndarray,
    old_rear: np.ndarray,
    new_front: np.ndarray,
    new_rear: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The six (follower, leader) pairs that ``IDMVehicle.mobil`` evaluates.

    Returns them stacked, so that one :func:`follower_acceleration` call over
    them (possibly batched with other pairs) feeds :func:`mobil_gain`:
    new rear behind new front, new rear behind ego, ego behind new front,
    ego behind old front, old rear behind ego, old rear behind old front.
    """
    followers = np.concatenate([new_rear, new_rear, ego, ego, old_rear, old_rear])
    leaders = np.concatenate([new_front, ego, new_front, old_front, ego, old_front])
    return followers, leaders


def mobil_gain(
    p: DriverParams, pair_accelerations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """MOBIL incentive and safety of a lane change, as ``IDMVehicle.mobil``.

    For a vehicle without a planned route (the HVs here).

    Args:
        p: Driver constants.
        pair_accelerations: IDM accelerations of the :func:`mobil_pairs`, in
            their order, shape [6 * K] for K candidate moves [m/s^2].

    Returns:
        ``(gain, safe)``, shape [K] each: the politeness-weighted acceleration
        gain [m/s^2] and whether the new follower would brake no harder than
        allowed. MOBIL recommends the move when ``safe & (gain >= min gain)``.
    """
    (
        new_rear_a,
        new_rear_pred_a,
        self_pred_a,
        self_a,
        old_rear_a,
        old_rear_pred_a,
    ) = pair_accelerations.reshape(6, -1)
    safe = new_rear_pred_a >= -p.lane_change_max_braking_imposed
    gain = (
        self_pred_a
        - self_a
        + p.politeness * (new_rear_pred_a - new_rear_a + old_rear_pred_a - old_rear_a)
    )
    return gain, safe
