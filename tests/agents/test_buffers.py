from __future__ import annotations

import numpy as np
import pytest
from fake_ramp_env import FakeRampEnv

from hierarchical_agents.buffers import (
    GraphReplayBuffer,
    PrioritizedGraphReplayBuffer,
    StepWriter,
    replay_buffer,
)


def test_buffer__per_slot_next_snapshots_and_only_cav_rows() -> None:
    env = FakeRampEnv()
    buf = GraphReplayBuffer(8, env.observation_space, "L", discrete=True)
    obs, _ = env.reset(seed=0)
    a, b, c = (buf.add_observation(obs) for _ in range(3))
    buf.add_transitions(a, np.array([True, True]), [1, 2], [0.5, 1.5], [0, 1], [b, c])
    assert len(buf) == 2
    assert buf.adj.shape == (8, env.m, env.n)
    s = buf.sample(64, np.random.default_rng(0))
    assert s.observations["adj_L"].shape == (64, env.m, env.n)
    slot0 = s.slots == 0
    assert set(s.actions[slot0].tolist()) <= {1}
    assert set(s.rewards[~slot0].tolist()) <= {1.5}
    assert set(s.dones[~slot0].tolist()) <= {1.0}


def test_buffer__overwritten_snapshot_drops_its_transitions() -> None:
    env = FakeRampEnv()
    buf = GraphReplayBuffer(2, env.observation_space, "F", discrete=False)
    obs, _ = env.reset(seed=0)
    i = buf.add_observation(obs)
    buf.add_transitions(i, np.array([True, False]), [0.1, 0], [1, 0], [0, 0], i + 1)
    buf.add_observation(obs)
    assert len(buf) == 1
    buf.add_observation(obs)  # wraps over snapshot i
    assert len(buf) == 0
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4, np.random.default_rng(0))


def test_buffer__samples_see_every_write_since_the_last_sample() -> None:
    env = FakeRampEnv()
    buf = GraphReplayBuffer(3, env.observation_space, "F", discrete=False)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    i = buf.add_observation(obs)
    j = buf.add_observation(obs)
    buf.add_transitions(i, np.array([True, False]), [0.1, 0], [1, 0], [0, 0], j)
    assert set(buf.sample(32, rng).slots.tolist()) == {0}
    buf.add_transitions(i, np.array([False, True]), [0, 0.2], [0, 2], [0, 0], j)
    assert set(buf.sample(32, rng).slots.tolist()) == {0, 1}
    for _ in range(2):
        buf.add_observation(obs)  # the second wraps over snapshot i
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4, rng)


def test_step_writer__completes_a_step_with_the_next_snapshot() -> None:
    env = FakeRampEnv()
    buf = GraphReplayBuffer(8, env.observation_space, "F", discrete=False)
    writer = StepWriter(buf)
    obs, _ = env.reset(seed=0)
    i = writer.observe(obs)
    writer.step(i, np.array([True, False]), np.zeros(2), np.ones(2), np.zeros(2))
    assert len(buf) == 0
    j = writer.observe(obs)
    assert len(buf) == 1 and buf.next_index[i, 0] == j


def _prioritised(size: int = 8, alpha: float = 1.0) -> tuple:
    env = FakeRampEnv()
    buf = replay_buffer(size, env.observation_space, "L", True, alpha)
    obs, _ = env.reset(seed=0)
    return buf, obs


def test_replay_buffer__alpha_zero_is_the_uniform_buffer() -> None:
    env = FakeRampEnv()
    uniform = replay_buffer(8, env.observation_space, "L", True, 0.0)
    assert type(uniform) is GraphReplayBuffer
    with pytest.raises(ValueError, match="alpha"):
        replay_buffer(8, env.observation_space, "L", True, -0.5)


def test_prioritised_buffer__draws_follow_td_errors_and_weights_correct_them() -> None:
    buf, obs = _prioritised()
    assert isinstance(buf, PrioritizedGraphReplayBuffer)
    a, b = buf.add_observation(obs), buf.add_observation(obs)
    buf.add_transitions(a, np.array([True, True]), [0, 1], [0, 0], [0, 0], b)
    rng = np.random.default_rng(0)
    first = buf.sample(64, rng)
    np.testing.assert_array_equal(first.weights.numpy(), 1.0)  # all at max priority
    # Slot 1 gets a TD error 9× slot 0's: drawn ≈ 9× as often, weighted 1/9.
    buf.update_priorities(np.array([a * 2, a * 2 + 1]), np.array([1.0, 9.0]))
    s = buf.sample(1000, rng, beta=1.0)
    share = float((s.slots == 1).float().mean())
    assert share == pytest.approx(0.9, abs=0.03)
    w = s.weights.numpy()
    assert w.max() == 1.0
    np.testing.assert_allclose(w[s.slots.numpy() == 1], (9.001 / 1.001) ** -1.0)
    assert buf.max_priority == pytest.approx(9.001)
    with pytest.raises(ValueError, match="beta"):
        buf.sample(4, rng, beta=1.5)


def test_prioritised_buffer__overwritten_snapshots_are_never_drawn() -> None:
    buf, obs = _prioritised(size=2)
    i = buf.add_observation(obs)
    j = buf.add_observation(obs)
    buf.add_transitions(i, np.array([True, False]), [1, 0], [1, 0], [0, 0], j)
    buf.add_transitions(j, np.array([False, True]), [0, 2], [0, 2], [0, 0], i)
    drawn = buf.sample(16, np.random.default_rng(0))
    buf.add_observation(obs)  # wraps over snapshot i
    assert set(buf.sample(64, np.random.default_rng(1)).slots.tolist()) == {1}
    buf.update_priorities(drawn.indices, np.full(16, 5.0))  # stale draw of i
    assert buf.priorities.get(np.array([i * 2])) == 0.0
    buf.add_observation(obs)  # wraps over j: nothing left
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4, np.random.default_rng(0))


@pytest.mark.parametrize("alpha", [0.0, 0.6])
def test_buffer__capacity_does_not_change_draws_before_it_wraps(alpha: float) -> None:
    # A larger buffer draws the same transitions as a smaller one that has not
    # wrapped (the prioritised tree gains only empty leaves), so runs that
    # never fill their buffers do not depend on its size.
    env = FakeRampEnv()
    obs, _ = env.reset(seed=0)
    draws = []
    for size in (16, 1000):
        buf = replay_buffer(size, env.observation_space, "F", False, alpha)
        data = np.random.default_rng(7)
        rng = np.random.default_rng(3)
        for i in range(12):
            buf.add_observation(obs)
            if i:
                slots = data.random(2) < 0.8
                buf.add_transitions(
                    i - 1, slots, data.random(2), data.random(2), [0, 0], i
                )
        s = buf.sample(64, rng)
        if alpha:
            buf.update_priorities(s.indices, data.random(64) * 10)
        draws.append(buf.sample(64, rng))
    small, large = draws
    np.testing.assert_array_equal(small.slots, large.slots)
    np.testing.assert_array_equal(small.rewards, large.rewards)
    if alpha:
        np.testing.assert_array_equal(small.indices, large.indices)
        np.testing.assert_array_equal(small.weights, large.weights)


def test_prioritised_buffer__uniform_draws_match_the_uniform_buffer() -> None:
    # The uniform phase of ``priority_after_exploration``: the same draws as
    # the uniform buffer from the same generator, no weights, but the indices
    # to update the priorities with.
    env = FakeRampEnv()
    obs, _ = env.reset(seed=0)
    draws = []
    for alpha in (0.0, 0.6):
        buf = replay_buffer(16, env.observation_space, "L", True, alpha)
        data = np.random.default_rng(7)
        for i in range(12):
            buf.add_observation(obs)
            if i:
                slots = data.random(2) < 0.8
                buf.add_transitions(i - 1, slots, [1, 2], data.random(2), [0, 0], i)
        draws.append(buf.sample(64, np.random.default_rng(3), uniform=True))
        if alpha:
            before = buf.priorities.get(draws[-1].indices).copy()
            buf.update_priorities(draws[-1].indices, np.full(64, 4.0))
            assert np.all(before == 1.0)
            assert np.all(buf.priorities.get(draws[-1].indices) == (4.001) ** 0.6)
    plain, tracked = draws
    np.testing.assert_array_equal(plain.slots, tracked.slots)
    np.testing.assert_array_equal(plain.rewards, tracked.rewards)
    assert plain.weights is None and tracked.weights is None
    assert plain.indices is None and tracked.indices is not None
