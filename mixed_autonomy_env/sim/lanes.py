"""Per-lane ordering of vehicles: leaders, followers and overlaps by sorting.

A vehicle occupies its ``lane`` and, while it changes lanes, its ``target_lane``
too, so it is seen by (and sees) the vehicles of both. All look-ups are one
``lexsort`` plus ``searchsorted`` over the occupancy list, O(N log N), instead
of highway-env's all-pairs scan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mixed_autonomy_env.sim.state import TrafficState

_LANE_STRIDE = 1.0e7  # [m] separates lanes in the sort key; far above any x
_LANE_SHIFT = 1  # lane -1 (auxiliary) -> key block 0


@dataclass(frozen=True)
class LaneOccupancy:
    """Sorted occupancy entries (lane, x) of the active vehicles.

    Attributes:
        keys: Sort keys ``(lane + 1) * stride + x``, ascending.
        lanes: Lane of each entry, in key order.
        vehicles: Slot of each entry, in key order.
    """

    keys: np.ndarray
    lanes: np.ndarray
    vehicles: np.ndarray

    @classmethod
    def of(cls, state: TrafficState) -> LaneOccupancy:
        """Index the active vehicles of ``state`` by lane and position."""
        idx = np.flatnonzero(state.active)
        second = idx[state.changing[idx]]
        vehicles = np.concatenate([idx, second])
        lanes = np.concatenate([state.lane[idx], state.target_lane[second]])
        keys = (lanes + _LANE_SHIFT) * _LANE_STRIDE + state.x[vehicles]
        order = np.argsort(keys, kind="stable")
        return cls(keys=keys[order], lanes=lanes[order], vehicles=vehicles[order])

    def neighbours(
        self, x: np.ndarray, lanes: np.ndarray, exclude: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Nearest vehicle ahead of and behind each query point in a given lane.

        Another vehicle at exactly the query position counts as ahead (its
        bodies overlap the query's: a collision to see, not to hide).

        Args:
            x: Query positions [m], shape [Q].
            lanes: Lane to search for each query, shape [Q].
            exclude: Slot each query must not find (the querying vehicle
                itself), -1 for none; shape [Q]. None excludes nobody.

        Returns:
            ``(front, rear)``: slots of the leader and follower, -1 where none.
        """
        lanes = np.asarray(lanes)
        q = (lanes + _LANE_SHIFT) * _LANE_STRIDE + np.asarray(x)
        n = len(self.keys)
        if n == 0:
            none = np.full(q.shape, -1, dtype=np.int64)
            return none, none.copy()
        hi = np.searchsorted(self.keys, q, side="left")  # first key >= q
        lo = hi - 1  # last key < q
        if exclude is not None:
            # The querying vehicle sits at its own key: step over it.
            hi += (hi < n) & (self.vehicles[np.minimum(hi, n - 1)] == exclude)
        hi_c = np.minimum(hi, n - 1)
        lo_c = np.maximum(lo, 0)
        front_ok = (hi < n) & (self.lanes[hi_c] == lanes)
        rear_ok = (lo >= 0) & (self.lanes[lo_c] == lanes)
        front = np.where(front_ok, self.vehicles[hi_c], -1)
        rear = np.where(rear_ok, self.vehicles[lo_c], -1)
        return front, rear

    def overlapping_pairs(
        self, x: np.ndarray, length: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of vehicles whose bodies overlap in a shared lane.

        Overlap is transitive along a lane's order, so it suffices to compare
        each entry with the next one in the same lane.

        Args:
            x: Positions of all slots [m].
            length: Body length [m].

        Returns:
            ``(rear, front)`` slot arrays, one entry per overlapping pair.
        """
        same_lane = self.lanes[1:] == self.lanes[:-1]
        rear, front = self.vehicles[:-1], self.vehicles[1:]
        hit = same_lane & (x[front] - x[rear] < length) & (rear != front)
        return rear[hit], front[hit]

    def last_in_lane(self, lane: int) -> int:
        """Slot of the rearmost vehicle in ``lane``, -1 if the lane is empty."""
        start = np.searchsorted(self.keys, (lane + _LANE_SHIFT) * _LANE_STRIDE - 1.0)
        if start < len(self.keys) and self.lanes[start] == lane:
            return int(self.vehicles[start])
        return -1
