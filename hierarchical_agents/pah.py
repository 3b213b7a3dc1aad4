"""PAH: parallel asynchronous hierarchical learner (§IV-B, Algorithm 1).

Two dimensions learn in one loop, sharing parameters across CAVs:

- L (lane changing): EG-GDDQN on the L graph; a slot's transition runs from
  one of its lane-decision steps to its next (Δ = 5 env steps), or to its final
  outcome. Trained on L steps (every Δ env steps).
- F (following): EN-GDPG on the F graph, one transition per slot and env step.

Each env step the L network chooses every slot's lane command first; on the
slots that decide this step (the env flags them in the ``info`` returned with
the observation) the command is written into F's a_L node feature before F
chooses the acceleration, so F sees the fresh lane decision (the env does the
same from the next step on).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from hierarchical_agents.adapter import (
    L_REWARD_PAYS_PREVIOUS_COMMAND,
    LANE_KEEP_INDEX,
    DecisionTracker,
    checked_lane_action_mask,
    lane_action_masks,
    lane_command_column,
    lane_decisions,
    slot_crashes,
    slot_outcomes,
    slot_rewards,
    with_lane_command,
)
from hierarchical_agents.base import CAVAlgorithm, cav_mask, shared_extractor_kwargs
from hierarchical_agents.buffers import StepWriter, replay_buffer, train_on_batch
from hierarchical_agents.extractors import MLMGATExtractor
from hierarchical_agents.gddqn import GDDQN
from hierarchical_agents.gdpg import GDPG
from hierarchical_agents.hyperparams import (
    DDPGHyperparams,
    DQNHyperparams,
    from_mapping,
)
from hierarchical_agents.schedules import ExponentialSchedule, LinearSchedule

N_LANE_COMMANDS = 3


@dataclasses.dataclass
class _OpenLaneTransition:
    """An L transition waiting for the slot's next decision or outcome."""

    index: int
    action: int
    reward: float


class PAH(CAVAlgorithm):
    """PAH-GRL: EG-GDDQN for lane commands + EN-GDPG for accelerations.

    Args:
        env: the centralised gymnasium env (``MixedAutonomyRamp-v0``).
        features_extractor_class: extractor of every network (Table II's
            "network"): ``MLPExtractor``, ``GCNExtractor``, ``MGATExtractor``
            or ``MLMGATExtractor``.
        features_extractor_kwargs: its keyword arguments (``features_dim``,
            ``hidden_dim``, ``n_layers``, ``heads``), without ``dimension``.
        lane: L hyperparameters (``DQNHyperparams`` or a mapping of its fields).
        follow: F hyperparameters (``DDPGHyperparams`` or a mapping).
        **kwargs: ``CAVAlgorithm`` arguments (seed, device, verbose, ...).
    """

    HYPERPARAMS: ClassVar[dict[str, type]] = {
        "lane": DQNHyperparams,
        "follow": DDPGHyperparams,
    }

    def __init__(
        self,
        env: gym.Env | None,
        features_extractor_class: type[BaseFeaturesExtractor] = MLMGATExtractor,
        features_extractor_kwargs: Mapping[str, Any] | None = None,
        lane: DQNHyperparams | Mapping[str, Any] | None = None,
        follow: DDPGHyperparams | Mapping[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(env, **kwargs)
        self.lane_params: DQNHyperparams = from_mapping(self.HYPERPARAMS["lane"], lane)
        self.follow_params: DDPGHyperparams = from_mapping(
            self.HYPERPARAMS["follow"], follow
        )
        extractor_kwargs = shared_extractor_kwargs(features_extractor_kwargs)
        self._params.update(
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=extractor_kwargs,
            lane=dataclasses.asdict(self.lane_params),
            follow=dataclasses.asdict(self.follow_params),
        )
        lp, fp = self.lane_params, self.follow_params
        space = self.observation_space
        self.lane_agent = GDDQN.from_hyperparams(
            space,
            N_LANE_COMMANDS,
            features_extractor_class,
            {**extractor_kwargs, "dimension": "L"},
            lp,
            self.device,
        )
        self.follow_agent = GDPG.from_hyperparams(
            space,
            features_extractor_class,
            {**extractor_kwargs, "dimension": "F"},
            fp,
            self.device,
        )
        self.epsilon = ExponentialSchedule(
            lp.exploration_initial, lp.exploration_final, lp.exploration_steps
        )
        self.sigma = ExponentialSchedule(
            fp.noise_initial, fp.noise_final, fp.noise_steps
        )
        self.lane_beta = LinearSchedule(
            lp.priority_weight_initial, 1.0, lp.exploration_steps
        )
        self.follow_beta = LinearSchedule(
            fp.priority_weight_initial, 1.0, fp.noise_steps
        )
        self.lane_buffer = replay_buffer(
            lp.buffer_size,
            space,
            "L",
            True,
            lp.priority_exponent,
            self.device,
            lp.n_steps,
            lp.gamma,
            N_LANE_COMMANDS if lp.action_masking else 0,
        )
        self.follow_buffer = replay_buffer(
            fp.buffer_size, space, "F", False, fp.priority_exponent, self.device
        )
        self._follow_writer = StepWriter(self.follow_buffer)
        self._lane_column = lane_command_column(space)
        self._deciding = np.zeros(self.n_cavs, dtype=bool)
        self._lane_mask: np.ndarray | None = None  # with lane.action_masking
        self._lane_substitutes = (  # masked_exploration="all": a masked draw keeps
            np.full(N_LANE_COMMANDS, LANE_KEEP_INDEX)
            if lp.masked_exploration == "all"
            else None
        )
        self._open_lane: dict[int, _OpenLaneTransition] = {}

    # ---------------------------------------------------------------- acting
    @property
    def lane_steps(self) -> int:
        """L steps so far (one per Δ env steps)."""
        return self.num_timesteps // self.lane_decision_interval

    def _choose(
        self,
        obs: dict[str, np.ndarray],
        deciding: np.ndarray,
        epsilon: float,
        sigma: float,
        lane_mask: np.ndarray | None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """L first, then F on the observation carrying the new lane commands.

        Args:
            obs: the observation.
            deciding: [M] bool, slots whose lane command the env reads now.
            epsilon: ε of the lane commands.
            sigma: σ of the acceleration noise.
            lane_mask: [M, 3] bool, the lane commands L may choose, or None
                (every command).

        Returns:
            lane [M], F's observation, normalised accel [M].
        """
        substitutes = None if lane_mask is None else self._lane_substitutes
        lane = self.lane_agent.act(
            self.obs_tensor(obs, "L"), epsilon, self.rng, lane_mask, substitutes
        )
        obs_f = with_lane_command(obs, lane, deciding, self._lane_column)
        accel = self.follow_agent.act(self.obs_tensor(obs_f, "F"), sigma, self.rng)
        return lane, obs_f, accel

    def _act(
        self,
        obs: dict[str, np.ndarray],
        state: Any,
        deterministic: bool,
        lane_decision: np.ndarray | None,
        action_masks: np.ndarray | None,
    ) -> tuple[dict[str, np.ndarray], DecisionTracker]:
        tracker = state
        if tracker is None:
            tracker = DecisionTracker(self.n_cavs, self.lane_decision_interval)
        deciding = tracker.expected(cav_mask(obs))
        if lane_decision is not None:
            deciding = np.asarray(lane_decision, dtype=bool) & cav_mask(obs)
        epsilon = 0.0 if deterministic else self.epsilon(self.lane_steps)
        sigma = 0.0 if deterministic else self.sigma(self.num_timesteps)
        mask = None
        if self.lane_params.action_masking:
            if action_masks is None:
                raise ValueError(
                    "this model was trained with lane.action_masking=True: pass "
                    "predict(..., action_masks=info['lane_action_mask'])"
                )
            mask = checked_lane_action_mask(
                action_masks, self.n_cavs, self.lane_params.mask_scope
            )
        lane, _, accel = self._choose(obs, deciding, epsilon, sigma, mask)
        tracker.update(deciding)
        return {"lane": lane, "accel": self.accel_from_normalised(accel)}, tracker

    # ------------------------------------------------------------ collecting
    def _start_episode(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self._deciding = lane_decisions(info, self.n_cavs) & cav_mask(obs)
        self._read_lane_mask(info)
        self._open_lane.clear()
        self._follow_writer.discard()

    def _collect_step(
        self, obs: dict[str, np.ndarray]
    ) -> tuple[dict[str, np.ndarray], bool, bool, dict[str, Any]]:
        assert self.env is not None
        present = cav_mask(obs)
        decided = self._deciding
        lane, obs_f, accel = self._choose(
            obs,
            decided,
            self.epsilon(self.lane_steps),
            self.sigma(self.num_timesteps),
            self._lane_mask,
        )
        f_index = self._follow_writer.observe(obs_f)
        action = {"lane": lane, "accel": self.accel_from_normalised(accel)}
        next_obs, _, terminated, truncated, info = self.env.step(action)

        r_l, r_f = slot_rewards(info, self.n_cavs)
        terminal, _ = slot_outcomes(info, present)
        follow_done, bootstrap = terminal, None
        if self.follow_params.bootstrap_at_trip_end:
            follow_done = slot_crashes(info, present)
            bootstrap = terminal & ~follow_done
        self._follow_writer.step(f_index, present, accel, r_f, follow_done, bootstrap)
        self._store_lane(obs, lane, decided, r_l, terminal, present)
        self._deciding = lane_decisions(info, self.n_cavs) & cav_mask(next_obs)
        self._read_lane_mask(info)
        return next_obs, bool(terminated), bool(truncated), info

    def _read_lane_mask(self, info: Mapping[str, Any]) -> None:
        """Keep the mask returned with the next observation (masking only)."""
        if self.lane_params.action_masking:
            self._lane_mask = lane_action_masks(
                info, self.n_cavs, self.lane_params.mask_scope
            )

    def _store_lane(
        self,
        obs: dict[str, np.ndarray],
        lane: np.ndarray,
        decided: np.ndarray,
        r_l: np.ndarray,
        terminal: np.ndarray,
        present: np.ndarray,
    ) -> None:
        """Advance the slots' open L transitions by one env step.

        A decision (the env read this step's lane command) closes the open
        transition with this observation as its next and opens a new one from
        it; an outcome then ends the open transition as terminal, this step's
        reward included. So when a slot decides and finishes on the same step,
        the decision gets its own one-step terminal transition (the outcome's
        reward is not credited to the previous decision).

        Args:
            obs: the observation the step's actions were chosen on.
            lane: [M] lane actions of the step.
            decided: [M] bool, slots whose lane command the env read.
            r_l: [M] L rewards returned by the step.
            terminal: [M] bool, slots whose outcome became final (not timeout).
            present: [M] bool, slots on the road before the step.
        """
        index = None
        if decided.any():
            index = self.lane_buffer.add_observation(obs, self._lane_mask)
        pays_previous = L_REWARD_PAYS_PREVIOUS_COMMAND
        for slot in np.flatnonzero(present):
            open_t = self._open_lane.get(slot)
            reward = float(r_l[slot])
            ends = bool(terminal[slot])
            if decided[slot] and not (ends and pays_previous):
                assert index is not None
                if open_t is not None:
                    if pays_previous:
                        open_t.reward += reward
                    self._close_lane(slot, open_t, index, done=False)
                open_t = _OpenLaneTransition(
                    index, int(lane[slot]), 0.0 if pays_previous else reward
                )
                self._open_lane[slot] = open_t
            elif open_t is not None:
                open_t.reward += reward
            if ends and open_t is not None:
                self._close_lane(slot, open_t, open_t.index, done=True)

    def _close_lane(
        self, slot: int, open_t: _OpenLaneTransition, next_index: int, done: bool
    ) -> None:
        only = np.zeros(self.n_cavs, dtype=bool)
        only[slot] = True
        fill = np.zeros(self.n_cavs, dtype=np.float32)
        self.lane_buffer.add_transitions(
            open_t.index,
            only,
            np.full(self.n_cavs, open_t.action, dtype=np.int64),
            fill + open_t.reward,
            np.full(self.n_cavs, done),
            next_index,
        )
        del self._open_lane[slot]

    def _end_episode(self, final_obs: dict[str, np.ndarray]) -> None:
        # The final observation bootstraps what is still open (time limit).
        self._follow_writer.observe(final_obs)
        self._follow_writer.discard()
        if self._open_lane:
            index = self.lane_buffer.add_observation(final_obs, self._lane_mask)
            for slot, open_t in list(self._open_lane.items()):
                self._close_lane(slot, open_t, index, done=False)

    # -------------------------------------------------------------- training
    def _train(self) -> None:
        t, fp = self.num_timesteps, self.follow_params
        if (
            t >= fp.learning_starts
            and t % fp.train_freq == 0
            and len(self.follow_buffer)
        ):
            beta = self.follow_beta(t)
            uniform = fp.draws_uniformly(t)
            for _ in range(fp.gradient_steps):
                critic_loss, actor_loss = train_on_batch(
                    self.follow_buffer,
                    fp.batch_size,
                    self.rng,
                    beta,
                    self.follow_agent.train_step,
                    uniform,
                )
                self._record_loss("critic_loss_F", critic_loss)
                self._record_loss("actor_loss_F", actor_loss)
        if t % self.lane_decision_interval:
            return
        tl, lp = self.lane_steps, self.lane_params
        if (
            tl >= lp.learning_starts
            and tl % lp.train_freq == 0
            and len(self.lane_buffer)
        ):
            beta = self.lane_beta(tl)
            uniform = lp.draws_uniformly(tl)
            for _ in range(lp.gradient_steps):
                (loss,) = train_on_batch(
                    self.lane_buffer,
                    lp.batch_size,
                    self.rng,
                    beta,
                    self.lane_agent.train_step,
                    uniform,
                )
                self._record_loss("loss_L", loss)

    def _exploration(self) -> dict[str, float]:
        return {
            "epsilon_L": self.epsilon(self.lane_steps),
            "sigma_F": self.sigma(self.num_timesteps),
        }

    # ------------------------------------------------------------ persisting
    def _state_dicts(self) -> dict[str, Any]:
        return {
            "lane": self.lane_agent.state_dict(),
            "follow": self.follow_agent.state_dict(),
        }

    def _load_state_dicts(self, state: dict[str, Any]) -> None:
        self.lane_agent.load_state_dict(state["lane"])
        self.follow_agent.load_state_dict(state["follow"])

    def _replay_buffers(self) -> dict[str, Any]:
        return {"lane": self.lane_buffer, "follow": self.follow_buffer}

    def _set_replay_buffers(self, buffers: dict[str, Any]) -> None:
        self.lane_buffer = buffers["lane"]
        self.follow_buffer = buffers["follow"]
        self._follow_writer = StepWriter(self.follow_buffer)
