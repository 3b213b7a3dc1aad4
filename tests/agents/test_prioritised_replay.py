"""Prioritised replay in the learners: the L default, trained on, saved and resumed."""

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
    kwargs = fast_pah_kwargs()
    kwargs["lane"]["n_steps"] = 3
    n_step = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)
    with pytest.raises(ValueError, match="'n_steps': 3"):
        n_step.load_replay_buffer(tmp_path / "uniform.pkl")
    d3qn = ha.make_algorithm(
        "D3QN", FakeRampEnv(), seed=0, features_extractor_kwargs=SMALL_NETS
    )
    with pytest.raises(ValueError, match="holds replay buffers"):
        d3qn.load_replay_buffer(tmp_path / "uniform.pkl")


def test_pah__l_replay_is_prioritised_by_default_and_uniform_one_value_away() -> None:
    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    assert type(model.lane_buffer) is PrioritizedGraphReplayBuffer
    assert type(model.follow_buffer) is ha.buffers.GraphReplayBuffer
    kwargs = fast_pah_kwargs()
    kwargs["lane"]["priority_exponent"] = 0.0  # the paper's uniform replay
    paper = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **kwargs)
    assert type(paper.lane_buffer) is ha.buffers.GraphReplayBuffer
    d3qn = ha.make_algorithm(
        "D3QN", FakeRampEnv(), seed=0, features_extractor_kwargs=SMALL_NETS
    )
    assert type(d3qn.buffer) is PrioritizedGraphReplayBuffer


@pytest.mark.parametrize("after_exploration", [False, True])
def test_d3qn__trains_on_a_prioritised_buffer(after_exploration: bool) -> None:
    dqn = {"priority_exponent": 0.5, "learning_starts": 20, "train_freq": 10}
    dqn.update(priority_after_exploration=after_exploration, exploration_steps=100)
    model = ha.make_algorithm(
        "D3QN", FakeRampEnv(), seed=0, features_extractor_kwargs=SMALL_NETS, dqn=dqn
    )
    model.learn(200, progress_bar=False)
    assert isinstance(model.buffer, PrioritizedGraphReplayBuffer)
    assert _updated(model.buffer)


def test_pah__priority_after_exploration_draws_uniformly_until_the_schedules_end(
    monkeypatch,
) -> None:
    kwargs = fast_pah_kwargs()
    for group in ("lane", "follow"):
        kwargs[group].update(priority_exponent=0.6, priority_after_exploration=True)
    # Short schedules, so that 400 env steps draw on both sides of their ends:
    # L from L step 20 (env step 100) past 40, F from env step 100 past 200.
    kwargs["lane"]["exploration_steps"] = 40
    kwargs["follow"]["noise_steps"] = 200
    model = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)
    draws: list[tuple[str, int, bool]] = []
    for name in ("lane_buffer", "follow_buffer"):
        buffer = getattr(model, name)
        sample = buffer.sample

        def recorded(*args, _name=name, _sample=sample, **kw):
            step = model.lane_steps if _name == "lane_buffer" else model.num_timesteps
            draws.append((_name, step, kw["uniform"]))
            return _sample(*args, **kw)

        monkeypatch.setattr(buffer, "sample", recorded)
    model.learn(400, progress_bar=False)
    ends = {
        "lane_buffer": model.lane_params.exploration_steps,
        "follow_buffer": model.follow_params.noise_steps,
    }
    for name, end in ends.items():
        steps = [(t, uniform) for n, t, uniform in draws if n == name]
        assert any(t < end for t, _ in steps) and any(t >= end for t, _ in steps)
        assert all(uniform == (t < end) for t, uniform in steps)
        assert _updated(getattr(model, name))  # priorities tracked throughout


def test_pah__priority_after_exploration_trains_as_uniform_replay_until_then() -> None:
    params = []
    for after in (False, True):
        kwargs = fast_pah_kwargs()
        for group in ("lane", "follow"):
            kwargs[group].update(
                priority_exponent=0.6 if after else 0.0,
                priority_after_exploration=after,
            )
        model = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)
        model.learn(200, progress_bar=False)  # before either schedule ends
        assert model.lane_steps < model.lane_params.exploration_steps
        params.append(
            {
                **{f"L.{k}": v for k, v in model.lane_agent.q_net.state_dict().items()},
                **{
                    f"F.{k}": v
                    for k, v in model.follow_agent.critic.state_dict().items()
                },
            }
        )
    for key, value in params[0].items():
        np.testing.assert_array_equal(value.numpy(), params[1][key].numpy())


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


def test_hyperparams__priority_after_exploration_needs_an_exponent() -> None:
    for cls in (ha.DQNHyperparams, ha.DDPGHyperparams):
        with pytest.raises(ValueError, match="needs priority_exponent > 0"):
            cls(priority_exponent=0.0, priority_after_exploration=True)
        assert cls(priority_exponent=0.6, priority_after_exploration=True)
