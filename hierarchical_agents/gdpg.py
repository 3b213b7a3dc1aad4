"""EN-GDPG: DDPG actor-critic with Gaussian exploration noise, over graphs."""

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
from hierarchical_agents.hyperparams import DDPGHyperparams
from hierarchical_agents.policies import Actor, Critic
from hierarchical_agents.target_update import SoftTargetUpdate


def ddpg_critic_target(
    rewards: Tensor, dones: Tensor, next_q: Tensor, gamma: float
) -> Tensor:
    """Critic target r + γ(1 − d)·Q'(g', μ'(g')) (eq. "Fvalue").

    Args:
        rewards: [B].
        dones: [B], 1 where the transition is terminal.
        next_q: [B] target critic's value of the target actor's next action.
        gamma: discount factor.
    """
    return rewards + gamma * (1.0 - dones) * next_q


class GDPG:
    """DDPG over per-slot embeddings; actions are normalised to [-1, 1].

    Args:
        observation_space: the env's Dict observation space.
        features_extractor_class: an extractor from ``extractors``.
        actor_extractor_kwargs: actor extractor's keyword arguments.
        critic_extractor_kwargs: critic extractor's keyword arguments.
        actor_net_arch: hidden widths of the actor head.
        critic_net_arch: hidden widths of the critic head (wider, §IV-C).
        actor_learning_rate: Adam learning rate of the actor.
        critic_learning_rate: Adam learning rate of the critic.
        gamma: discount factor per step.
        tau: soft update rate of both targets.
        device: torch device.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_extractor_class: type[BaseFeaturesExtractor],
        actor_extractor_kwargs: dict[str, Any],
        critic_extractor_kwargs: dict[str, Any],
        actor_net_arch: list[int],
        critic_net_arch: list[int],
        actor_learning_rate: float,
        critic_learning_rate: float,
        gamma: float,
        tau: float,
        device: torch.device | str = "cpu",
    ) -> None:
        self.gamma = gamma
        self.device = torch.device(device)
        self.actor = Actor(
            observation_space,
            features_extractor_class,
            actor_extractor_kwargs,
            actor_net_arch,
        ).to(self.device)
        self.critic = Critic(
            observation_space,
            features_extractor_class,
            critic_extractor_kwargs,
            critic_net_arch,
        ).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self._soft_updates = (
            SoftTargetUpdate(self.actor, self.actor_target, tau),
            SoftTargetUpdate(self.critic, self.critic_target, tau),
        )
        self.actor_optimizer = torch.optim.Adam(
            self.actor.parameters(), lr=actor_learning_rate, fused=True
        )
        self.critic_optimizer = torch.optim.Adam(
            self.critic.parameters(), lr=critic_learning_rate, fused=True
        )

    @classmethod
    def from_hyperparams(
        cls,
        observation_space: spaces.Dict,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        params: DDPGHyperparams,
        device: torch.device | str = "cpu",
    ) -> GDPG:
        """The networks and optimizers that ``params`` describe.

        Args:
            observation_space: the env's Dict observation space.
            features_extractor_class: an extractor from ``extractors``.
            features_extractor_kwargs: the actor extractor's keyword arguments;
                the critic's are the same, ``params.critic_features_dim`` wide.
            params: EN-GDPG hyperparameters.
            device: torch device.
        """
        width = params.critic_features_dim
        return cls(
            observation_space,
            features_extractor_class,
            features_extractor_kwargs,
            {**features_extractor_kwargs, "features_dim": width, "hidden_dim": width},
            list(params.actor_net_arch),
            list(params.critic_net_arch),
            params.actor_learning_rate,
            params.critic_learning_rate,
            params.gamma,
            params.tau,
            device,
        )

    @torch.inference_mode()
    def act(
        self, obs: dict[str, Tensor], sigma: float, rng: np.random.Generator
    ) -> np.ndarray:
        """μ(g) + N(0, σ²), clipped to [-1, 1], per slot of one observation.

        Returns:
            [M] float32 normalised accelerations.
        """
        action = self.actor(obs)[0].cpu().numpy()
        if sigma > 0.0:
            action = action + rng.normal(0.0, sigma, size=action.shape)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    def train_step(self, batch: GraphReplaySamples) -> tuple[float, float, np.ndarray]:
        """One critic and actor step, then the soft target updates (Algorithm 1).

        A prioritised batch weights each sample's critic loss by its
        importance-sampling weight; the actor's loss stays the plain mean.

        Returns:
            (critic loss, actor loss, critic |δ| [B] before the step).
        """
        with torch.no_grad():
            next_obs, slots = batch.next_observations, batch.slots
            next_q = self.critic_target(
                next_obs, self.actor_target(next_obs, slots), slots
            )
            target = ddpg_critic_target(batch.rewards, batch.dones, next_q, self.gamma)
        q = self.critic(batch.observations, batch.actions, slots)
        critic_loss = importance_weighted(F.mse_loss, q, target, batch)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()

        # The critic's embedding does not depend on the action: computed without
        # a graph, the actor's gradient skips the critic's extractor.
        with torch.no_grad():
            features = self.critic.features_extractor(batch.observations, slots)
        pi = self.actor(batch.observations, slots)
        actor_loss = -self.critic.q_from_features(features, pi).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        self.soft_update()
        td_errors = (q - target).abs().detach().cpu().numpy()
        return float(critic_loss.item()), float(actor_loss.item()), td_errors

    @property
    def tau(self) -> float:
        """Soft update rate τ of both targets (read-only: set at construction)."""
        return self._soft_updates[0].tau

    def soft_update(self) -> None:
        """Move both target networks toward the online ones by τ."""
        for update in self._soft_updates:
            update()

    def state_dict(self) -> dict[str, Any]:
        """Networks and optimizer states."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
