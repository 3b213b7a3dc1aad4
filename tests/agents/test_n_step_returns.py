"""n-step returns of the L and D3QN replay (``n_steps``, one-step by default)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from conftest import SMALL_NETS, fast_pah_kwargs
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents.buffers import replay_buffer
from hierarchical_agents.gddqn import double_dqn_target
from hierarchical_agents.hyperparams import DQNHyperparams

GAMMA = 0.5


def _marked(obs: dict, mark: float) -> dict:
    """``obs`` with its first L node feature set to ``mark`` (to tell samples apart)."""
    nodes = obs["nodes_L"].copy()
    nodes[0, 0] = mark
    return {**obs, "nodes_L": nodes}


def _draws(buf, n: int = 512) -> dict[tuple[int, int], tuple]:
    """(start mark, slot) -> (return, done, bootstrap mark, discount) of the draws."""
    s = buf.sample(n, np.random.default_rng(0))
    out = {}
    for k in range(n):
        key = (int(s.observations["nodes_L"][k, 0, 0]), int(s.slots[k]))
        discount = None if s.discounts is None else float(s.discounts[k])
        out[key] = (
            float(s.rewards[k]),
            float(s.dones[k]),
            int(s.next_observations["nodes_L"][k, 0, 0]),
            discount,
        )
    return out


@pytest.mark.parametrize("alpha", [0.0, 0.6])
def test_n_step_samples__sum_each_slots_chain_until_an_outcome_or_an_open_end(
    alpha: float,
) -> None:
    env = FakeRampEnv()
    obs, _ = env.reset(seed=0)
    buf = replay_buffer(
        16, env.observation_space, "L", True, alpha, n_steps=3, gamma=GAMMA
    )
    a, b, c, d, e = (buf.add_observation(_marked(obs, k)) for k in range(5))
    one = np.array([True, False])
    two = np.array([False, True])
    # Slot 0: a → b → c → d → e (rewards 1, 2, 4, 8; the last one terminal).
    for start, nxt, r, done in ((a, b, 1, 0), (b, c, 2, 0), (c, d, 4, 0), (d, e, 8, 1)):
        buf.add_transitions(start, one, [1, 0], [r, 0], [done, 0], nxt)
    # Slot 1: one 2-snapshot window a → c (reward 3); its next one is still open.
    buf.add_transitions(a, two, [0, 2], [0, 3], [0, 0], c)
    draws = _draws(buf)
    assert draws[(a, 0)] == (1 + GAMMA * 2 + GAMMA**2 * 4, 0.0, d, GAMMA**3)
    assert draws[(b, 0)] == (2 + GAMMA * 4 + GAMMA**2 * 8, 1.0, e, GAMMA**3)
    assert draws[(c, 0)][:2] == (4 + GAMMA * 8, 1.0)  # cut at the outcome
    assert draws[(d, 0)][:2] == (8, 1.0)
    assert draws[(a, 1)] == (3, 0.0, c, GAMMA)  # bootstraps where its chain stops
    assert len(draws) == 5


def test_one_step_samples__carry_no_discounts_and_the_stored_transition() -> None:
    env = FakeRampEnv()
    obs, _ = env.reset(seed=0)
    buf = replay_buffer(8, env.observation_space, "L", True, 0.0)
    a, b, c = (buf.add_observation(_marked(obs, k)) for k in range(3))
    buf.add_transitions(a, np.array([True, False]), [1, 0], [1, 0], [0, 0], b)
    buf.add_transitions(b, np.array([True, False]), [1, 0], [2, 0], [0, 0], c)
    draws = _draws(buf)
    assert draws[(a, 0)] == (1.0, 0.0, b, None)
    assert draws[(b, 0)] == (2.0, 0.0, c, None)


def test_n_step_samples__stop_at_a_time_limit_and_never_cross_episodes() -> None:
    # The real loop: a chain ends at the episode's final observation (no
    # transition starts there), and the next episode's snapshots are not
    # reached from the last one.
    env = FakeRampEnv(episode_steps=12)
    kwargs = fast_pah_kwargs()
    kwargs["lane"].update(n_steps=4, gamma=GAMMA, learning_starts=10**6)
    kwargs["follow"]["learning_starts"] = 10**6
    model = ha.make_algorithm("PAH-DNN", env, seed=0, **kwargs)
    model.learn(120, progress_bar=False)
    buf = model.lane_buffer
    flat = buf._valid_indices()
    idx, slots = np.divmod(flat, buf.n_cavs)
    rewards, dones, nxt, discounts = buf._returns(idx, slots)
    for k, (i, s) in enumerate(zip(idx, slots, strict=True)):  # the chains by hand
        total, discount, j = 0.0, 1.0, i
        for _ in range(4):
            total += discount * buf.rewards[j, s]
            discount *= GAMMA
            done, j = buf.dones[j, s], buf.next_index[j, s]
            if done or not buf.valid[j, s]:
                break
        assert rewards[k] == pytest.approx(total, rel=1e-6)
        assert (dones[k], nxt[k], discounts[k]) == (done, j, pytest.approx(discount))
    assert (discounts < GAMMA**2).any() and (discounts == GAMMA).any()


@pytest.mark.parametrize("name", ["PAH-DNN", "D3QN"])
def test_learners__train_on_n_step_returns(name: str) -> None:
    if name == "D3QN":
        dqn = {"n_steps": 3, "learning_starts": 20, "train_freq": 10}
        kwargs = {"features_extractor_kwargs": SMALL_NETS, "dqn": dqn}
    else:
        kwargs = fast_pah_kwargs()
        kwargs["lane"]["n_steps"] = 3
    model = ha.make_algorithm(name, FakeRampEnv(), seed=0, **kwargs)
    buffer = model.buffer if name == "D3QN" else model.lane_buffer
    agent = model.agent if name == "D3QN" else model.lane_agent
    q_net = agent.q_net
    assert (buffer.n_steps, buffer.gamma) == (3, agent.gamma)
    before = [p.clone() for p in q_net.parameters()]
    model.learn(200, progress_bar=False)
    moved = [
        not torch.equal(p, q) for p, q in zip(before, q_net.parameters(), strict=True)
    ]
    assert any(moved)
    assert buffer.sample(8, np.random.default_rng(0)).discounts is not None


def test_double_dqn_target__takes_per_sample_discounts() -> None:
    online = torch.tensor([[1.0, 3.0], [5.0, 0.0]])
    target = torch.tensor([[10.0, 20.0], [8.0, 9.0]])
    y = double_dqn_target(
        torch.tensor([1.0, 1.0]),
        torch.tensor([0.0, 0.0]),
        online,
        target,
        torch.tensor([0.5, 0.25]),
    )
    torch.testing.assert_close(y, torch.tensor([11.0, 3.0]))


def test_bad_n_steps__raise() -> None:
    with pytest.raises(ValueError, match="n_steps must be >= 1"):
        DQNHyperparams(n_steps=0)
    env = FakeRampEnv()
    with pytest.raises(ValueError, match="n_steps"):
        replay_buffer(8, env.observation_space, "L", True, 0.0, n_steps=0)
    with pytest.raises(ValueError, match="gamma"):
        replay_buffer(8, env.observation_space, "L", True, 0.0, n_steps=2, gamma=1.5)


def test_settings_recorded_before_n_steps__match_one_step_runs(tmp_path) -> None:
    from hierarchical_agents.benchmark.cell import (
        CellSpec,
        settings_conflict,
        write_settings,
    )
    from hierarchical_agents.benchmark.storage import read_json, write_json

    spec = CellSpec("PAH-DNN", 0, str(tmp_path), 3, 1, 1)
    write_settings(spec)
    path = spec.folder / "settings.json"
    record = read_json(path)
    del record["settings"]["overrides"]["lane"]["n_steps"]  # a folder of 0.3
    write_json(path, record)
    (spec.folder / "checkpoint.zip").write_bytes(b"")  # something to resume
    assert settings_conflict(spec) is None
    n_step = dataclasses.replace(spec, overrides={"lane": {"n_steps": 3}})
    assert "'n_steps': 3" in settings_conflict(n_step)
