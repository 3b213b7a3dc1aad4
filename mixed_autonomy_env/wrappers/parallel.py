"""The same adapters per agent, for the PettingZoo parallel view.

:class:`ParallelAdapter` wraps ``mixed_autonomy_env.parallel_env(...)`` (best
with ``fixed_agents=True`` for SuperSuit, TorchRL, RLlib, Tianshou) and applies,
per agent, any of: the flat ``Box`` observation of
:mod:`~mixed_autonomy_env.wrappers.flatten`, an action codec of
:mod:`~mixed_autonomy_env.wrappers.actions` with n = 1 slot (``"box"``:
``Box(-1, 1, (4,))``, ``"multidiscrete"``: ``MultiDiscrete([3, K])``,
``"discrete"``: ``Discrete(3K)``), and the numeric infos of
:mod:`~mixed_autonomy_env.wrappers.info`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import BaseParallelWrapper

from mixed_autonomy_env.wrappers.actions import make_codec
from mixed_autonomy_env.wrappers.flatten import GraphFlattener
from mixed_autonomy_env.wrappers.info import metric_names, numeric_info


class ParallelAdapter(BaseParallelWrapper):
    """Per-agent flat observations, SB3-style actions and numeric infos.

    Args:
        env: The PettingZoo parallel env of this package.
        flat_observation: Observations become flat float32 ``Box`` vectors.
        action: ``None`` (keep the Dict action), ``"box"``,
            ``"multidiscrete"`` or ``"discrete"``.
        accels: Acceleration levels [m/s^2] of the discrete actions.
        numeric_infos: Infos become numeric with fixed keys.

    Raises:
        ValueError: On an unknown ``action`` kind or bad ``accels``.
    """

    def __init__(
        self,
        env: ParallelEnv,
        *,
        flat_observation: bool = True,
        action: str | None = "box",
        accels: Sequence[float] | None = None,
        numeric_infos: bool = True,
    ) -> None:
        super().__init__(env)
        agent = env.possible_agents[0]
        base_obs = env.observation_space(agent)
        self._flattener = GraphFlattener(base_obs) if flat_observation else None
        self._obs_space = self._flattener.space if flat_observation else base_obs
        base_act = env.action_space(agent)
        if action is None:
            self._codec, self._act_space = None, base_act
        else:
            self._codec = make_codec(action, 1, base_act["accel"], accels)
            self._act_space = self._codec.space
        self._metrics = metric_names(env.unwrapped.cfg) if numeric_infos else None

    def observation_space(self, agent: str) -> spaces.Space:
        """Observation space of ``agent`` (the same object on every call)."""
        self.env.observation_space(agent)  # validates the name
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space:
        """Action space of ``agent`` (the same object on every call)."""
        self.env.action_space(agent)
        return self._act_space

    @property
    def agents(self) -> list[str]:
        """The wrapped env's current agents."""
        return self.env.agents

    @property
    def possible_agents(self) -> list[str]:
        """The wrapped env's possible agents."""
        return self.env.possible_agents

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, Any], dict[str, dict]]:
        """Reset the wrapped env and adapt its returns."""
        observations, infos = self.env.reset(seed=seed, options=options)
        return self._observations(observations), self._infos(infos)

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, ...]:
        """Step with adapted actions, one per agent of ``agents``."""
        if self._codec is not None and isinstance(actions, Mapping):
            actions = {agent: self._action(a) for agent, a in actions.items()}
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return (
            self._observations(observations),
            rewards,
            terminations,
            truncations,
            self._infos(infos),
        )

    def _action(self, action: Any) -> dict[str, Any]:
        lane, accel = self._codec.decode(action)
        return {"lane": int(lane[0]), "accel": accel.astype(np.float32)}

    def _observations(self, observations: dict[str, Any]) -> dict[str, Any]:
        if self._flattener is None:
            return observations
        return {agent: self._flattener(obs) for agent, obs in observations.items()}

    def _infos(self, infos: dict[str, dict]) -> dict[str, dict]:
        if self._metrics is None:
            return infos
        return {a: numeric_info(info, self._metrics) for a, info in infos.items()}
