from __future__ import annotations

import pytest
import torch
from torch_geometric.nn import DenseGATConv, DenseGCNConv

from hierarchical_agents.layers import EDGE_WEIGHTINGS, RowGATConv, RowGCNConv

B, N, M, F_IN, C, H = 3, 9, 3, 6, 5, 3


def random_graph(seed: int, binary: bool = True, hv_self_only: bool = False):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(B, N, F_IN, generator=g)
    adj = (torch.rand(B, N, N, generator=g) < 0.4).float()
    if not binary:
        adj = adj * torch.rand(B, N, N, generator=g)
    if hv_self_only:
        adj[:, M:] = 0.0
    idx = torch.arange(N)
    adj[:, idx, idx] = 1.0
    return x, adj, torch.ones(B, N)


def pyg_gat_like(layer: RowGATConv) -> DenseGATConv:
    ref = DenseGATConv(F_IN, C, heads=H, concat=True, bias=False)
    with torch.no_grad():
        ref.lin.weight.copy_(layer.lin.weight)
        ref.att_src.copy_(layer.att_src)
        ref.att_dst.copy_(layer.att_dst)
    return ref


@pytest.mark.parametrize("edge_weighting", EDGE_WEIGHTINGS)
def test_row_gat__equals_pyg_dense_gat_on_unit_weights(edge_weighting: str) -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=H, edge_weighting=edge_weighting)
    x, adj, mask = random_graph(1)
    ours = layer.head_outputs(x, adj, mask).reshape(B, N, H * C)
    theirs = pyg_gat_like(layer)(x, adj, add_loop=False)
    torch.testing.assert_close(ours, theirs, atol=1e-5, rtol=1e-5)


def test_row_gat__cav_rows_equal_full_graph_rows() -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=H)
    x, adj, mask = random_graph(2, binary=False)
    full = layer(x, adj, mask)
    rows = layer(x, adj[:, :M], mask)
    torch.testing.assert_close(rows, full[:, :M])


def test_row_gat__forward_self_equals_self_loop_only_rows() -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=H)
    x, adj, mask = random_graph(3, hv_self_only=True)
    torch.testing.assert_close(layer(x, adj, mask)[:, M:], layer.forward_self(x[:, M:]))


def test_row_gat__zero_attention_on_non_edges_and_rows_sum_to_one() -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=H)
    x, adj, mask = random_graph(4, binary=False)
    mask[:, -1] = 0.0  # a padded node is no edge either
    alpha = layer.attention(x, adj, mask)  # [B, H, R, N]
    edge = (adj * mask.unsqueeze(1) > 0).unsqueeze(1).expand_as(alpha)
    assert torch.all(alpha[~edge] == 0)
    torch.testing.assert_close(alpha.sum(-1), torch.ones(B, H, N))


def _row0_logits(layer: RowGATConv, x: torch.Tensor) -> torch.Tensor:
    """Unweighted LeakyReLU logits of node 0 toward every node, sample 0."""
    xw = layer.lin(x[0])
    return torch.nn.functional.leaky_relu(
        (xw * layer.att_src[0, 0, 0]).sum(-1) + (xw[0] * layer.att_dst[0, 0, 0]).sum(),
        0.2,
    )


def test_row_gat__logits_multiplied_by_edge_weight() -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=1, edge_weighting="scale_logits")
    x, adj, mask = random_graph(5, binary=False)
    alpha = layer.attention(x, adj, mask)[0, 0, 0]
    e = _row0_logits(layer, x) * adj[0, 0]
    edges = adj[0, 0] > 0
    expected = torch.zeros(N)
    expected[edges] = torch.softmax(e[edges], dim=0)
    torch.testing.assert_close(alpha, expected)


def test_row_gat__log_bias_attention_proportional_to_weight() -> None:
    torch.manual_seed(0)
    layer = RowGATConv(F_IN, C, heads=1, edge_weighting="log_bias")
    x, adj, mask = random_graph(5, binary=False)
    alpha = layer.attention(x, adj, mask)[0, 0, 0]
    unnormalised = adj[0, 0] * _row0_logits(layer, x).exp()
    torch.testing.assert_close(alpha, unnormalised / unnormalised.sum())


def test_row_gat__log_bias_edge_of_vanishing_weight_draws_no_attention() -> None:
    torch.manual_seed(0)
    x, adj, mask = random_graph(9)
    adj[:, 0, 1] = 1e-12  # an edge that exists, with a weight of almost 0
    log_bias = RowGATConv(F_IN, C, heads=H, edge_weighting="log_bias")
    scaled = RowGATConv(F_IN, C, heads=H, edge_weighting="scale_logits")
    scaled.load_state_dict(log_bias.state_dict())
    assert log_bias.attention(x, adj, mask)[:, :, 0, 1].max() < 1e-9
    # scaled logits: that edge's logit is ~0, so it keeps a share of the softmax
    assert scaled.attention(x, adj, mask)[:, :, 0, 1].min() > 1e-3


def test_row_gat__unknown_edge_weighting_raises() -> None:
    with pytest.raises(ValueError, match="edge_weighting"):
        RowGATConv(F_IN, C, edge_weighting="weighted")


def test_row_gat__empty_row_gives_finite_output() -> None:
    layer = RowGATConv(F_IN, C, heads=H)
    x, adj, mask = random_graph(6)
    adj[:, 0] = 0.0
    out = layer(x, adj, mask)
    assert torch.isfinite(out).all()


def test_row_gcn__equals_pyg_dense_gcn() -> None:
    torch.manual_seed(0)
    layer = RowGCNConv(F_IN, C)
    ref = DenseGCNConv(F_IN, C)
    with torch.no_grad():
        ref.lin.weight.copy_(layer.lin.weight)
        ref.bias.copy_(layer.bias)
    x, adj, mask = random_graph(7, binary=False)
    torch.testing.assert_close(
        layer(x, adj, mask), ref(x, adj, add_loop=False), atol=1e-5, rtol=1e-5
    )
    x, adj, mask = random_graph(8, binary=False, hv_self_only=True)
    torch.testing.assert_close(
        layer(x, adj[:, :M], mask),
        ref(x, adj, add_loop=False)[:, :M],
        atol=1e-5,
        rtol=1e-5,
    )


@pytest.mark.parametrize("layer_cls", [RowGATConv, RowGCNConv])
def test_row_layers__picked_rows_equal_the_full_update(layer_cls) -> None:
    torch.manual_seed(0)
    layer = layer_cls(F_IN, C)
    x, adj, mask = random_graph(9, binary=False, hv_self_only=True)
    rows = torch.tensor([[2, 0], [1, 1], [0, 2]])  # [B, R'] per sample
    full = layer(x, adj[:, :M], mask)
    expected = torch.stack([full[b, rows[b]] for b in range(B)])
    torch.testing.assert_close(layer(x, adj[:, :M], mask, rows=rows), expected)
