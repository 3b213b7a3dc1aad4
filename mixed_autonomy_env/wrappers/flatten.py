"""Flat ``Box`` observations for array-only clients (stock SB3, SuperSuit, ...).

The Dict graph observation (docs/environment.md § Observation space) becomes
one float32 vector: the Dict's entries in its key order (gymnasium sorts them
by name: ``adj_F``, ``adj_L``, ``agent_mask``, ``cav_mask``, ``ego``,
``node_mask``, ``nodes_F``, ``nodes_L``, as present), each ``Box`` entry
raveled in C order, each ``Discrete(n)`` entry (``ego``) one-hot over its n
values. Bounds are those of the entries (``[0, 1]`` for the one-hot parts), so
the features keep their units and normalisation: speeds / 35 m/s, positions /
1000 m, lanes / 2, κ dimensionless, edge weights in [0, 1].
:attr:`GraphFlattener.layout` gives each key's slice, to cut the vector back.
At the defaults the centralised vector has 6105 entries, the per-agent one
6150 (6151 with ``agent_mask`` in fixed-agent mode); 200 fewer each with
``route_features=False``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class GraphFlattener:
    """Maps Dict observations of one space to flat float32 vectors.

    Args:
        space: A ``Dict`` of ``Box`` and ``Discrete`` entries.

    Raises:
        ValueError: If ``space`` is not such a ``Dict``.
    """

    def __init__(self, space: spaces.Space) -> None:
        if not isinstance(space, spaces.Dict):
            raise ValueError(f"expected a Dict observation space, got {space}")
        self.source = space
        self.layout: dict[str, slice] = {}
        lows, highs, start = [], [], 0
        for key, sub in space.spaces.items():
            if isinstance(sub, spaces.Box):
                size = int(np.prod(sub.shape))
                lows.append(np.asarray(sub.low, np.float32).ravel())
                highs.append(np.asarray(sub.high, np.float32).ravel())
            elif isinstance(sub, spaces.Discrete):
                size = int(sub.n)
                lows.append(np.zeros(size, np.float32))
                highs.append(np.ones(size, np.float32))
            else:
                raise ValueError(
                    f"observation entry {key!r}: only Box and Discrete entries "
                    f"flatten, got {sub}"
                )
            self.layout[key] = slice(start, start + size)
            start += size
        self.space = spaces.Box(
            np.concatenate(lows), np.concatenate(highs), (start,), np.float32
        )

    def __call__(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The flat float32 vector of one Dict observation."""
        out = np.zeros(self.space.shape, np.float32)
        for key, sub in self.source.spaces.items():
            part = self.layout[key]
            if isinstance(sub, spaces.Discrete):
                out[part.start + int(observation[key]) - int(sub.start)] = 1.0
            else:
                out[part] = np.asarray(observation[key], np.float32).ravel()
        return out


class FlatObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """gymnasium wrapper: the centralised Dict observation as one ``Box``.

    Args:
        env: The gymnasium env (``gymnasium.make("MixedAutonomyRamp-v0")``).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        self.flattener = GraphFlattener(env.observation_space)
        self.observation_space = self.flattener.space

    def observation(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The flat vector (module docstring) of ``observation``."""
        return self.flattener(observation)
