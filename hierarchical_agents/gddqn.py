"""EG-GDDQN: ε-greedy dueling double graph DQN for one discrete dimension."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import Tensor

from hierarchical_agents.buffers import GraphReplaySamples, importance_weighted
from hierarchical_agents.hyperparams import DQNHyperparams
from hierarchical_agents.policies import DuelingQNetwork
from hierarchical_agents.target_update import SoftTargetUpdate


def double_dqn_target(
    rewards: Tensor,
    dones: Tensor,
    next_q_online: Tensor,
    next_q_target: Tensor,
    gamma: float | Tensor,
    next_mask: Tensor | None = None,
) -> Tensor:
    """TD target r + γ(1 − d)·Q_target(g', argmax_a Q_online(g', a)) (eq. "Lvalue").

    Args:
        rewards: [B].
        dones: [B], 1 where the transition is terminal.
        next_q_online: [B, A] online Q-values of the next observation.
        next_q_target: [B, A] target Q-values of the next observation.
        gamma: discount factor, or [B] discounts γ^k of n-step samples.
        next_mask: [B, A] bool, the actions allowed in the next observation
            (the argmax runs over them only); None: every action.

    Returns:
        [B] TD targets.
    """
    if next_mask is not None:
        next_q_online = next_q_online.masked_fill(~next_mask, -torch.inf)
    best = next_q_online.argmax(dim=-1, keepdim=True)
    next_q = next_q_target.gather(-1, best).squeeze(-1)
    return rewards + gamma * (1.0 - dones) * next_q


class GDDQN:
    """Dueling double DQN over per-slot embeddings, with a soft-updated target.

    Args:
        observation_space: the env's Dict observation space.
        n_actions: discrete actions per CAV.
        features_extractor_class: an extractor from ``extractors``.
        features_extractor_kwargs: its keyword arguments (incl. ``dimension``).
        net_arch: hidden widths of the value and advantage streams.
        learning_rate: Adam learning rate.
        gamma: discount factor per decision.
        tau: soft update rate θ⁻ ← τθ + (1 − τ)θ⁻.
        max_grad_norm: gradient clipping norm.
        td_loss: ``"mse"`` or ``"huber"`` (see ``DQNHyperparams.td_loss``).
        device: torch device.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        n_actions: int,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        net_arch: list[int],
        learning_rate: float,
        gamma: float,
        tau: float,
        max_grad_norm: float = 10.0,
        td_loss: str = "mse",
        device: torch.device | str = "cpu",
    ) -> None:
        self.n_actions = n_actions
        self.td_loss = {"mse": F.mse_loss, "huber": F.smooth_l1_loss}[td_loss]
        self.gamma = gamma
        self.max_grad_norm = max_grad_norm
        self.device = torch.device(device)
        self.q_net = DuelingQNetwork(
            observation_space,
            n_actions,
            features_extractor_class,
            features_extractor_kwargs,
            net_arch,
        ).to(self.device)
        self.q_net_target = copy.deepcopy(self.q_net).requires_grad_(False)
        self._soft_update = SoftTargetUpdate(self.q_net, self.q_net_target, tau)
        self._q_params = list(self.q_net.parameters())
        self.optimizer = torch.optim.Adam(
            self.q_net.parameters(), lr=learning_rate, fused=True
        )

    @classmethod
    def from_hyperparams(
        cls,
        observation_space: spaces.Dict,
        n_actions: int,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        params: DQNHyperparams,
        device: torch.device | str = "cpu",
    ) -> GDDQN:
        """The networks and optimizer that ``params`` describe (see ``__init__``)."""
        return cls(
            observation_space,
            n_actions,
            features_extractor_class,
            features_extractor_kwargs,
            list(params.net_arch),
            params.learning_rate,
            params.gamma,
            params.tau,
            params.max_grad_norm,
            params.td_loss,
            device,
        )

    @torch.inference_mode()
    def act(
        self,
        obs: dict[str, Tensor],
        epsilon: float,
        rng: np.random.Generator,
        action_mask: np.ndarray | None = None,
        substitutes: np.ndarray | None = None,
    ) -> np.ndarray:
        """ε-greedy action per CAV slot of a batch of one observation.

        Args:
            obs: the observation as tensors.
            epsilon: probability of a random action per slot.
            rng: the learner's generator.
            action_mask: [M, A] bool, the actions allowed per slot (each row
                allows at least one): the greedy choice runs over those only;
                None: every action.
            substitutes: [A] int, per action the allowed one the env runs in
                its place (with ``action_mask``). Given, the random action is
                drawn uniformly over all A and a disallowed draw becomes its
                substitute, so exploration visits the commands the env runs
                as often as without a mask; None: it is drawn uniformly over
                the allowed actions.

        Returns:
            [M] int64 action indices (each slot explores independently).

        Raises:
            ValueError: on ``substitutes`` without ``action_mask``.
        """
        if substitutes is not None and action_mask is None:
            raise ValueError("substitutes replace masked actions: pass action_mask")
        q = self.q_values(obs)
        if action_mask is not None:
            q = np.where(action_mask, q, -np.inf)
        greedy = q.argmax(axis=-1)
        if epsilon <= 0.0:
            return greedy
        explore = rng.random(greedy.shape[0]) < epsilon
        if action_mask is None or substitutes is not None:
            random = rng.integers(0, self.n_actions, size=greedy.shape[0])
            if substitutes is not None:
                allowed = np.take_along_axis(action_mask, random[:, None], -1)[:, 0]
                random = np.where(allowed, random, substitutes[random])
        else:  # the largest of uniform draws over the allowed actions
            draws = rng.random(action_mask.shape)
            random = np.where(action_mask, draws, -1.0).argmax(axis=-1)
        return np.where(explore, random, greedy)

    @torch.inference_mode()
    def q_values(self, obs: dict[str, Tensor]) -> np.ndarray:
        """Online Q-values of a batch of one observation.

        Returns:
            [M, n_actions] float32, one row per CAV slot.
        """
        return self.q_net(obs)[0].cpu().numpy()

    def train_step(self, batch: GraphReplaySamples) -> tuple[float, np.ndarray]:
        """One gradient step and soft target update.

        The target moves by τ after every update of the online network, as in
        Algorithm 1. A prioritised batch weights each sample's loss by its
        importance-sampling weight.

        Returns:
            (TD loss, |δ| [B] of the batch before the step).
        """
        with torch.no_grad():
            target = double_dqn_target(
                batch.rewards,
                batch.dones,
                self.q_net(batch.next_observations, batch.slots),
                self.q_net_target(batch.next_observations, batch.slots),
                self.gamma if batch.discounts is None else batch.discounts,
                batch.next_action_masks,
            )
        q = self.q_net(batch.observations, batch.slots)
        q = q.gather(-1, batch.actions.long().unsqueeze(-1)).squeeze(-1)
        loss = importance_weighted(self.td_loss, q, target, batch)
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self._q_params, self.max_grad_norm)
        self.optimizer.step()
        self.soft_update()
        return float(loss.item()), (q - target).abs().detach().cpu().numpy()

    @property
    def tau(self) -> float:
        """Soft update rate τ of the target (read-only: set at construction)."""
        return self._soft_update.tau

    def soft_update(self) -> None:
        """Move the target network toward the online one by τ."""
        self._soft_update()

    def state_dict(self) -> dict[str, Any]:
        """Networks and optimizer state."""
        return {
            "q_net": self.q_net.state_dict(),
            "q_net_target": self.q_net_target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""
        self.q_net.load_state_dict(state["q_net"])
        self.q_net_target.load_state_dict(state["q_net_target"])
        self.optimizer.load_state_dict(state["optimizer"])
