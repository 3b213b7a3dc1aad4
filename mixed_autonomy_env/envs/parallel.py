"""PettingZoo parallel API of MixedAutonomyRamp: one agent per CAV.

Agents ``cav_0 .. cav_{M-1}`` join when their CAV appears on the on-ramp and
leave when its outcome is final; they are never revived. Every live agent acts
each step; its lane command is read only on its decision steps (every Δ steps
from its appearance, flagged by ``info["lane_decision"]`` of the previous
return), its acceleration every step.

Observation (per agent): ``Dict(nodes_L, adj_L, nodes_F, adj_F, node_mask,
ego)`` — the graph of the whole road (identical for every agent of a step, and
shared between them: do not write into it) plus ``ego``, the node of the
observing CAV (its slot index). Action: ``Dict(lane=Discrete(3),
accel=Box(a_dec, a_acc, (1,)))``, lane 0 = left (toward the fast lane), 1 =
keep, 2 = right. Rewards: ``reward_F + reward_L`` of the agent; each dimension
is in the info, as are ``reward_terms``, ``lane_decision``,
``lane_command_ignored``, ``outcome``, ``position`` [m], ``lane`` and ``speed``
[m/s], and on the last step ``metrics`` (docs/environment.md § Metrics). Terminations:
``exited``, ``missed_exit``, ``crashed``; truncation: the time limit.

See ``docs/environment.md`` for the full tables.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from mixed_autonomy_env.config import RampConfig, make_config
from mixed_autonomy_env.envs.actions import agent_action_space, check_agent_action
from mixed_autonomy_env.envs.core import RampEpisode, SlotStep
from mixed_autonomy_env.envs.views import RenderingMixin, check_seed, slot_info
from mixed_autonomy_env.observation import observation_spaces


class MixedAutonomyRampParallelEnv(RenderingMixin, ParallelEnv):
    """CAVs merging, overtaking and exiting among IDM/MOBIL human drivers.

    Args:
        config: A :class:`RampConfig`, a mapping of its fields, or None.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata = {
        "name": "mixed_autonomy_ramp_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: RampConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.cfg = make_config(config)
        self._init_rendering(render_mode)
        self.possible_agents = [f"cav_{i}" for i in range(self.cfg.n_cavs)]
        self.agents: list[str] = []
        self._episode = RampEpisode(self.cfg)
        self._obs_space = spaces.Dict(
            {
                **observation_spaces(self.cfg),
                "ego": spaces.Discrete(self.cfg.max_vehicles),
            }
        )
        self._act_space = agent_action_space(self.cfg)

    def observation_space(self, agent: str) -> spaces.Dict:
        """Observation space of ``agent`` (the same object on every call)."""
        self._check_agent(agent)
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Dict:
        """Action space of ``agent`` (the same object on every call)."""
        self._check_agent(agent)
        return self._act_space

    def _check_agent(self, agent: str) -> None:
        if agent not in self.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; agents: {self.possible_agents}")

    @property
    def simulator(self):
        """The underlying :class:`~mixed_autonomy_env.sim.RampSimulator`."""
        return self._episode.sim

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        """Start an episode; at least one CAV is on the road on return.

        Raises:
            ValueError: On a seed that is not ``None`` or a non-negative
                integer.
        """
        result = self._episode.reset(check_seed(seed))
        self.agents = self._live(result)
        return self._views(result, self.agents)

    def step(self, actions: Mapping[str, Mapping[str, Any]]) -> tuple[dict, ...]:
        """Advance one step of ``cfg.dt`` with the actions of every live agent.

        Raises:
            ValueError: On a missing or unknown agent, or an action that is not
                in the action space (NaN/inf acceleration, lane outside 0..2,
                wrong structure).
        """
        lane, accel = self._commands(actions)
        acting = list(self.agents)
        result = self._episode.step(lane, accel)
        self.agents = self._live(result)
        # Agents that joined in this step get their first observation here.
        reported = acting + [a for a in self.agents if a not in acting]
        observations, infos = self._views(result, reported)
        rewards, terminations, truncations = {}, {}, {}
        for agent in reported:
            i = self.possible_agents.index(agent)
            rewards[agent] = float(result.reward_L[i] + result.reward_F[i])
            terminations[agent] = bool(result.terminated[i])
            truncations[agent] = bool(result.truncated[i])
        self._render_if_human()
        return observations, rewards, terminations, truncations, infos

    def _commands(
        self, actions: Mapping[str, Mapping[str, Any]]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Validate the actions of ``self.agents``; lane actions and accels [M].

        Slots without an action get lane 1 (keep) and 0 m/s^2.

        Raises:
            ValueError: After the episode, or on actions that do not cover
                exactly ``self.agents`` or lie outside the action space.
        """
        if not self.agents:
            raise ValueError("the episode is over: call reset() first")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict keyed by agent, not {actions!r}")
        missing = sorted(set(self.agents) - set(actions))
        extra = sorted(set(actions) - set(self.agents))
        if missing or extra:
            raise ValueError(
                f"actions must cover exactly the live agents {self.agents}: "
                f"missing {missing}, not live {extra}"
            )
        m = self.cfg.n_cavs
        lane = np.ones(m, dtype=np.int64)
        accel = np.zeros(m)
        for agent, action in actions.items():
            i = self.possible_agents.index(agent)
            lane[i], accel[i] = check_agent_action(action, self.cfg, agent)
        return lane, accel

    def _live(self, result: SlotStep) -> list[str]:
        if result.episode_over:
            return []
        return [
            a for a, on in zip(self.possible_agents, result.on_road, strict=True) if on
        ]

    def _views(
        self, result: SlotStep, agents: list[str]
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        observations, infos = {}, {}
        state = self._episode.sim.state
        for agent in agents:
            i = self.possible_agents.index(agent)
            observations[agent] = {**result.observation, "ego": i}
            infos[agent] = slot_info(result, state, i)
        return observations, infos

    def trajectories(self) -> dict[str, np.ndarray]:
        """Every vehicle's (t, x, lane, v) history (``record_trajectories``)."""
        return self._episode.sim.trajectories()
