"""Networks over per-slot embeddings: dueling Q-network, actor and critic.

Each network owns its features extractor (as SB3's TD3 does by default) and
returns one output per CAV slot, so parameters are shared across CAVs while
each CAV's action is read from its own node.
"""

from __future__ import annotations

from typing import Any

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import Tensor, nn


def dueling(value: Tensor, advantage: Tensor) -> Tensor:
    """Q = V + A − mean_a A (§IV-B, eq. "Lvalue").

    Args:
        value: [..., 1] state value.
        advantage: [..., A] action advantages.

    Returns:
        [..., A] Q-values.
    """
    return value + advantage - advantage.mean(dim=-1, keepdim=True)


def _mlp(in_dim: int, out_dim: int, net_arch: list[int]) -> nn.Sequential:
    return nn.Sequential(*create_mlp(in_dim, out_dim, net_arch, nn.ReLU))


class DuelingQNetwork(nn.Module):
    """Dueling Q-network: extractor, then value and advantage streams.

    Args:
        observation_space: the env's Dict observation space.
        n_actions: number of discrete actions per CAV.
        features_extractor_class: an extractor from ``extractors``.
        features_extractor_kwargs: its keyword arguments (``dimension`` …).
        net_arch: hidden widths of each stream.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        n_actions: int,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        net_arch: list[int],
    ) -> None:
        super().__init__()
        self.features_extractor = features_extractor_class(
            observation_space, **features_extractor_kwargs
        )
        dim = self.features_extractor.features_dim
        self.value = _mlp(dim, 1, net_arch)
        self.advantage = _mlp(dim, n_actions, net_arch)

    def forward(self, obs: dict[str, Tensor], slots: Tensor | None = None) -> Tensor:
        """Q-values [B, M, n_actions], or [B, n_actions] of ``slots`` [B]."""
        h = self.features_extractor(obs, slots)
        return dueling(self.value(h), self.advantage(h))


class Actor(nn.Module):
    """Deterministic policy μ(g): normalised acceleration in [-1, 1] per slot.

    Args:
        observation_space: the env's Dict observation space.
        features_extractor_class: an extractor from ``extractors``.
        features_extractor_kwargs: its keyword arguments.
        net_arch: hidden widths of the head.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        net_arch: list[int],
    ) -> None:
        super().__init__()
        self.features_extractor = features_extractor_class(
            observation_space, **features_extractor_kwargs
        )
        self.head = _mlp(self.features_extractor.features_dim, 1, net_arch)

    def forward(self, obs: dict[str, Tensor], slots: Tensor | None = None) -> Tensor:
        """Actions [B, M] in [-1, 1], or [B] of ``slots`` [B]."""
        h = self.features_extractor(obs, slots)
        return torch.tanh(self.head(h)).squeeze(-1)


class Critic(nn.Module):
    """Q(g, a) per slot: the slot's embedding and its own action.

    Args:
        observation_space: the env's Dict observation space.
        features_extractor_class: an extractor from ``extractors``.
        features_extractor_kwargs: its keyword arguments.
        net_arch: hidden widths of the head (wider than the actor's, §IV-C).
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_extractor_class: type[BaseFeaturesExtractor],
        features_extractor_kwargs: dict[str, Any],
        net_arch: list[int],
    ) -> None:
        super().__init__()
        self.features_extractor = features_extractor_class(
            observation_space, **features_extractor_kwargs
        )
        self.head = _mlp(self.features_extractor.features_dim + 1, 1, net_arch)

    def forward(
        self, obs: dict[str, Tensor], actions: Tensor, slots: Tensor | None = None
    ) -> Tensor:
        """Q-values [B, M] of ``actions`` [B, M] (normalised).

        With ``slots`` [B]: Q-values [B] of each sample's slot and action [B].
        """
        return self.q_from_features(self.features_extractor(obs, slots), actions)

    def q_from_features(self, features: Tensor, actions: Tensor) -> Tensor:
        """Q-values [...] from slot embeddings [..., D] and actions [...]."""
        inputs = torch.cat([features, actions.unsqueeze(-1)], dim=-1)
        return self.head(inputs).squeeze(-1)
