"""Fixed-agent PettingZoo view: every ``cav_i`` from ``reset`` to the end.

For clients that need a constant agent set (SuperSuit's vector envs, TorchRL,
RLlib, Tianshou's AEC wrapper): ``mixed_autonomy_env.parallel_env(
fixed_agents=True)``. The traffic, rewards and metrics are those of
:class:`~mixed_autonomy_env.envs.parallel.MixedAutonomyRampParallelEnv`; only
the agent bookkeeping differs (docs/environment.md § Fixed-agent mode):

- ``agents == possible_agents`` from ``reset`` until the episode is over, then
  ``[]``. Every step needs an action for every agent.
- A CAV is *real* in a return when it is on the road after the step, or its
  trip ended in this step (its final transition: real observation, its reward,
  the terminal terms included). Otherwise (not appeared yet, or its trip ended
  in an earlier step) it is *padded*: all graph arrays zero, ``ego`` its slot
  index, ``agent_mask`` 0, reward 0, ``info["padded"] = True``.
- ``info["active"]``: the CAV is on the road, so its next action is applied.
  The actions of inactive CAVs are validated against the action space and then
  ignored: the simulator receives lane "keep" and 0 m/s^2 for their slots.
- ``terminations`` and ``truncations`` are False for everybody until the
  episode ends, then True for everybody: ``truncations`` at the time limit,
  ``terminations`` when every CAV's outcome is final. The step in which one
  CAV's trip ends is in its info (``outcome``, ``padded``/``active``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.envs.core import SlotStep
from mixed_autonomy_env.envs.parallel import MixedAutonomyRampParallelEnv
from mixed_autonomy_env.envs.views import check_seed, slot_info

AGENT_MASK_KEY = "agent_mask"
"""Observation key: ``Box(0, 1, (1,), int8)``, 1 where the observation is real."""

LANE_KEEP_ACTION = 1
"""Discrete lane action "keep", sent for the slots of inactive agents."""


class FixedAgentParallelEnv(MixedAutonomyRampParallelEnv):
    """PettingZoo parallel view with every CAV agent present all episode long.

    Args:
        config: A :class:`RampConfig`, a mapping of its fields, or None.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    def __init__(
        self,
        config: RampConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(config=config, render_mode=render_mode)
        self._obs_space = spaces.Dict(
            {
                **self._obs_space.spaces,
                AGENT_MASK_KEY: spaces.Box(0, 1, (1,), np.int8),
            }
        )
        self._padding = {
            key: np.zeros(space.shape, space.dtype)
            for key, space in self._obs_space.spaces.items()
            if key not in ("ego", AGENT_MASK_KEY)
        }

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        """Start an episode; every agent is in ``agents`` on return.

        Raises:
            ValueError: On a seed that is not ``None`` or a non-negative
                integer.
        """
        result = self._episode.reset(check_seed(seed))
        self.agents = list(self.possible_agents)
        real = result.on_road
        return self._fixed_views(result, real)

    def step(self, actions: Mapping[str, Mapping[str, Any]]) -> tuple[dict, ...]:
        """Advance one step of ``cfg.dt``; inactive agents' actions are ignored.

        Args:
            actions: One action per agent of ``agents`` (all of them).

        Raises:
            ValueError: After the episode, on a missing or unknown agent, or an
                action outside the action space (also for inactive agents).
        """
        lane, accel = self._commands(actions)
        active = self._episode.on_road
        lane = np.where(active, lane, LANE_KEEP_ACTION)
        accel = np.where(active, accel, 0.0)
        result = self._episode.step(lane, accel)
        real = result.on_road | result.terminated | result.truncated
        observations, infos = self._fixed_views(result, real)
        over = result.episode_over
        time_over = over and self._episode.sim.time_over
        rewards, terminations, truncations = {}, {}, {}
        for i, agent in enumerate(self.possible_agents):
            reward = result.reward_L[i] + result.reward_F[i]
            rewards[agent] = float(reward) if real[i] else 0.0
            terminations[agent] = bool(over and not time_over)
            truncations[agent] = bool(time_over)
        self.agents = [] if over else list(self.possible_agents)
        self._render_if_human()
        return observations, rewards, terminations, truncations, infos

    def _fixed_views(
        self, result: SlotStep, real: np.ndarray
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        observations, infos = {}, {}
        state = self._episode.sim.state
        for i, agent in enumerate(self.possible_agents):
            if real[i]:
                obs = {**result.observation, "ego": i}
            else:
                obs = {**self._padding, "ego": i}
            obs[AGENT_MASK_KEY] = np.array([real[i]], dtype=np.int8)
            observations[agent] = obs
            info = slot_info(result, state, i)
            if not real[i]:
                info["reward_L"] = info["reward_F"] = 0.0
                info["reward_terms"] = dict.fromkeys(info["reward_terms"], 0.0)
            info["padded"] = not bool(real[i])
            info["active"] = bool(result.on_road[i]) and not result.episode_over
            infos[agent] = info
        return observations, infos
