"""Sum tree for proportional prioritised replay (Schaul et al., 2016).

Written here because SB3 has no prioritised replay, and the peers that do
(TorchRL's ``PrioritizedSampler``, cpprb) bring their own storage, while
``GraphReplayBuffer`` keys its transitions by (snapshot, CAV slot). The tree
is vectorised over a batch: an update or a draw walks the ⌈log₂ C⌉ levels
once for the whole batch.
"""

from __future__ import annotations

import numpy as np


class SumTree:
    """Binary tree whose inner nodes hold the sums of their leaves.

    Leaves are the priorities of ``capacity`` items (0: never drawn); the root
    is their total. Inner sums are recomputed from their children on every
    update, so they do not drift.

    Args:
        capacity: number of leaves (items).
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._leaves = 1 << max(capacity - 1, 1).bit_length()  # a power of two
        self.tree = np.zeros(2 * self._leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        """Sum of all priorities."""
        return float(self.tree[1])

    def get(self, items: np.ndarray) -> np.ndarray:
        """Priorities of ``items`` (int array)."""
        return self.tree[self._leaves + np.asarray(items)]

    def set(self, items: np.ndarray, priorities: np.ndarray | float) -> None:
        """Set the priorities (≥ 0) of ``items`` and refresh their ancestors.

        Raises:
            ValueError: on a negative or non-finite priority.
        """
        values = np.broadcast_to(np.asarray(priorities, np.float64), np.shape(items))
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError("priorities must be finite and >= 0")
        node = self._leaves + np.asarray(items, dtype=np.int64).ravel()
        if node.size == 0:
            return
        self.tree[node] = values.ravel()
        # Repeated parents are left in: they get the same sum, and dropping
        # them (np.unique, a sort per level) costs more than the writes for
        # the few items of an add or a batch.
        while node[0] > 1:  # every leaf sits at the same depth
            node >>= 1
            left = 2 * node
            self.tree[node] = self.tree[left] + self.tree[left + 1]

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Items whose cumulative-priority interval holds each ``mass``.

        Args:
            mass: [B] values in [0, total).

        Returns:
            [B] item indices, each of positive priority (needs total > 0).
        """
        node = np.ones(np.shape(mass), dtype=np.int64)
        mass = np.asarray(mass, dtype=np.float64).copy()
        while node[0] < self._leaves:
            child = 2 * node
            left = self.tree[child]
            right = self.tree[child + 1]
            # Rounding can leave ``mass`` at or past a subtree's sum: never
            # step into a subtree whose sum is 0.
            go_right = (right > 0) & ((mass >= left) | (left <= 0))
            mass = np.where(go_right, mass - left, mass)
            node = child + go_right
        return node - self._leaves
