"""Graph layers that update only the CAV rows of a padded dense graph.

In the traffic graphs only CAV rows have neighbours; an HV row holds its
self-loop only, so after any layer an HV's embedding depends on its own features
alone. These layers therefore compute attention or convolution for the first
``R`` rows (the CAV slots) and offer ``forward_self`` for self-loop-only rows,
which turns an ``N × N`` update into an ``R × N`` one. A training batch needs
one CAV row per sample only (the transition's slot); ``rows`` picks it, which
makes the last layer's update ``1 × N`` per sample.

PyG's dense layers compute all ``N × N`` pairs and cannot weight the attention
logits by the edge weights (ML-MGAT, §IV-C); with ``R = N``, unit weights and the
same parameters these layers equal ``torch_geometric.nn.DenseGATConv`` and
``DenseGCNConv`` (tested).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

_NO_EDGE = -1e9  # finite "minus infinity": an empty row softmaxes without NaN
_MIN_WEIGHT = 1e-30  # log of an edge weight is taken at this floor or above

EDGE_WEIGHTINGS = ("none", "scale_logits", "log_bias")
"""How ``RowGATConv`` uses the edge weights a_uv in its attention logits."""


def gather_rows(values: Tensor, rows: Tensor) -> Tensor:
    """Rows ``rows`` [B, R'] of each sample's ``values`` [B, R, K] → [B, R', K]."""
    return values.gather(1, rows.unsqueeze(-1).expand(-1, -1, values.shape[-1]))


class RowGATConv(nn.Module):
    r"""Multi-head graph attention for the first ``R`` rows (MGAT / ML-MGAT).

    For receiving node :math:`u`, neighbours :math:`v` with
    :math:`a_{uv} > 0` and head :math:`k`:

    .. math::
        e^k_{uv} = \mathrm{LeakyReLU}\big(\mathbf{a}_k^\top
            [W_k h_u \,\|\, W_k h_v]\big) \cdot a_{uv}, \qquad
        \alpha^k_{uv} = \operatorname{softmax}_{v \in \mathcal{N}_u} e^k_{uv},

    .. math::
        h'_u = \sum_{k=1}^K \sigma\Big(\sum_{v \in \mathcal{N}_u}
            \alpha^k_{uv} W_k h_v + b_k\Big).

    ``edge_weighting`` picks how :math:`a_{uv}` enters:

    - ``"scale_logits"`` (ML-MGAT, §IV-C, the formula above): the logit is
      multiplied by :math:`a_{uv}`, so an edge of weight ≈ 0 gets a logit ≈ 0,
      neither suppressed nor favoured against the others.
    - ``"log_bias"`` (not in the paper): :math:`e^k_{uv} = \mathrm{LeakyReLU}(\cdot)
      + \log a_{uv}`, so :math:`\alpha^k_{uv} \propto a_{uv}\,
      e^{\mathrm{LeakyReLU}(\cdot)}` and an edge's attention shrinks with its
      weight, to 0 as the weight does.
    - ``"none"`` (plain MGAT): the weights only say which edges exist.

    Args:
        in_channels: input features per node.
        out_channels: output features per node (and per head).
        heads: number of heads K.
        edge_weighting: one of :data:`EDGE_WEIGHTINGS`, see above.
        negative_slope: LeakyReLU slope.

    Shapes:
        x: [B, N, in_channels]; adj: [B, R, N] (rows 0..R-1 of the adjacency);
        mask: [B, N]; rows (optional): [B, R'] indices < R of the rows to
        update; output: [B, R, out_channels], or [B, R', out_channels].
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        heads: int = 3,
        edge_weighting: str = "scale_logits",
        negative_slope: float = 0.2,
    ) -> None:
        super().__init__()
        if heads < 1:
            raise ValueError(f"heads must be >= 1, got {heads}")
        if edge_weighting not in EDGE_WEIGHTINGS:
            raise ValueError(
                f"edge_weighting must be one of {EDGE_WEIGHTINGS}, "
                f"got {edge_weighting!r}"
            )
        self.heads = heads
        self.out_channels = out_channels
        self.edge_weighting = edge_weighting
        self.negative_slope = negative_slope
        self.lin = nn.Linear(in_channels, heads * out_channels, bias=False)
        self.att_src = nn.Parameter(torch.empty(1, 1, heads, out_channels))
        self.att_dst = nn.Parameter(torch.empty(1, 1, heads, out_channels))
        self.bias = nn.Parameter(torch.empty(heads, out_channels))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Glorot weights and zero bias, as in PyG."""
        nn.init.xavier_uniform_(self.lin.weight)
        for att in (self.att_src, self.att_dst):
            bound = math.sqrt(6.0 / (att.size(-2) + att.size(-1)))
            nn.init.uniform_(att, -bound, bound)
        nn.init.zeros_(self.bias)

    def _head_weights(self) -> Tensor:
        """W_k as [H, C, in_channels]."""
        return self.lin.weight.view(self.heads, self.out_channels, -1)

    def attention(
        self, x: Tensor, adj: Tensor, mask: Tensor, rows: Tensor | None = None
    ) -> Tensor:
        """Attention weights [B, H, R, N] (R' with ``rows``), zero on non-edges.

        The logit terms a_k · W_k h are computed as h · (W_kᵀ a_k), so the
        projected features W_k h of all N nodes are never formed.
        """
        if rows is None:
            x_dst = x[:, : adj.shape[1]]
        else:
            x_dst, adj = gather_rows(x, rows), gather_rows(adj, rows)
        w = self._head_weights()
        src = torch.einsum("hcf,hc->fh", w, self.att_src[0, 0])  # [F, H]
        dst = torch.einsum("hcf,hc->fh", w, self.att_dst[0, 0])
        alpha_src = (x @ src).transpose(1, 2).unsqueeze(2)  # [B, H, 1, N]
        alpha_dst = (x_dst @ dst).transpose(1, 2).unsqueeze(3)  # [B, H, R, 1]
        logits = F.leaky_relu(alpha_src + alpha_dst, self.negative_slope)
        weight = (adj * mask.unsqueeze(1)).unsqueeze(1)  # [B, 1, R, N]
        if self.edge_weighting == "scale_logits":
            logits = logits * weight
        elif self.edge_weighting == "log_bias":
            logits = logits + weight.clamp_min(_MIN_WEIGHT).log()
        edge = weight > 0
        return logits.masked_fill(~edge, _NO_EDGE).softmax(dim=-1) * edge

    def head_outputs(
        self, x: Tensor, adj: Tensor, mask: Tensor, rows: Tensor | None = None
    ) -> Tensor:
        """Per-head aggregated messages before bias and activation [B, R, H, C].

        Aggregates the inputs first and projects after (Σ α W h = W Σ α h).
        """
        alpha = self.attention(x, adj, mask, rows)
        b, h, r, n = alpha.shape
        aggregated = (alpha.reshape(b, h * r, n) @ x).view(b, h, r, -1)
        return torch.einsum("bhrf,hcf->brhc", aggregated, self._head_weights())

    def forward(
        self, x: Tensor, adj: Tensor, mask: Tensor, rows: Tensor | None = None
    ) -> Tensor:
        """Update rows 0..R-1, or ``rows`` (see the class docstring)."""
        return F.relu(self.head_outputs(x, adj, mask, rows) + self.bias).sum(dim=2)

    def forward_self(self, x: Tensor) -> Tensor:
        """Update rows whose only edge is their self-loop (α = 1) [B, N', C]."""
        b, n, _ = x.shape
        xw = self.lin(x).view(b, n, self.heads, self.out_channels)
        return F.relu(xw + self.bias).sum(dim=2)


class RowGCNConv(nn.Module):
    r"""Graph convolution :math:`D^{-1/2} A D^{-1/2} X W + b` for the first R rows.

    Degrees are row sums (in-degrees) of the weighted adjacency; rows beyond
    ``R`` are taken to hold only their unit self-loop (degree 1), which is the
    traffic graphs' contract. With ``R = N`` the layer equals PyG's
    ``DenseGCNConv(add_loop=False)`` for any graph.

    Args:
        in_channels: input features per node.
        out_channels: output features per node.

    Shapes:
        x: [B, N, in_channels]; adj: [B, R, N]; mask: [B, N]; rows
        (optional): [B, R'] indices < R of the rows to update; output:
        [B, R, out_channels], or [B, R', out_channels].
    """

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.lin = nn.Linear(in_channels, out_channels, bias=False)
        self.bias = nn.Parameter(torch.empty(out_channels))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Glorot weights and zero bias, as in PyG."""
        nn.init.xavier_uniform_(self.lin.weight)
        nn.init.zeros_(self.bias)

    def forward(
        self, x: Tensor, adj: Tensor, mask: Tensor, rows: Tensor | None = None
    ) -> Tensor:
        """Update rows 0..R-1, or ``rows`` (see the class docstring)."""
        r = adj.shape[1]
        adj = adj * mask.unsqueeze(1)
        deg = torch.ones_like(mask)
        deg = torch.cat([adj.sum(-1), deg[:, r:]], dim=1)
        deg_inv_sqrt = deg.clamp(min=1.0).pow(-0.5)  # [B, N]
        if rows is None:
            dst_inv_sqrt = deg_inv_sqrt[:, :r]
        else:
            dst_inv_sqrt, adj = deg_inv_sqrt.gather(1, rows), gather_rows(adj, rows)
        norm = dst_inv_sqrt.unsqueeze(-1) * adj * deg_inv_sqrt.unsqueeze(1)
        return self.lin(norm @ x) + self.bias  # aggregate first: R rows, not N

    def forward_self(self, x: Tensor) -> Tensor:
        """Update rows whose only edge is their unit self-loop [B, N', C]."""
        return self.lin(x) + self.bias
