from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from conftest import SMALL_NETS
from fake_ramp_env import FakeRampEnv
from stable_baselines3.common.utils import polyak_update
from torch import nn

from hierarchical_agents import GDDQN, GDPG, MLPExtractor
from hierarchical_agents.buffers import GraphReplaySamples
from hierarchical_agents.gddqn import double_dqn_target
from hierarchical_agents.gdpg import ddpg_critic_target
from hierarchical_agents.policies import dueling
from hierarchical_agents.target_update import SoftTargetUpdate


def test_dueling__q_is_v_plus_centred_advantage() -> None:
    v = torch.tensor([[2.0], [-1.0]])
    a = torch.tensor([[1.0, 2.0, 6.0], [0.0, 0.0, 3.0]])
    q = dueling(v, a)
    torch.testing.assert_close(q, torch.tensor([[0.0, 1.0, 5.0], [-2.0, -2.0, 1.0]]))
    torch.testing.assert_close(q.mean(-1, keepdim=True), v)


def test_double_dqn_target__online_argmax_target_evaluation() -> None:
    online = torch.tensor([[1.0, 3.0, 2.0], [5.0, 0.0, 1.0]])
    target = torch.tensor([[10.0, 20.0, 30.0], [7.0, 8.0, 9.0]])
    y = double_dqn_target(
        torch.tensor([1.0, 1.0]), torch.tensor([0.0, 1.0]), online, target, 0.5
    )
    # row 0: online picks action 1 → target 20 (not max 30); row 1: terminal.
    torch.testing.assert_close(y, torch.tensor([11.0, 1.0]))


def test_ddpg_critic_target__bootstraps_unless_done() -> None:
    y = ddpg_critic_target(
        torch.tensor([1.0, 2.0]),
        torch.tensor([0.0, 1.0]),
        torch.tensor([4.0, 4.0]),
        0.9,
    )
    torch.testing.assert_close(y, torch.tensor([4.6, 2.0]))


def small_gdpg(space, critic_lr: float, tau: float) -> GDPG:
    """A 32-wide GDPG on MLP extractors: actor lr 1e-2, γ 0.9."""
    nets = {"dimension": "F", **SMALL_NETS}
    return GDPG(space, MLPExtractor, nets, nets, [32], [32], 1e-2, critic_lr, 0.9, tau)


class PeakAt(nn.Module):
    """Critic head with Q = −(a − peak)², keeping the graph to its input."""

    def __init__(self, peak: float) -> None:
        super().__init__()
        self.peak = peak

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return -((z[..., -1:] - self.peak) ** 2) + 0.0 * z[..., :1]


def test_ddpg_actor_step__moves_action_up_the_critic() -> None:
    torch.manual_seed(0)
    env = FakeRampEnv()
    space = env.observation_space
    agent = small_gdpg(space, critic_lr=1e-3, tau=0.01)
    agent.critic.head = PeakAt(0.3)
    agent.critic_target.head = PeakAt(0.3)
    obs, _ = env.reset(seed=0)
    one = {k: torch.as_tensor(np.asarray(obs[k], np.float32))[None] for k in obs}
    batch = GraphReplaySamples(
        observations=one,
        slots=torch.tensor([0]),
        actions=torch.tensor([0.0]),
        next_observations=one,
        rewards=torch.tensor([0.0]),
        dones=torch.tensor([1.0]),
    )
    before = abs(agent.actor(one)[0, 0].item() - 0.3)
    for _ in range(30):
        agent.train_step(batch)
    after = abs(agent.actor(one)[0, 0].item() - 0.3)
    assert after < before / 2


def _one_sample_batch(env: FakeRampEnv, action: torch.Tensor) -> GraphReplaySamples:
    obs, _ = env.reset(seed=0)
    one = {k: torch.as_tensor(np.asarray(obs[k], np.float32))[None] for k in obs}
    return GraphReplaySamples(
        observations=one,
        slots=torch.tensor([0]),
        actions=action,
        next_observations=one,
        rewards=torch.tensor([1.0]),
        dones=torch.tensor([0.0]),
    )


def _assert_polyak(target: nn.Module, old: list, online: nn.Module, tau: float):
    params = zip(target.parameters(), old, online.parameters(), strict=True)
    moved = False
    for got, before, now in params:
        torch.testing.assert_close(got, (1 - tau) * before + tau * now)
        moved |= not torch.equal(got, before)
    assert moved


def test_train_step__moves_the_targets_by_tau_after_every_update() -> None:
    # Algorithm 1: θ⁻ ← τθ + (1 − τ)θ⁻ right after each online update.
    torch.manual_seed(0)
    env = FakeRampEnv()
    space, tau = env.observation_space, 0.1
    dqn = GDDQN(
        space, 3, MLPExtractor, {"dimension": "L", **SMALL_NETS}, [32], 1e-2, 0.9, tau
    )
    ddpg = small_gdpg(space, critic_lr=1e-2, tau=tau)
    for _ in range(2):
        old_q = [p.detach().clone() for p in dqn.q_net_target.parameters()]
        dqn.train_step(_one_sample_batch(env, torch.tensor([1])))
        _assert_polyak(dqn.q_net_target, old_q, dqn.q_net, tau)

        old_actor = [p.detach().clone() for p in ddpg.actor_target.parameters()]
        old_critic = [p.detach().clone() for p in ddpg.critic_target.parameters()]
        ddpg.train_step(_one_sample_batch(env, torch.tensor([0.2])))
        _assert_polyak(ddpg.actor_target, old_actor, ddpg.actor, tau)
        _assert_polyak(ddpg.critic_target, old_critic, ddpg.critic, tau)


def test_train_step__moves_the_targets_after_a_load_state_dict() -> None:
    # The soft update holds the parameter lists it was built with: a loaded
    # state must land in those tensors, not replace them.
    torch.manual_seed(0)
    env = FakeRampEnv()
    space, tau = env.observation_space, 0.1
    args = (space, 3, MLPExtractor, {"dimension": "L", **SMALL_NETS}, [32])
    trained = GDDQN(*args, 1e-2, 0.9, tau)
    trained.train_step(_one_sample_batch(env, torch.tensor([1])))
    dqn = GDDQN(*args, 1e-2, 0.9, tau)
    dqn.load_state_dict(trained.state_dict())
    old_q = [p.detach().clone() for p in dqn.q_net_target.parameters()]
    dqn.train_step(_one_sample_batch(env, torch.tensor([1])))
    _assert_polyak(dqn.q_net_target, old_q, dqn.q_net, tau)


def test_soft_target_update__matches_sb3_polyak_update_bit_for_bit() -> None:
    torch.manual_seed(0)
    online = nn.Sequential(nn.Linear(7, 16), nn.ReLU(), nn.Linear(16, 3))
    ours, sb3 = copy.deepcopy(online), copy.deepcopy(online)
    update = SoftTargetUpdate(online, ours, 0.0123)
    for _ in range(20):
        with torch.no_grad():
            for p in online.parameters():
                p.add_(torch.randn_like(p))
        update()
        polyak_update(online.parameters(), sb3.parameters(), 0.0123)
    for a, b in zip(ours.parameters(), sb3.parameters(), strict=True):
        assert torch.equal(a, b)


def test_soft_target_update__refuses_a_bad_tau_or_another_network() -> None:
    net = nn.Linear(3, 2)
    with pytest.raises(ValueError, match="tau"):
        SoftTargetUpdate(net, copy.deepcopy(net), 1.5)
    with pytest.raises(ValueError, match="differ"):
        SoftTargetUpdate(net, nn.Linear(3, 4), 0.1)


def _two_sample_batch(env: FakeRampEnv, weights: list[float] | None):
    one = _one_sample_batch(env, torch.tensor([1]))
    two = {k: torch.cat([v, v]) for k, v in one.observations.items()}
    return GraphReplaySamples(
        observations=two,
        slots=torch.tensor([0, 1]),
        actions=torch.tensor([1, 2]),
        next_observations=two,
        rewards=torch.tensor([1.0, -3.0]),
        dones=torch.tensor([0.0, 1.0]),
        weights=None if weights is None else torch.tensor(weights),
        indices=None if weights is None else np.array([0, 1]),
    )


def test_train_step__weights_each_td_error_by_its_importance_weight() -> None:
    env = FakeRampEnv()
    losses = {}
    for weights in (None, [1.0, 1.0], [1.0, 0.25]):
        torch.manual_seed(0)
        dqn = GDDQN(
            env.observation_space, 3, MLPExtractor, {"dimension": "L", **SMALL_NETS},
            [32], 1e-2, 0.9, 0.1,
        )  # fmt: skip
        losses[str(weights)], td = dqn.train_step(_two_sample_batch(env, weights))
    squared = td**2
    assert losses["None"] == losses["[1.0, 1.0]"]
    np.testing.assert_allclose(losses["None"], squared.mean(), rtol=1e-5)
    np.testing.assert_allclose(
        losses["[1.0, 0.25]"], (squared * [1.0, 0.25]).mean(), rtol=1e-5
    )
