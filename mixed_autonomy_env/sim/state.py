"""Struct-of-arrays traffic state and CAV outcomes.

Every array has one entry per vehicle slot, ``N = max_vehicles`` slots in all.
Slots ``0 .. M-1`` belong to the CAVs for the whole episode (inactive before a
CAV appears and after its outcome is final); HVs take the slots ``M .. N-1``,
which are reused once a vehicle leaves (``uid`` tells vehicles apart).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Outcome(IntEnum):
    """State of a CAV over an episode; the last four are final."""

    PENDING = 0
    """Not on the road yet."""
    DRIVING = 1
    EXITED = 2
    """Took the off-ramp: success."""
    MISSED_EXIT = 3
    """Passed the diverge point on the main road."""
    CRASHED = 4
    """Body overlap with another vehicle, or the end of the acceleration lane."""
    TIMEOUT = 5
    """Still driving at the time limit."""

    @property
    def label(self) -> str:
        """Lower-case name used in infos, e.g. ``"missed_exit"``."""
        return self.name.lower()


FINAL_OUTCOMES = (Outcome.EXITED, Outcome.MISSED_EXIT, Outcome.CRASHED, Outcome.TIMEOUT)


@dataclass
class TrafficState:
    """Columns of the vehicle table (one entry per slot).

    Attributes:
        active: The slot holds a vehicle on the road.
        is_cav: The slot is a CAV slot.
        uid: Episode-unique vehicle id, -1 for an empty slot.
        x: Longitudinal position of the body centre along the main road [m].
        lane: Lane the vehicle is in, or leaving while it changes (-1 .. 2).
        target_lane: Lane it is moving to; equals ``lane`` when not changing.
        lc_progress: Lateral progress of the lane change in [0, 1).
        speed: Longitudinal speed [m/s].
        accel: Acceleration realised in the last step [m/s^2].
        desired_speed: HV desired speed offset baseline [m/s] (CAVs: unused).
        speed_offset: Per-HV jitter added to its lane's desired speed [m/s].
        lc_timer: Time since the HV's last MOBIL decision [s].
        n_lane_changes: Lane changes started by the vehicle so far.
    """

    active: np.ndarray
    is_cav: np.ndarray
    uid: np.ndarray
    x: np.ndarray
    lane: np.ndarray
    target_lane: np.ndarray
    lc_progress: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    desired_speed: np.ndarray
    speed_offset: np.ndarray
    lc_timer: np.ndarray
    n_lane_changes: np.ndarray

    @classmethod
    def empty(cls, n_slots: int, n_cavs: int) -> TrafficState:
        """Return a state with ``n_slots`` empty slots, the first ``n_cavs`` CAV."""
        is_cav = np.zeros(n_slots, dtype=bool)
        is_cav[:n_cavs] = True
        return cls(
            active=np.zeros(n_slots, dtype=bool),
            is_cav=is_cav,
            uid=np.full(n_slots, -1, dtype=np.int64),
            x=np.zeros(n_slots),
            lane=np.zeros(n_slots, dtype=np.int64),
            target_lane=np.zeros(n_slots, dtype=np.int64),
            lc_progress=np.zeros(n_slots),
            speed=np.zeros(n_slots),
            accel=np.zeros(n_slots),
            desired_speed=np.zeros(n_slots),
            speed_offset=np.zeros(n_slots),
            lc_timer=np.zeros(n_slots),
            n_lane_changes=np.zeros(n_slots, dtype=np.int64),
        )

    @property
    def changing(self) -> np.ndarray:
        """Whether each vehicle is in the middle of a lane change."""
        return self.lane != self.target_lane

    @property
    def lane_position(self) -> np.ndarray:
        """Continuous lane coordinate: ``lane`` moving toward ``target_lane``."""
        return self.lane + (self.target_lane - self.lane) * self.lc_progress

    @property
    def reference_lane(self) -> np.ndarray:
        """The lane a vehicle counts as being in for features: the nearer one."""
        return np.where(self.lc_progress >= 0.5, self.target_lane, self.lane)

    def copy(self) -> TrafficState:
        """Deep copy of every column."""
        return TrafficState(**{k: v.copy() for k, v in self.__dict__.items()})
