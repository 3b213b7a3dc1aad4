"""gymnasium API of MixedAutonomyRamp: one controller for all CAV slots.

``gymnasium.make("MixedAutonomyRamp-v0", config=..., render_mode=...)``.

Observation: ``Dict(nodes_L, adj_L, nodes_F, adj_F, node_mask, cav_mask)``,
the graph of the whole road plus ``cav_mask`` [M] int8 (1 where that CAV slot is
on the road). Action: ``Dict(lane=MultiDiscrete([3] * M), accel=Box(a_dec,
a_acc, (M,)))``; actions of absent slots are ignored. Reward: the sum over CAV
slots of their F and L rewards. The episode terminates when every CAV has left
and truncates at the time limit. ``info`` holds per-slot arrays
(``lane_decision``, ``lane_command_ignored``, ``reward_L``, ``reward_F``,
``reward_terms``, ``outcome``, ``done_slots``, ``position``, ``lane``,
``speed``) and, on the last step, ``metrics`` (docs/environment.md § Metrics).

See ``docs/environment.md`` for the full tables.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mixed_autonomy_env.config import RampConfig, make_config
from mixed_autonomy_env.envs.actions import check_joint_action, joint_action_space
from mixed_autonomy_env.envs.core import RampEpisode, SlotStep
from mixed_autonomy_env.envs.views import RenderingMixin, check_seed, joint_info
from mixed_autonomy_env.observation import observation_spaces


class MixedAutonomyRampEnv(RenderingMixin, gym.Env):
    """Centralised view of the on/off-ramp highway for single-controller code.

    Args:
        config: A :class:`RampConfig`, a mapping of its fields, or None.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: RampConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.cfg = make_config(config)
        self._init_rendering(render_mode)
        self._episode = RampEpisode(self.cfg)
        self.observation_space = spaces.Dict(
            {
                **observation_spaces(self.cfg),
                "cav_mask": spaces.Box(0, 1, (self.cfg.n_cavs,), np.int8),
            }
        )
        self.action_space = joint_action_space(self.cfg)
        self._over = True

    @property
    def simulator(self):
        """The underlying :class:`~mixed_autonomy_env.sim.RampSimulator`."""
        return self._episode.sim

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict]:
        """Start an episode (the first CAV is on the road on return).

        Raises:
            ValueError: On a seed that is not ``None`` or a non-negative
                integer.
        """
        seed = check_seed(seed)
        super().reset(seed=seed)
        if seed is None:  # keep gymnasium's seeding semantics: one stream
            seed = int(self.np_random.integers(2**63 - 1))
        result = self._episode.reset(seed)
        self._over = False
        return self._view(result)

    def step(
        self, action: Mapping[str, Any]
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        """Advance one step of ``cfg.dt``.

        Raises:
            ValueError: On an action outside the action space (NaN/inf
                acceleration, lane outside 0..2, wrong structure), or after
                the episode is over.
        """
        if self._over:
            raise ValueError("the episode is over: call reset() first")
        lane, accel = check_joint_action(action, self.cfg)
        result = self._episode.step(lane, accel)
        self._over = result.episode_over
        obs, info = self._view(result)
        reward = float(
            np.sum(result.reward_L[result.acted] + result.reward_F[result.acted])
        )
        truncated = bool(result.episode_over and self._episode.sim.time_over)
        terminated = bool(result.episode_over and not truncated)
        self._render_if_human()
        return obs, reward, terminated, truncated, info

    def _view(self, result: SlotStep) -> tuple[dict[str, np.ndarray], dict]:
        obs = {**result.observation, "cav_mask": result.on_road.astype(np.int8)}
        return obs, joint_info(result, self._episode.sim.state, self.cfg.n_cavs)

    def trajectories(self) -> dict[str, np.ndarray]:
        """Every vehicle's (t, x, lane, v) history (``record_trajectories``)."""
        return self._episode.sim.trajectories()
