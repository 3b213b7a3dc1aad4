"""``action_masking``: L (and the flat D3QN) choose and bootstrap among the lane
commands the env can run (``info["lane_action_mask"]``)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import FAST_FOLLOW, FAST_LANE, SMALL_NETS
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents import GDDQN, MLPExtractor
from hierarchical_agents.adapter import checked_lane_action_mask
from hierarchical_agents.benchmark.replay_checkpoint import ReplayCheckpoint
from hierarchical_agents.buffers import replay_buffer
from hierarchical_agents.gddqn import double_dqn_target

SHORT_TRAFFIC: dict[str, Any] = {"episode_seconds": 40.0, "cav_spawn_window": 10.0}


def test_double_dqn_target__maximises_over_the_allowed_actions_only() -> None:
    online = torch.tensor([[1.0, 3.0, 2.0], [5.0, 0.0, 1.0]])
    target = torch.tensor([[10.0, 20.0, 30.0], [7.0, 8.0, 9.0]])
    mask = torch.tensor([[True, False, True], [False, True, True]])
    y = double_dqn_target(
        torch.tensor([1.0, 1.0]), torch.zeros(2), online, target, 0.5, mask
    )
    # row 0: action 1 is masked → online's best allowed is 2 → 30;
    # row 1: action 0 is masked → 2 (online 1.0 > 0.0) → 9.
    torch.testing.assert_close(y, torch.tensor([16.0, 5.5]))


def _small_lane_agent() -> tuple[FakeRampEnv, GDDQN]:
    env = FakeRampEnv(n_cavs=3)
    agent = GDDQN(
        env.observation_space,
        3,
        MLPExtractor,
        {**SMALL_NETS, "dimension": "L"},
        [16],
        1e-3,
        0.9,
        0.01,
    )
    return env, agent


def test_gddqn_act__never_chooses_a_masked_action() -> None:
    env, agent = _small_lane_agent()
    q = np.array([[3.0, 2.0, 1.0]] * env.m, dtype=np.float32)
    agent.q_values = lambda obs: q  # type: ignore[method-assign]
    mask = np.ones((env.m, 3), dtype=bool)
    mask[0] = (False, True, True)  # the best action masked: the next best
    mask[1] = (False, True, False)  # keep only
    rng = np.random.default_rng(0)
    greedy = agent.act({}, 0.0, rng, mask)
    assert greedy[0] == 1 and greedy[1] == 1 and (greedy[2:] == 0).all()
    draws = np.stack([agent.act({}, 1.0, rng, mask) for _ in range(600)])
    assert set(draws[:, 0]) == {1, 2} and set(draws[:, 1]) == {1}
    assert set(draws[:, 2]) == {0, 1, 2}
    assert 0.4 < np.mean(draws[:, 0] == 2) < 0.6  # uniform over the allowed


def test_gddqn_act__with_substitutes_draws_over_all_and_runs_the_substitute() -> None:
    """``masked_exploration="all"``: a masked draw becomes "keep" (index 1)."""
    env, agent = _small_lane_agent()
    agent.q_values = lambda obs: np.zeros((env.m, 3), np.float32)  # type: ignore[method-assign]
    mask = np.ones((env.m, 3), dtype=bool)
    mask[0] = (False, True, True)
    mask[1] = (False, True, False)
    keep = np.ones(3, dtype=np.int64)
    rng = np.random.default_rng(0)
    draws = np.stack([agent.act({}, 1.0, rng, mask, keep) for _ in range(900)])
    assert set(draws[:, 0]) == {1, 2} and set(draws[:, 1]) == {1}
    assert set(draws[:, 2]) == {0, 1, 2}
    assert 0.28 < np.mean(draws[:, 0] == 2) < 0.39  # a third, as unmasked
    with pytest.raises(ValueError, match="action_mask"):
        agent.act({}, 1.0, rng, None, keep)


def test_mask_scope_keep_only__keeps_only_the_rows_that_allow_keep_alone() -> None:
    road = np.array(
        [[True, True, False], [False, True, False], [True, True, True]], dtype=bool
    )
    np.testing.assert_array_equal(checked_lane_action_mask(road, 3, "road"), road)
    scoped = checked_lane_action_mask(road, 3, "keep_only")
    np.testing.assert_array_equal(scoped, [[1, 1, 1], [0, 1, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="mask scope 'lane'"):
        checked_lane_action_mask(road, 3, "lane")


def test_buffer__keeps_each_snapshots_mask_and_returns_the_next_ones() -> None:
    env = FakeRampEnv()
    obs, _ = env.reset(seed=0)
    m = env.m
    buf = replay_buffer(10, env.observation_space, "L", True, 0.6, n_steps=1)
    with pytest.raises(ValueError, match="given"):
        buf.add_observation(obs, np.ones((m, 3), bool))
    buf = replay_buffer(10, env.observation_space, "L", True, 0.6, action_mask_width=3)
    with pytest.raises(ValueError, match="missing"):
        buf.add_observation(obs)
    with pytest.raises(ValueError, match="shape"):
        buf.add_observation(obs, np.ones((m, 4), bool))
    first, second = np.ones((m, 3), bool), np.zeros((m, 3), bool)
    second[:, 1] = True
    second[0, 2] = True
    a = buf.add_observation(obs, first)
    b = buf.add_observation(obs, second)
    slots = np.zeros(m, bool)
    slots[0] = True
    buf.add_transitions(a, slots, np.ones(m, np.int64), np.ones(m), np.zeros(m), b)
    batch = buf.sample(4, np.random.default_rng(0))
    expected = torch.tensor([[False, True, True]] * 4)
    torch.testing.assert_close(batch.next_action_masks, expected)
    assert buf.layout()["action_mask_width"] == 3


class _IgnoredCommands(gym.Wrapper):
    """Counts the lane commands the env read but did not run."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.read = self.ignored = 0
        self._deciding = np.zeros(0, dtype=bool)

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        obs, info = self.env.reset(**kwargs)
        self._deciding = info["lane_decision"]
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.read += int(self._deciding.sum())
        self.ignored += int(info["lane_command_ignored"].sum())
        self._deciding = info["lane_decision"]
        return obs, reward, terminated, truncated, info


def _algorithm(
    name: str, masking: bool, exploration: str = "allowed", scope: str = "road"
) -> tuple[ha.CAVAlgorithm, _IgnoredCommands]:
    config = {**ha.algorithm_env_config(name), **SHORT_TRAFFIC}
    env = _IgnoredCommands(gym.make("MixedAutonomyRamp-v0", config=config))
    lane = {**FAST_LANE, "exploration_initial": 0.5, "action_masking": masking}
    if masking:
        lane.update(masked_exploration=exploration, mask_scope=scope)
    kwargs: dict[str, Any] = {"features_extractor_kwargs": dict(SMALL_NETS)}
    if name == "D3QN":
        kwargs["dqn"] = lane
    else:
        kwargs.update(lane=lane, follow=dict(FAST_FOLLOW))
    return ha.make_algorithm(name, env, seed=0, **kwargs), env


@pytest.mark.parametrize("name", ["PAH-MLGAT", "D3QN"])
def test_action_masking__no_read_command_is_ignored(name: str) -> None:
    """With masking the learner only commands what the road allows, whichever
    way it explores; without it, ε-greedy commands often cannot run (e.g.
    right of lane 0)."""
    counts = {}
    for masking, exploration in ((False, ""), (True, "allowed"), (True, "all")):
        model, env = _algorithm(name, masking, exploration)
        model.learn(total_timesteps=300)
        counts[exploration] = (env.read, env.ignored)
    assert counts[""][0] > 30 and counts[""][1] > 5
    for exploration in ("allowed", "all"):
        assert counts[exploration][0] > 30 and counts[exploration][1] == 0


def test_d3qn__masked_exploration_all_keeps_the_drawn_acceleration() -> None:
    model, _ = _algorithm("D3QN", True, "all")
    k = len(model.accelerations)
    joint = np.arange(model.n_actions)
    lane, accel = np.divmod(model._substitutes[joint], k)
    assert (lane == 1).all() and (accel == joint % k).all()


@pytest.mark.parametrize("name", ["PAH-MLGAT", "D3QN"])
def test_action_masking__predict_needs_the_mask(name: str, tmp_path) -> None:
    model, env = _algorithm(name, True)
    model.learn(total_timesteps=30)
    model.save(tmp_path / "model")
    loaded = type(model).load(tmp_path / "model", env=env)
    obs, info = env.reset(seed=1)
    for m in (model, loaded):
        with pytest.raises(ValueError, match="action_masking"):
            m.predict(obs, lane_decision=info["lane_decision"])
        mask = np.zeros_like(info["lane_action_mask"])
        mask[:, 1] = True  # keep only
        action, _ = m.predict(
            obs, lane_decision=info["lane_decision"], action_masks=mask
        )
        assert (action["lane"] == 1).all()
    with pytest.raises(ValueError, match="keep"):
        model.predict(obs, lane_decision=info["lane_decision"], action_masks=~mask)


def test_action_masking__masks_survive_replay_checkpoints(tmp_path) -> None:
    model, _ = _algorithm("PAH-MLGAT", True)
    checkpoint = ReplayCheckpoint(tmp_path)
    model.learn(total_timesteps=120)
    checkpoint.save(model.replay_buffer)
    model.learn(total_timesteps=80, reset_num_timesteps=False)
    checkpoint.save(model.replay_buffer)  # the second, incremental chunk
    live, loaded = model.lane_buffer, ReplayCheckpoint(tmp_path).load()["lane"]
    assert loaded.action_mask_width == 3
    assert not live.action_mask[: live.pos].all()  # some commands were masked
    for name in ("action_mask", "actions", "next_index"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(live, name))


@pytest.mark.parametrize("name", ["PAH-MLGAT", "D3QN"])
def test_mask_scope_keep_only__reaches_the_stored_masks(name: str) -> None:
    """Stored rows allow either every command or "keep" alone, and both kinds
    occur in default traffic (changes under way, the acceleration lane)."""
    model, _ = _algorithm(name, True, scope="keep_only")
    model.learn(total_timesteps=300)
    buffer = model.lane_buffer if name == "PAH-MLGAT" else model.buffer
    rows = buffer.action_mask[: buffer.pos].reshape(-1, buffer.action_mask_width)
    allowed = rows.sum(axis=1)
    k = buffer.action_mask_width // 3  # D3QN: K accelerations per lane command
    assert set(allowed) == {k, 3 * k}
