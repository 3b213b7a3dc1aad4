from __future__ import annotations

import pytest
import torch
from conftest import batch_obs
from fake_ramp_env import FakeRampEnv

from hierarchical_agents import (
    GCNExtractor,
    MGATExtractor,
    MLMGATExtractor,
    MLPExtractor,
)

EXTRACTORS = [MLPExtractor, GCNExtractor, MGATExtractor, MLMGATExtractor]


@pytest.mark.parametrize("graph", ["multilevel", "basic"])
@pytest.mark.parametrize("cls", EXTRACTORS)
@pytest.mark.parametrize("dimension", ["L", "F"])
def test_extractor__one_embedding_per_cav_slot(cls, graph, dimension) -> None:
    env = FakeRampEnv(graph=graph)
    ext = cls(env.observation_space, dimension=dimension, features_dim=16)
    obs = batch_obs(env, 4)
    out = ext(obs)
    assert out.shape == (4, env.m, 16)
    assert ext.features_dim == 16
    empty = obs["node_mask"][:, : env.m] == 0
    assert torch.all(out[empty] == 0)


@pytest.mark.parametrize("cls", EXTRACTORS)
def test_extractor__padded_nodes_do_not_change_cav_embeddings(cls) -> None:
    env = FakeRampEnv()
    torch.manual_seed(0)
    ext = cls(env.observation_space, dimension="L", features_dim=16)
    obs = batch_obs(env, 4)
    padded = obs["node_mask"] == 0
    padded[:, : env.m] = False
    noisy = {k: v.clone() for k, v in obs.items()}
    noisy["nodes_L"][padded] = torch.randn(
        int(padded.sum()), noisy["nodes_L"].shape[-1]
    )
    noisy["adj_L"][:, : env.m] += padded.unsqueeze(1).float() * 0.7
    cav = obs["node_mask"][:, : env.m] == 1
    torch.testing.assert_close(ext(noisy)[cav], ext(obs)[cav])


@pytest.mark.parametrize("cls", EXTRACTORS)
def test_extractor__hv_order_does_not_change_cav_embeddings(cls) -> None:
    env = FakeRampEnv()
    torch.manual_seed(0)
    ext = cls(env.observation_space, dimension="F", features_dim=16)
    obs = batch_obs(env, 4)
    m, n = env.m, env.n
    perm = torch.cat([torch.arange(m), m + torch.randperm(n - m)])
    shuffled = {
        "nodes_F": obs["nodes_F"][:, perm],
        "adj_F": obs["adj_F"][:, perm][:, :, perm],
        "node_mask": obs["node_mask"][:, perm],
    }
    torch.testing.assert_close(ext(shuffled), ext(obs), atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("n_layers", [1, 2])
@pytest.mark.parametrize("cls", EXTRACTORS)
def test_extractor__slot_rows_equal_the_full_embedding(cls, n_layers) -> None:
    env = FakeRampEnv()
    torch.manual_seed(0)
    kwargs = {} if cls is MLPExtractor else {"n_layers": n_layers}
    ext = cls(env.observation_space, dimension="L", features_dim=16, **kwargs)
    obs = batch_obs(env, 6)
    slots = torch.tensor([0, 1, 1, 0, 1, 0])
    expected = ext(obs)[torch.arange(6), slots]
    torch.testing.assert_close(ext(obs, slots), expected)


def test_mlmgat__depends_on_edge_weights_but_mgat_only_on_edges() -> None:
    env = FakeRampEnv()
    torch.manual_seed(0)
    obs = batch_obs(env, 4)
    rescaled = dict(obs)
    adj = obs["adj_L"].clone()
    adj[:, : env.m] = torch.where(adj[:, : env.m] > 0, 0.5 + adj[:, : env.m] / 2, 0.0)
    rescaled["adj_L"] = adj
    mgat = MGATExtractor(env.observation_space, "L", features_dim=16)
    ml = MLMGATExtractor(env.observation_space, "L", features_dim=16)
    torch.testing.assert_close(mgat(rescaled), mgat(obs))
    assert not torch.allclose(ml(rescaled), ml(obs))


def test_mlmgat__log_bias_differs_from_scaled_logits_on_weighted_edges() -> None:
    env = FakeRampEnv()
    obs = batch_obs(env, 4)
    torch.manual_seed(0)
    scaled = MLMGATExtractor(env.observation_space, "L", features_dim=16)
    torch.manual_seed(0)
    log_bias = MLMGATExtractor(
        env.observation_space, "L", features_dim=16, edge_weighting="log_bias"
    )
    assert not torch.allclose(log_bias(obs), scaled(obs))


@pytest.mark.parametrize("edge_weighting", ["none", "log"])
def test_mlmgat__bad_edge_weighting_raises(edge_weighting: str) -> None:
    with pytest.raises(ValueError, match="edge_weighting"):
        MLMGATExtractor(
            FakeRampEnv().observation_space, "L", edge_weighting=edge_weighting
        )


def test_extractor__accepts_full_or_cav_rows_adjacency() -> None:
    env = FakeRampEnv()
    ext = GCNExtractor(env.observation_space, "L", features_dim=8)
    obs = batch_obs(env, 2)
    rows = dict(obs, adj_L=obs["adj_L"][:, : env.m])
    torch.testing.assert_close(ext(rows), ext(obs))


def test_extractor__bad_dimension_raises() -> None:
    with pytest.raises(ValueError, match="dimension"):
        MLPExtractor(FakeRampEnv().observation_space, dimension="X")
