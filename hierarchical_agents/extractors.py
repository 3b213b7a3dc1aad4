"""Feature extractors: one embedding per CAV slot from the graph observation.

Each extractor is an SB3 ``BaseFeaturesExtractor`` that reads one decision
dimension (``"L"`` or ``"F"``) of the Dict observation and returns
``[B, M, features_dim]``: row ``i`` is CAV slot ``i``'s embedding, zero where the
slot is empty. Parameters are shared across CAVs; each CAV's action head reads
its own row. Given ``slots`` [B] (one transition's CAV per sample, as in a
replay batch) they return ``[B, features_dim]`` and compute that row only.
The feature dimension is taken from the observation space, so the same class
works on basic and multilevel graphs.

======================= ============ ===================================
class                   paper name   graph use
======================= ============ ===================================
``MLPExtractor``        DNN          none: the CAV's own node features
``GCNExtractor``        GCN          weighted (multilevel) or binary
``MGATExtractor``       MGAT         edges only (weights ignored)
``MLMGATExtractor``     ML-MGAT      logits × edge weight a_uv (or + log a_uv)
======================= ============ ===================================
"""

from __future__ import annotations

from typing import Any

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import Tensor, nn

from hierarchical_agents.adapter import (
    NODE_MASK,
    adj_key,
    check_observation_space,
    graph_sizes,
    nodes_key,
)
from hierarchical_agents.layers import RowGATConv, RowGCNConv


def at_slots(values: Tensor, slots: Tensor) -> Tensor:
    """Pick each sample's slot row: [B, M, ...] → [B, ...]."""
    return values[torch.arange(values.shape[0], device=values.device), slots]


class _SlotExtractor(BaseFeaturesExtractor):
    """Common part: picks the dimension's keys and masks empty slots.

    Args:
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``.
        features_dim: embedding size per CAV slot.
    """

    def __init__(
        self, observation_space: spaces.Dict, dimension: str, features_dim: int
    ) -> None:
        check_observation_space(observation_space)
        super().__init__(observation_space, features_dim)
        self.dimension = dimension
        self.nodes_key = nodes_key(dimension)
        self.adj_key = adj_key(dimension)
        self.n_nodes, self.n_cavs = graph_sizes(observation_space)
        self.in_features = observation_space[self.nodes_key].shape[-1]

    def _inputs(self, obs: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """Masked node features [B, N, F], CAV adjacency rows [B, M, N], mask."""
        mask = obs[NODE_MASK].float()
        x = obs[self.nodes_key] * mask.unsqueeze(-1)
        adj = obs[self.adj_key][:, : self.n_cavs]
        return x, adj, mask

    def _slot_mask(self, mask: Tensor, slots: Tensor | None) -> Tensor:
        """[B, M, 1] presence of each slot, or [B, 1] of ``slots``."""
        if slots is None:
            return mask[:, : self.n_cavs].unsqueeze(-1)
        return mask.gather(1, slots.unsqueeze(-1))


class MLPExtractor(_SlotExtractor):
    """DNN: an MLP on each CAV's own node features (no graph).

    Args:
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``.
        features_dim: embedding size per CAV slot.
        hidden_dim: width of the hidden layer.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        dimension: str = "L",
        features_dim: int = 64,
        hidden_dim: int = 64,
    ) -> None:
        super().__init__(observation_space, dimension, features_dim)
        self.net = nn.Sequential(
            nn.Linear(self.in_features, hidden_dim),
            nn.ReLU(),
            nn.Linear(hidden_dim, features_dim),
            nn.ReLU(),
        )

    def forward(
        self, observations: dict[str, Tensor], slots: Tensor | None = None
    ) -> Tensor:
        """Embed each CAV slot [B, M, features_dim], or ``slots`` [B, features_dim]."""
        x, _, mask = self._inputs(observations)
        own = x[:, : self.n_cavs] if slots is None else at_slots(x, slots)
        return self.net(own) * self._slot_mask(mask, slots)


class _GraphExtractor(_SlotExtractor):
    """Stack of row-restricted graph layers; the last updates the CAV rows only.

    The CAV embedding is ReLU(graph layers' output + a linear skip of the CAV's
    own features).

    Hidden layers update the CAV rows by message passing and the HV rows by
    their self-loop (``forward_self``), which is exact under the contract that
    HV rows hold only their self-loop.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        dimension: str,
        features_dim: int,
        layers: list[nn.Module],
    ) -> None:
        super().__init__(observation_space, dimension, features_dim)
        self.layers = nn.ModuleList(layers)
        # Skip from the CAV's own features: attention and degree normalisation
        # average the ego node with its neighbours, which dilutes its own state.
        self.skip = nn.Linear(self.in_features, features_dim)

    def forward(
        self, observations: dict[str, Tensor], slots: Tensor | None = None
    ) -> Tensor:
        """Embed each CAV slot [B, M, features_dim], or ``slots`` [B, features_dim]."""
        x_in, adj, mask = self._inputs(observations)
        x, m = x_in, self.n_cavs
        node_mask = mask.unsqueeze(-1)
        for layer in self.layers[:-1]:
            cav = layer(x, adj, mask)
            hv = layer.forward_self(x[:, m:])
            x = torch.relu(torch.cat([cav, hv], dim=1)) * node_mask
        if slots is None:
            out = self.layers[-1](x, adj, mask) + self.skip(x_in[:, :m])
        else:
            out = self.layers[-1](x, adj, mask, rows=slots.unsqueeze(-1))[:, 0]
            out = out + self.skip(at_slots(x_in, slots))
        return torch.relu(out) * self._slot_mask(mask, slots)


def _channels(
    in_features: int, hidden_dim: int, features_dim: int, n_layers: int
) -> list[tuple[int, int]]:
    """(in, out) channels of each graph layer."""
    if n_layers < 1:
        raise ValueError(f"n_layers must be >= 1, got {n_layers}")
    sizes = [in_features] + [hidden_dim] * (n_layers - 1) + [features_dim]
    return list(zip(sizes[:-1], sizes[1:], strict=True))


class GCNExtractor(_GraphExtractor):
    """GCN on the dimension's (weighted or binary) adjacency.

    Args:
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``.
        features_dim: embedding size per CAV slot.
        hidden_dim: width of the hidden graph layers.
        n_layers: number of graph layers.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        dimension: str = "L",
        features_dim: int = 64,
        hidden_dim: int = 64,
        n_layers: int = 1,
    ) -> None:
        in_features = observation_space[nodes_key(dimension)].shape[-1]
        layers = [
            RowGCNConv(i, o)
            for i, o in _channels(in_features, hidden_dim, features_dim, n_layers)
        ]
        super().__init__(observation_space, dimension, features_dim, layers)


class MGATExtractor(_GraphExtractor):
    """Multi-head GAT (heads summed); edge weights only mark which edges exist.

    Args:
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``.
        features_dim: embedding size per CAV slot.
        hidden_dim: width of the hidden graph layers.
        n_layers: number of graph layers.
        heads: number of attention heads K (Table III: 3).
        edge_weighting: how the logits use the edge weights, one of the
            class's ``EDGE_WEIGHTINGS`` (``layers.RowGATConv``); MGAT has only
            ``"none"``.

    Raises:
        ValueError: for an ``edge_weighting`` the class does not have.
    """

    EDGE_WEIGHTINGS: tuple[str, ...] = ("none",)

    def __init__(
        self,
        observation_space: spaces.Dict,
        dimension: str = "L",
        features_dim: int = 64,
        hidden_dim: int = 64,
        n_layers: int = 1,
        heads: int = 3,
        edge_weighting: str = "none",
    ) -> None:
        if edge_weighting not in self.EDGE_WEIGHTINGS:
            raise ValueError(
                f"{type(self).__name__}'s edge_weighting must be one of "
                f"{self.EDGE_WEIGHTINGS}, got {edge_weighting!r}"
            )
        in_features = observation_space[nodes_key(dimension)].shape[-1]
        layers = [
            RowGATConv(i, o, heads=heads, edge_weighting=edge_weighting)
            for i, o in _channels(in_features, hidden_dim, features_dim, n_layers)
        ]
        super().__init__(observation_space, dimension, features_dim, layers)


class MLMGATExtractor(MGATExtractor):
    """ML-MGAT: multi-head GAT whose attention logits use the edge weights.

    Same arguments as ``MGATExtractor``; ``edge_weighting`` is
    ``"scale_logits"`` (§IV-C: logits × a_uv, the default) or ``"log_bias"``
    (logits + log a_uv, not in the paper: attention ∝ a_uv · exp(logit), so an
    edge of weight ≈ 0 draws none).
    """

    EDGE_WEIGHTINGS = ("scale_logits", "log_bias")

    def __init__(
        self, *args: Any, edge_weighting: str = "scale_logits", **kwargs: Any
    ) -> None:
        super().__init__(*args, edge_weighting=edge_weighting, **kwargs)
