"""Prioritised replay in the learners: opt-in, trained on, saved and resumed."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SMALL_NETS, fast_pah_kwargs
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents.buffers import PrioritizedGraphReplayBuffer


def _prioritised_pah() -> ha.PAH:
    kwargs = fast_pah_kwargs()
    kwargs["lane"]["priority_exponent"] = 0.6
    kwargs["follow"]["priority_exponent"] = 0.6
    return ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)


def _updated(buffer: PrioritizedGraphReplayBuffer) -> bool:
    """Whether some stored transition's priority moved off its initial value."""
    flat = buffer._valid_indices()
    return bool(np.any(buffer.priorities.get(flat) != buffer.max_priority))


def test_pah__trains_on_prioritised_buffers_and_resumes_them(tmp_path) -> None:
    model = _prioritised_pah()
    model.learn(300, progress_bar=False)
    for buffer in (model.lane_buffer, model.follow_buffer):
        assert isinstance(buffer, PrioritizedGraphReplayBuffer)
        assert _updated(buffer)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "replay.pkl")
    resumed = ha.PAH.load(tmp_path / "model", env=FakeRampEnv())
    resumed.load_replay_buffer(tmp_path / "replay.pkl")
    assert resumed.lane_params.priority_exponent == 0.6
    for old, new in ((model.lane_buffer, resumed.lane_buffer),
                     (model.follow_buffer, resumed.follow_buffer)):  # fmt: skip
        np.testing.assert_array_equal(new.priorities.tree, old.priorities.tree)
    resumed.learn(60, progress_bar=False, reset_num_timesteps=False)
    assert resumed.num_timesteps == 360


def test_pah__refuses_replay_saved_under_other_settings(tmp_path) -> None:
    prioritised = _prioritised_pah()
    prioritised.learn(60, progress_bar=False)
    prioritised.save_replay_buffer(tmp_path / "prioritised.pkl")
    uniform = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    with pytest.raises(ValueError, match="PrioritizedGraphReplayBuffer"):
        uniform.load_replay_buffer(tmp_path / "prioritised.pkl")
    uniform.save_replay_buffer(tmp_path / "uniform.pkl")
    kwargs = fast_pah_kwargs()
    kwargs["lane"]["buffer_size"] = 1234
    larger = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)
    with pytest.raises(ValueError, match="'buffer_size': 1234"):
        larger.load_replay_buffer(tmp_path / "uniform.pkl")
    d3qn = ha.make_algorithm(
        "D3QN", FakeRampEnv(), seed=0, features_extractor_kwargs=SMALL_NETS
    )
    with pytest.raises(ValueError, match="holds replay buffers"):
        d3qn.load_replay_buffer(tmp_path / "uniform.pkl")


def test_pah__uniform_replay_stays_the_default() -> None:
    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    for buffer in (model.lane_buffer, model.follow_buffer):
        assert type(buffer) is ha.buffers.GraphReplayBuffer


def test_d3qn__trains_on_a_prioritised_buffer() -> None:
    model = ha.make_algorithm(
        "D3QN",
        FakeRampEnv(),
        seed=0,
        features_extractor_kwargs=SMALL_NETS,
        dqn={"priority_exponent": 0.5, "learning_starts": 20, "train_freq": 10},
    )
    model.learn(200, progress_bar=False)
    assert isinstance(model.buffer, PrioritizedGraphReplayBuffer)
    assert _updated(model.buffer)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("priority_exponent", -0.1, "priority_exponent must be >= 0"),
        (
            "priority_weight_initial",
            1.5,
            r"priority_weight_initial must be in \[0, 1\]",
        ),
    ],
)
def test_hyperparams__bad_priority_settings_raise(field, value, match) -> None:
    for cls in (ha.DQNHyperparams, ha.DDPGHyperparams):
        with pytest.raises(ValueError, match=match):
            cls(**{field: value})
