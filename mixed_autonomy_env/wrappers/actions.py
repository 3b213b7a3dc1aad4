"""Action adapters for stock SB3 algorithms, which reject ``Dict`` actions.

Each codec maps a flat action for n CAV slots (n = M in the centralised view,
1 per agent in PettingZoo) to the env's hybrid action: a lane action per slot
(0 left toward the fast lane, 1 keep, 2 right) and an acceleration per slot
[m/s^2]. Like the env's own actions, a NaN/inf entry or one of the wrong shape
raises :class:`ValueError`; nothing is silently replaced.

- :class:`BoxActionCodec` (PPO, A2C, SAC, TD3, DDPG): ``Box(-1, 1, (4n,))``.
  Entries ``0 .. n-1`` are the accelerations, scaled linearly,
  ``a = a_dec + (u + 1) / 2 · (a_acc − a_dec)`` [m/s^2] (u = −1 → −5 m/s^2,
  u = 1 → 3 m/s^2 at the defaults; u = 0.25 → 0 m/s^2), u clipped to
  [−1, 1] first. Entries ``n + 3i .. n + 3i + 2`` are slot i's scores for
  left, keep, right; its lane action is their argmax (ties: the lowest).
- :class:`MultiDiscreteActionCodec` (PPO, A2C): ``MultiDiscrete([3, K] * n)``,
  entries ``2i`` (slot i's lane action) and ``2i + 1`` (the index of its
  acceleration among the K ``accels`` [m/s^2]).
- :class:`DiscreteActionCodec` (DQN, QR-DQN): ``Discrete((3K)^n)``; slot i's
  choice ``c_i = lane_i · K + accel_index_i`` is digit i (least significant
  first) of the action in base 3K. At the defaults (K = 5) that is 15 actions
  per agent, or 15^5 = 759 375 joint actions for the centralised view with
  M = 5, a Q-network output that large; use it per agent, or with few CAVs.

The lane action is read by the env only on the CAV's decision steps
(``info["lane_decision"]``); the acceleration every step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

N_LANE = 3
"""Lane actions per slot: 0 left, 1 keep, 2 right."""
MAX_DISCRETE_ACTIONS = 10**6
"""Largest joint ``Discrete`` space :class:`DiscreteActionCodec` builds."""


def default_accels(a_min: float, a_max: float) -> tuple[float, ...]:
    """Five acceleration levels [m/s^2]: a_dec, a_dec/2, 0, a_acc/2, a_acc."""
    return (a_min, a_min / 2, 0.0, a_max / 2, a_max)


class BoxActionCodec:
    """``Box(-1, 1, (4n,))`` <-> lane actions and accelerations of n slots.

    Args:
        n_slots: n, CAV slots per action.
        accel_min: a_dec, the lowest acceleration [m/s^2] (u = −1).
        accel_max: a_acc, the highest acceleration [m/s^2] (u = +1).
    """

    def __init__(self, n_slots: int, accel_min: float, accel_max: float) -> None:
        self.n = n_slots
        self.accel_min, self.accel_max = float(accel_min), float(accel_max)
        self.space = spaces.Box(-1.0, 1.0, (n_slots * (1 + N_LANE),), np.float32)

    def decode(self, action: Any) -> tuple[np.ndarray, np.ndarray]:
        """Lane actions [n] and accelerations [n] (m/s^2) of a Box action.

        Raises:
            ValueError: On a wrong shape or a NaN/inf entry.
        """
        a = _array(action, self.space.shape, float, "Box action")
        if not np.isfinite(a).all():
            raise ValueError(f"Box action must be finite, got {action!r}")
        u = np.clip(a[: self.n], -1.0, 1.0)
        accel = self.accel_min + (u + 1.0) / 2.0 * (self.accel_max - self.accel_min)
        lane = np.argmax(a[self.n :].reshape(self.n, N_LANE), axis=1)
        return lane.astype(np.int64), accel

    def encode(self, lane: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """A Box action that decodes to ``lane`` [n] and ``accel`` [n] (m/s^2)."""
        span = self.accel_max - self.accel_min
        u = 2.0 * (np.asarray(accel, float) - self.accel_min) / span - 1.0
        scores = -np.ones((self.n, N_LANE))
        scores[np.arange(self.n), np.asarray(lane, np.int64)] = 1.0
        return np.concatenate([np.clip(u, -1, 1), scores.ravel()]).astype(np.float32)


class MultiDiscreteActionCodec:
    """``MultiDiscrete([3, K] * n)`` <-> lane actions and accelerations.

    Args:
        n_slots: n, CAV slots per action.
        accels: The K acceleration levels [m/s^2], each in
            ``[accel_min, accel_max]``.
        accel_min: a_dec [m/s^2].
        accel_max: a_acc [m/s^2].

    Raises:
        ValueError: If ``accels`` is empty, not finite or outside the bounds.
    """

    def __init__(
        self,
        n_slots: int,
        accels: Sequence[float],
        accel_min: float,
        accel_max: float,
    ) -> None:
        self.n = n_slots
        self.accels = _check_accels(accels, accel_min, accel_max)
        self.k = len(self.accels)
        self.space = spaces.MultiDiscrete([N_LANE, self.k] * n_slots)

    def decode(self, action: Any) -> tuple[np.ndarray, np.ndarray]:
        """Lane actions [n] and accelerations [n] (m/s^2).

        Raises:
            ValueError: On a wrong shape or an entry out of range.
        """
        a = _array(action, self.space.shape, None, "MultiDiscrete action")
        if a.dtype.kind not in "iu" or not self.space.contains(a.astype(np.int64)):
            raise ValueError(
                f"MultiDiscrete action must be integers below {self.space.nvec}, "
                f"got {action!r}"
            )
        pairs = a.astype(np.int64).reshape(self.n, 2)
        return pairs[:, 0], self.accels[pairs[:, 1]]


class DiscreteActionCodec:
    """``Discrete((3K)^n)`` <-> lane actions and accelerations of n slots.

    Args:
        n_slots: n, CAV slots per action.
        accels: The K acceleration levels [m/s^2].
        accel_min: a_dec [m/s^2].
        accel_max: a_acc [m/s^2].

    Raises:
        ValueError: On bad ``accels`` or more than
            :data:`MAX_DISCRETE_ACTIONS` joint actions.
    """

    def __init__(
        self,
        n_slots: int,
        accels: Sequence[float],
        accel_min: float,
        accel_max: float,
    ) -> None:
        self.n = n_slots
        self.accels = _check_accels(accels, accel_min, accel_max)
        self.k = len(self.accels)
        self.base = N_LANE * self.k
        size = self.base**n_slots
        if size > MAX_DISCRETE_ACTIONS:
            raise ValueError(
                f"Discrete action over {n_slots} slots with {self.k} accelerations "
                f"has {size} actions (more than {MAX_DISCRETE_ACTIONS}): use the "
                "per-agent PettingZoo view, MultiDiscreteAction or fewer levels"
            )
        self.space = spaces.Discrete(size)

    def decode(self, action: Any) -> tuple[np.ndarray, np.ndarray]:
        """Lane actions [n] and accelerations [n] (m/s^2).

        Raises:
            ValueError: On a non-integer or out-of-range action.
        """
        a = np.asarray(action)
        if a.size != 1 or a.dtype.kind not in "iu" or not 0 <= int(a) < self.space.n:
            raise ValueError(
                f"Discrete action must be an integer in [0, {self.space.n}), "
                f"got {action!r}"
            )
        rest, choice = int(a), np.empty(self.n, np.int64)
        for i in range(self.n):
            rest, choice[i] = divmod(rest, self.base)
        return choice // self.k, self.accels[choice % self.k]


def _check_accels(accels: Sequence[float], low: float, high: float) -> np.ndarray:
    values = np.asarray(accels, dtype=float)
    ok = values.ndim == 1 and values.size > 0 and np.isfinite(values).all()
    if not ok or values.min() < low or values.max() > high:
        raise ValueError(
            f"accels={accels!r}: need one or more finite accelerations in "
            f"[{low}, {high}] m/s^2"
        )
    return values


def _array(action: Any, shape: tuple[int, ...], dtype: Any, what: str) -> np.ndarray:
    try:
        a = np.asarray(action, dtype=dtype)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what} must be numbers, got {action!r}") from err
    if a.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {a.shape}")
    return a


Codec = BoxActionCodec | MultiDiscreteActionCodec | DiscreteActionCodec


def make_codec(
    kind: str,
    n_slots: int,
    accel_space: spaces.Box,
    accels: Sequence[float] | None = None,
) -> Codec:
    """The codec ``kind`` ("box", "multidiscrete" or "discrete") for n slots.

    Args:
        kind: Which adapter.
        n_slots: n, CAV slots per action.
        accel_space: The env's ``accel`` Box; its bounds are a_dec, a_acc.
        accels: Acceleration levels [m/s^2] of the discrete kinds; default
            :func:`default_accels` of the bounds.

    Raises:
        ValueError: On an unknown ``kind``, or ``accels`` with ``"box"``.
    """
    low, high = float(accel_space.low.min()), float(accel_space.high.max())
    if kind == "box":
        if accels is not None:
            raise ValueError("accels applies to the discrete adapters only")
        return BoxActionCodec(n_slots, low, high)
    levels = default_accels(low, high) if accels is None else accels
    if kind == "multidiscrete":
        return MultiDiscreteActionCodec(n_slots, levels, low, high)
    if kind == "discrete":
        return DiscreteActionCodec(n_slots, levels, low, high)
    raise ValueError(f"kind={kind!r}: allowed 'box', 'multidiscrete', 'discrete'")


class _JointAction(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """gymnasium wrapper: a flat action for all M slots -> the Dict action."""

    kind = ""

    def __init__(self, env: gym.Env, accels: Sequence[float] | None = None) -> None:
        if accels is None:
            gym.utils.RecordConstructorArgs.__init__(self)
        else:
            gym.utils.RecordConstructorArgs.__init__(self, accels=tuple(accels))
        gym.ActionWrapper.__init__(self, env)
        space = env.action_space
        if not isinstance(space, spaces.Dict) or set(space.spaces) != {
            "lane",
            "accel",
        }:
            raise ValueError(
                f"expected the env's Dict(lane, accel) action, got {space}"
            )
        accel_space = space["accel"]
        self.codec = make_codec(self.kind, accel_space.shape[0], accel_space, accels)
        self.action_space = self.codec.space

    def action(self, action: Any) -> dict[str, np.ndarray]:
        """The env's ``{"lane": [M] int, "accel": [M] float32}`` action."""
        lane, accel = self.codec.decode(action)
        return {"lane": lane, "accel": accel.astype(np.float32)}


class BoxAction(_JointAction):
    """Centralised ``Box(-1, 1, (4M,))`` action (module docstring) for SAC/TD3/PPO.

    Args:
        env: The gymnasium env.
    """

    kind = "box"

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)


class MultiDiscreteAction(_JointAction):
    """Centralised ``MultiDiscrete([3, K] * M)`` action for PPO/A2C.

    Args:
        env: The gymnasium env.
        accels: The K acceleration levels [m/s^2]; default
            :func:`default_accels`.
    """

    kind = "multidiscrete"


class DiscreteAction(_JointAction):
    """Centralised ``Discrete((3K)^M)`` action for DQN (few CAVs only).

    Args:
        env: The gymnasium env.
        accels: The K acceleration levels [m/s^2]; default
            :func:`default_accels`.
    """

    kind = "discrete"
