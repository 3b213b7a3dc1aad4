"""Standard safety distance coefficient κ of every vehicle (paper §IV-A).

For a follower ``e`` and a leader ``f`` the braking safety distance is

    D_sf = (t1 + t2)·v_e + t3/2·max(v_e − v_f, 0)
           + max(v_e² − v_f², 0) / (2·a_max) + d,

and with the bumper-to-bumper gap ``D_es`` the coefficient is
``κ = clip(D_sf / D_es − 1, −1, 1)``: −1 means no risk, a positive value a
potential collision if both keep their state, 1 a gap of at most ``D_sf / 2``
(and any gap ≤ 0). The paper's differences ``v_e − v_f`` and ``v_e² − v_f²``
are clipped at zero so that a faster leader never makes the gap look longer than
it is; a missing neighbour gives κ = −1.

Each vehicle has six neighbours j = 1..6: front, left-front, right-front, rear,
left-rear, right-rear. "Left" is toward the fast lane (lane + 1), "right" toward
the slow lane and the ramps (lane − 1, which is the auxiliary lane −1 right of
lane 0 where that exists). Left and right neighbours are looked up from the vehicle's
reference lane (the nearer of ``lane`` and ``target_lane``). A vehicle that is
changing lanes occupies both lanes, so it is found in both, and its own front
and rear neighbours are the nearer of the two lanes' (the simulator's leader
rule, and highway-env's IDM, which also brakes for the target lane's leader
during a change): κ_1 and κ_4 warn of the vehicle it is moving in front of or
behind from the first step of the change, not only from its midpoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mixed_autonomy_env.road import AUX_LANE, aux_lane_exists

if TYPE_CHECKING:
    from mixed_autonomy_env.config import RampConfig
    from mixed_autonomy_env.sim.lanes import LaneOccupancy
    from mixed_autonomy_env.sim.state import TrafficState

NEIGHBOURS = ("front", "left_front", "right_front", "rear", "left_rear", "right_rear")
"""Neighbour j = 1..6 of the paper, in column order of :func:`safety_coefficients`."""
FRONT, LEFT_FRONT, RIGHT_FRONT, REAR, LEFT_REAR, RIGHT_REAR = range(6)
"""Column indices of the neighbours (the paper's j minus one)."""


@dataclass(frozen=True)
class SafetyDistanceParams:
    """Constants of the four-stage braking safety distance D_sf.

    Attributes:
        sensor_delay: t1, communication (sensor) delay [s].
        brake_gap_time: t2, time to close the braking gap [s].
        linear_brake_time: t3, duration of the linear braking rise [s].
        stop_gap: d, gap left after both vehicles have stopped [m].
        max_decel: a_max, the strongest braking deceleration [m/s^2].
    """

    sensor_delay: float = 0.3
    brake_gap_time: float = 0.1
    linear_brake_time: float = 0.24
    stop_gap: float = 0.6
    max_decel: float = 6.0

    def __post_init__(self) -> None:
        for name in ("sensor_delay", "brake_gap_time", "linear_brake_time"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}={getattr(self, name)!r}: allowed ≥ 0")
        if not self.stop_gap >= 0.0:
            raise ValueError(f"stop_gap={self.stop_gap!r}: allowed ≥ 0")
        if not self.max_decel > 0.0:
            raise ValueError(f"max_decel={self.max_decel!r}: allowed > 0")


DEFAULT_SAFETY = SafetyDistanceParams()

_MIN_GAP = 1e-9  # [m] stands in for gaps <= 0: D_sf / _MIN_GAP - 1 clips to 1
_IS_FRONT = np.array([True, True, True, False, False, False])[:, None]
_FRONT_SIGN = np.where(_IS_FRONT, 1.0, -1.0)


def safety_distance(
    v_follower: np.ndarray,
    v_leader: np.ndarray,
    params: SafetyDistanceParams = DEFAULT_SAFETY,
) -> np.ndarray:
    """Braking safety distance D_sf of a follower behind a leader [m].

    Uses ``max(v_e² − v_f², 0) = max(v_e − v_f, 0)·(v_e + v_f)`` (speeds ≥ 0).

    Args:
        v_follower: Speed v_e of the rear vehicle [m/s].
        v_leader: Speed v_f of the front vehicle [m/s].
        params: Delay, braking and gap constants.

    Returns:
        D_sf, broadcast over the inputs [m].
    """
    p = params
    closing = np.maximum(np.subtract(v_follower, v_leader), 0.0)
    braking = 0.5 * p.linear_brake_time + np.add(v_follower, v_leader) / (
        2.0 * p.max_decel
    )
    return (
        (p.sensor_delay + p.brake_gap_time) * np.asarray(v_follower)
        + closing * braking
        + p.stop_gap
    )


def safety_coefficient(
    v_follower: np.ndarray,
    v_leader: np.ndarray,
    gap: np.ndarray,
    params: SafetyDistanceParams = DEFAULT_SAFETY,
) -> np.ndarray:
    """κ = clip(D_sf / D_es − 1, −1, 1) of a follower–leader pair [].

    D_sf > 0, so D_sf / D_es − 1 > −1 for any positive gap; a gap ≤ 0 (body
    overlap) gives κ = 1.

    Args:
        v_follower: Speed v_e of the rear vehicle [m/s].
        v_leader: Speed v_f of the front vehicle [m/s].
        gap: Bumper-to-bumper gap D_es [m].
        params: Delay, braking and gap constants.

    Returns:
        κ in (−1, 1], broadcast over the inputs.
    """
    d_sf = safety_distance(v_follower, v_leader, params)
    return np.minimum(d_sf / np.maximum(gap, _MIN_GAP) - 1.0, 1.0)


def neighbour_slots(
    state: TrafficState, occupancy: LaneOccupancy, cfg: RampConfig
) -> np.ndarray:
    """Slots of the six neighbours of every vehicle, −1 where there is none.

    One :meth:`LaneOccupancy.neighbours` call answers all queries: each vehicle
    asks its reference lane, the lane to its left and the lane to its right,
    and, while it changes lanes, its other occupied lane, whose nearer leader
    and follower stand in for the reference lane's.
    A lane that does not exist holds no vehicle and so gives −1 (left of the
    fast lane, right of the auxiliary lane), and so does the auxiliary lane
    where it does not exist at the vehicle's position. The auxiliary lane has
    two separate parts (the acceleration lane before ``cfg.merge_end``, the
    deceleration lane from ``cfg.diverge_start``): a vehicle in the other part
    is no neighbour.

    Args:
        state: The traffic state.
        occupancy: Lane occupancy of ``state``.
        cfg: Scenario configuration (road geometry).

    Returns:
        [6, N] int64 slots, rows in :data:`NEIGHBOURS` order; −1 for a missing
        neighbour and in the columns of empty slots.
    """
    n = len(state.x)
    x = state.x
    ref = state.reference_lane
    # The second lane a vehicle occupies while it changes lanes (its
    # reference lane otherwise): it is a leader/follower lane too.
    other = np.where(ref == state.lane, state.target_lane, state.lane)
    lanes = np.concatenate([ref, ref + 1, ref - 1, other])  # same, left, right
    slots = np.arange(n)
    front, rear = occupancy.neighbours(np.tile(x, 4), lanes, exclude=np.tile(slots, 4))
    found = np.concatenate([front, rear]).reshape(8, n)
    on_aux = np.tile(lanes == AUX_LANE, 2).reshape(8, n)
    ahead_of_diverge = x >= cfg.diverge_start
    same_part = (x[np.maximum(found, 0)] >= cfg.diverge_start) == ahead_of_diverge
    aux_ok = aux_lane_exists(x, cfg) & same_part
    keep = (~on_aux | aux_ok) & state.active
    found = np.where(keep, found, -1)
    front = _nearer(found[0], found[3], x, ahead=True)
    rear = _nearer(found[4], found[7], x, ahead=False)
    return np.stack([front, found[1], found[2], rear, found[5], found[6]])


def _nearer(a: np.ndarray, b: np.ndarray, x: np.ndarray, ahead: bool) -> np.ndarray:
    """Per vehicle, the nearer of two candidate neighbours (−1: none).

    Args:
        a: [N] slots found in one lane, −1 for none.
        b: [N] slots found in the other lane, −1 for none.
        x: Positions of all slots [m].
        ahead: The candidates are leaders (nearer = smaller x), else followers.
    """
    xa, xb = x[np.maximum(a, 0)], x[np.maximum(b, 0)]
    b_nearer = (xb < xa) if ahead else (xb > xa)
    return np.where((b >= 0) & ((a < 0) | b_nearer), b, a)


def safety_coefficients(
    state: TrafficState,
    occupancy: LaneOccupancy,
    cfg: RampConfig,
    params: SafetyDistanceParams = DEFAULT_SAFETY,
) -> np.ndarray:
    """κ_1..κ_6 of every vehicle with respect to its six neighbours.

    For a front neighbour the vehicle itself is the follower; for a rear
    neighbour the neighbour is. Gaps are centre distance minus
    ``cfg.vehicle_length``.

    Args:
        state: The traffic state.
        occupancy: Lane occupancy of ``state``.
        cfg: Scenario configuration.
        params: Safety distance constants.

    Returns:
        [N, 6] float64 κ, columns in :data:`NEIGHBOURS` order; −1 for a missing
        neighbour and in every column of an empty slot.
    """
    nb = neighbour_slots(state, occupancy, cfg)  # [6, N]
    j = np.maximum(nb, 0)
    x, v = state.x, state.speed
    x_nb, v_nb = x[j], v[j]
    v_e = np.where(_IS_FRONT, v, v_nb)
    v_f = np.where(_IS_FRONT, v_nb, v)
    gap = _FRONT_SIGN * (x_nb - x) - cfg.vehicle_length
    kappa = safety_coefficient(v_e, v_f, gap, params)
    return np.where(nb >= 0, kappa, -1.0).T
