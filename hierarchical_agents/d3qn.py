"""Flat D3QN baseline: one dueling double DQN over the joint action (Table II).

Each CAV slot picks one of ``3 × K`` joint actions (lane command × one of K
accelerations) every env step from an MLP on its own L node features, and
learns from the sum of its L and F rewards of that step. Parameters are shared
across CAVs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from hierarchical_agents.adapter import (
    LANE_KEEP_INDEX,
    checked_lane_action_mask,
    lane_action_masks,
    lane_decisions,
    slot_outcomes,
    slot_rewards,
)
from hierarchical_agents.base import CAVAlgorithm, cav_mask, shared_extractor_kwargs
from hierarchical_agents.buffers import StepWriter, replay_buffer, train_on_batch
from hierarchical_agents.extractors import MLPExtractor
from hierarchical_agents.gddqn import GDDQN
from hierarchical_agents.hyperparams import DQNHyperparams, from_mapping
from hierarchical_agents.pah import N_LANE_COMMANDS
from hierarchical_agents.schedules import ExponentialSchedule, LinearSchedule

#: Default acceleration set [m/s²]: a_dec = −5 to a_acc = 3 in 1 m/s² steps.
DEFAULT_ACCELERATIONS = (-5.0, -4.0, -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0)


class D3QN(CAVAlgorithm):
    """Flat D3QN over (lane command, discretised acceleration).

    Args:
        env: the centralised gymnasium env.
        accelerations: the acceleration set [m/s²] (clipped to the env's range).
        features_extractor_kwargs: ``MLPExtractor`` arguments (no ``dimension``).
        dqn: hyperparameters (``DQNHyperparams`` or a mapping; steps are env
            steps).
        **kwargs: ``CAVAlgorithm`` arguments (seed, device, verbose, ...).
    """

    HYPERPARAMS: ClassVar[dict[str, type]] = {"dqn": DQNHyperparams}

    def __init__(
        self,
        env: gym.Env | None,
        accelerations: Sequence[float] = DEFAULT_ACCELERATIONS,
        features_extractor_kwargs: Mapping[str, Any] | None = None,
        dqn: DQNHyperparams | Mapping[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(env, **kwargs)
        if len(accelerations) < 1:
            raise ValueError("accelerations must hold at least one value")
        self.accelerations = np.clip(
            np.asarray(accelerations, dtype=np.float32), self.a_dec, self.a_acc
        )
        self.dqn_params: DQNHyperparams = from_mapping(self.HYPERPARAMS["dqn"], dqn)
        extractor_kwargs = shared_extractor_kwargs(features_extractor_kwargs)
        self._params.update(
            accelerations=tuple(float(a) for a in accelerations),
            features_extractor_kwargs=extractor_kwargs,
            dqn=dataclasses.asdict(self.dqn_params),
        )
        p = self.dqn_params
        self.n_actions = N_LANE_COMMANDS * len(self.accelerations)
        self.agent = GDDQN.from_hyperparams(
            self.observation_space,
            self.n_actions,
            MLPExtractor,
            {**extractor_kwargs, "dimension": "L"},
            p,
            self.device,
        )
        self.epsilon = ExponentialSchedule(
            p.exploration_initial, p.exploration_final, p.exploration_steps
        )
        self.beta = LinearSchedule(p.priority_weight_initial, 1.0, p.exploration_steps)
        self.buffer = replay_buffer(
            p.buffer_size,
            self.observation_space,
            "L",
            True,
            p.priority_exponent,
            self.device,
            p.n_steps,
            p.gamma,
            self.n_actions if p.action_masking else 0,
        )
        self._writer = StepWriter(self.buffer)
        self._joint_mask: np.ndarray | None = None  # with dqn.action_masking
        # masked_exploration="all": a masked draw keeps the lane, not the accel
        k = len(self.accelerations)
        self._substitutes = (
            LANE_KEEP_INDEX * k + np.arange(self.n_actions) % k
            if p.masked_exploration == "all"
            else None
        )

    def joint_mask(self, lane_mask: np.ndarray, deciding: np.ndarray) -> np.ndarray:
        """The [M, 3K] bool mask of the joint actions allowed.

        A joint action is allowed where its lane part is: by ``lane_mask``
        [M, 3] on slots whose lane command the env reads (``deciding`` [M]),
        "keep" only elsewhere (the env ignores the command there).
        """
        keep_only = np.zeros_like(lane_mask)
        keep_only[:, LANE_KEEP_INDEX] = True
        lane = np.where(np.asarray(deciding, bool)[:, None], lane_mask, keep_only)
        return np.repeat(lane, len(self.accelerations), axis=1)

    def _read_joint_mask(self, info: Mapping[str, Any]) -> None:
        """Keep the joint mask of the next observation (masking only)."""
        if self.dqn_params.action_masking:
            m = self.n_cavs
            self._joint_mask = self.joint_mask(
                lane_action_masks(info, m, self.dqn_params.mask_scope),
                lane_decisions(info, m),
            )

    def joint_to_env(self, joint: np.ndarray) -> dict[str, np.ndarray]:
        """Split joint indices [M] into the env's lane and accel [m/s²] arrays."""
        lane, accel = np.divmod(np.asarray(joint), len(self.accelerations))
        return {"lane": lane.astype(np.int64), "accel": self.accelerations[accel]}

    def _act(
        self,
        obs: dict[str, np.ndarray],
        state: Any,
        deterministic: bool,
        lane_decision: np.ndarray | None,
        action_masks: np.ndarray | None,
    ) -> tuple[dict[str, np.ndarray], Any]:
        epsilon = 0.0 if deterministic else self.epsilon(self.num_timesteps)
        mask = None
        if self.dqn_params.action_masking:
            if action_masks is None or lane_decision is None:
                raise ValueError(
                    "this model was trained with dqn.action_masking=True: pass "
                    "predict(..., lane_decision=info['lane_decision'], "
                    "action_masks=info['lane_action_mask'])"
                )
            lane_mask = checked_lane_action_mask(
                action_masks, self.n_cavs, self.dqn_params.mask_scope
            )
            mask = self.joint_mask(lane_mask, lane_decision)
        joint = self.agent.act(
            self.obs_tensor(obs, "L"), epsilon, self.rng, mask, self._substitutes
        )
        return self.joint_to_env(joint), state

    def _start_episode(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self._writer.discard()
        self._read_joint_mask(info)

    def _collect_step(
        self, obs: dict[str, np.ndarray]
    ) -> tuple[dict[str, np.ndarray], bool, bool, dict[str, Any]]:
        assert self.env is not None
        present = cav_mask(obs)
        joint = self.agent.act(
            self.obs_tensor(obs, "L"),
            self.epsilon(self.num_timesteps),
            self.rng,
            self._joint_mask,
            self._substitutes,
        )
        index = self._writer.observe(obs, self._joint_mask)
        next_obs, _, terminated, truncated, info = self.env.step(
            self.joint_to_env(joint)
        )
        r_l, r_f = slot_rewards(info, self.n_cavs)
        terminal, _ = slot_outcomes(info, present)
        self._writer.step(index, present, joint, r_l + r_f, terminal)
        self._read_joint_mask(info)
        return next_obs, bool(terminated), bool(truncated), info

    def _end_episode(self, final_obs: dict[str, np.ndarray]) -> None:
        self._writer.observe(final_obs, self._joint_mask)
        self._writer.discard()

    def _train(self) -> None:
        t, p = self.num_timesteps, self.dqn_params
        if t >= p.learning_starts and t % p.train_freq == 0 and len(self.buffer):
            beta = self.beta(t)
            uniform = p.draws_uniformly(t)
            for _ in range(p.gradient_steps):
                (loss,) = train_on_batch(
                    self.buffer,
                    p.batch_size,
                    self.rng,
                    beta,
                    self.agent.train_step,
                    uniform,
                )
                self._record_loss("loss", loss)

    def _exploration(self) -> dict[str, float]:
        return {"epsilon": self.epsilon(self.num_timesteps)}

    def _state_dicts(self) -> dict[str, Any]:
        return {"dqn": self.agent.state_dict()}

    def _load_state_dicts(self, state: dict[str, Any]) -> None:
        self.agent.load_state_dict(state["dqn"])

    def _replay_buffers(self) -> dict[str, Any]:
        return {"dqn": self.buffer}

    def _set_replay_buffers(self, buffers: dict[str, Any]) -> None:
        self.buffer = buffers["dqn"]
        self._writer = StepWriter(self.buffer)
