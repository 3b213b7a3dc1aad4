"""API conformance, determinism and action validation of both env views."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import mixed_autonomy_env
from mixed_autonomy_env import MixedAutonomyRampEnv, parallel_env

SHORT = {"episode_seconds": 40.0, "cav_spawn_window": 10.0}


def test_gymnasium_make__registered_on_import_and_idempotent():
    import importlib

    importlib.reload(mixed_autonomy_env)  # registering twice must not fail
    env = gymnasium.make("MixedAutonomyRamp-v0", config={"graph": "basic"})
    assert isinstance(env.unwrapped, MixedAutonomyRampEnv)
    assert env.unwrapped.cfg.graph == "basic"
    env.close()


def test_check_env__passes():
    # check_env steps the env with sampled actions and compares two resets with
    # the same seed. The one warning kept: the accel Box is [-5, 3] m/s^2, not
    # [-1, 1], because the action is fixed in physical units.
    env = MixedAutonomyRampEnv(config=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(env, skip_render_check=True)


def test_parallel_api_test__passes_with_agents_joining_and_leaving():
    env = parallel_env(config={**SHORT, "episode_seconds": 60.0})
    parallel_api_test(env, num_cycles=700)


def test_parallel_env__agents_join_leave_and_are_never_revived():
    env = parallel_env(config=SHORT)
    obs, infos = env.reset(seed=3)
    assert env.agents, "reset must return with a CAV on the road"
    seen, finished = set(env.agents), set()
    rng = np.random.default_rng(0)
    while env.agents:
        actions = {
            a: {"lane": int(rng.integers(3)), "accel": np.array([1.0])}
            for a in env.agents
        }
        obs, rew, term, trunc, infos = env.step(actions)
        assert set(obs) == set(rew) == set(term) == set(infos)
        for a in env.agents:
            assert a not in finished
        finished |= {a for a in term if term[a] or trunc[a]}
        seen |= set(env.agents)
        for a in obs:
            assert obs[a]["ego"] == env.possible_agents.index(a)
    assert seen == set(env.possible_agents)
    assert finished == set(env.possible_agents)
    last = next(iter(infos.values()))
    assert set(last["metrics"]) >= {
        "success_rate",
        "n_braking",
        "travel_time",
        "energy",
        "reward_L",
        "reward_F",
    }


def _roll(env, seed: int, steps: int):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [(obs, info)]
    for _ in range(steps):
        action = {
            "lane": rng.integers(0, 3, env.cfg.n_cavs),
            "accel": rng.uniform(-3, 2, env.cfg.n_cavs).astype(np.float32),
        }
        obs, r, term, trunc, info = env.step(action)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            break
    return out


def _assert_equal(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_equal(a[k], b[k])
    elif isinstance(a, tuple | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_equal(x, y)
    else:
        np.testing.assert_array_equal(a, b)


def test_gym_env__same_seed_same_actions_give_identical_300_steps():
    a = _roll(MixedAutonomyRampEnv(), 11, 300)
    b = _roll(MixedAutonomyRampEnv(), 11, 300)
    _assert_equal(a, b)


def test_parallel_env__same_seed_same_actions_give_identical_300_steps():
    def roll():
        env = parallel_env()
        obs, infos = env.reset(seed=5)
        rng = np.random.default_rng(1)
        out = [(obs, infos)]
        for _ in range(300):
            if not env.agents:
                break
            actions = {
                a: {"lane": int(rng.integers(3)), "accel": rng.uniform(-2, 2, 1)}
                for a in env.agents
            }
            out.append(env.step(actions))
        return out

    _assert_equal(roll(), roll())


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ({"lane": np.ones(5), "accel": np.full(5, np.nan)}, "finite"),
        ({"lane": np.ones(5), "accel": np.full(5, np.inf)}, "finite"),
        ({"lane": np.full(5, 3), "accel": np.zeros(5)}, "lane"),
        ({"lane": np.full(5, -1), "accel": np.zeros(5)}, "lane"),
        ({"lane": np.ones(4), "accel": np.zeros(5)}, "shape"),
        ({"lane": np.ones(5)}, "keys"),
        ([1, 0.0], "keys"),
    ],
)
def test_gym_env__bad_action_raises_value_error(action, message):
    env = MixedAutonomyRampEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ({"lane": 1, "accel": np.array([np.nan])}, "finite"),
        ({"lane": 5, "accel": np.array([0.0])}, "lane"),
        ({"lane": 1, "accel": np.zeros(2)}, "shape"),
        ({"accel": np.zeros(1)}, "keys"),
    ],
)
def test_parallel_env__bad_action_raises_value_error(action, message):
    env = parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step({"cav_0": action})


def test_parallel_env__actions_must_cover_the_live_agents():
    env = parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        env.step({})
    with pytest.raises(ValueError, match="not live"):
        env.step(
            {
                "cav_0": {"lane": 1, "accel": np.zeros(1)},
                "cav_4": {"lane": 1, "accel": np.zeros(1)},
            }
        )


def test_bad_config__raises_naming_the_key():
    with pytest.raises(ValueError, match="n_cavs"):
        parallel_env(config={"n_cavs": 0})
    with pytest.raises(ValueError, match="valid keys"):
        gymnasium.make("MixedAutonomyRamp-v0", config={"speedlimit": 3})
    with pytest.raises(ValueError, match="render_mode"):
        MixedAutonomyRampEnv(render_mode="video")


def test_lane_commands__read_only_every_delta_steps_from_appearance():
    env = MixedAutonomyRampEnv(config={"hv_flows": (0, 0, 0), "n_cavs": 1})
    obs, info = env.reset(seed=0)
    decisions = [bool(info["lane_decision"][0])]
    for _ in range(19):
        obs, r, term, trunc, info = env.step({"lane": [1], "accel": [0.0]})
        decisions.append(bool(info["lane_decision"][0]))
    assert decisions == [i % 5 == 0 for i in range(20)]


def test_lane_command_off_decision_step__is_not_executed():
    env = MixedAutonomyRampEnv(config={"hv_flows": (0, 0, 0), "n_cavs": 1})
    env.reset(seed=0)
    env.simulator.state.x[0] = 100.0  # beside lane 0, merging allowed
    env.step({"lane": [1], "accel": [0.0]})  # decision step: keep
    _, _, _, _, info = env.step({"lane": [0], "accel": [0.0]})  # not read
    assert not env.simulator.state.changing[0]
    assert not info["lane_command_ignored"][0]


def test_lane_action_mask__tells_which_read_commands_run():
    """In default traffic with random commands: a command read on a decision
    step is ignored exactly where the mask returned before it said False."""
    env = MixedAutonomyRampEnv(config=SHORT)
    _, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    read = ignored_where_masked = 0
    for _ in range(300):
        lane = rng.integers(0, 3, size=5)
        mask, deciding = info["lane_action_mask"], info["lane_decision"]
        assert mask.shape == (5, 3) and mask[:, 1].all()
        _, _, term, trunc, info = env.step({"lane": lane, "accel": np.zeros(5)})
        allowed = mask[np.arange(5), lane]
        assert (info["lane_command_ignored"] == (deciding & ~allowed)).all()
        read += int(deciding.sum())
        ignored_where_masked += int((deciding & ~allowed).sum())
        if term or trunc:
            break
    assert read > 50 and ignored_where_masked > 10  # both cases occurred
    penv = parallel_env(config=SHORT)
    _, infos = penv.reset(seed=3)
    assert infos["cav_0"]["lane_action_mask"].shape == (3,)


def test_trajectories__recorded_when_asked():
    env = MixedAutonomyRampEnv(config={"record_trajectories": True, **SHORT})
    env.reset(seed=0)
    for _ in range(10):
        env.step({"lane": np.ones(5, int), "accel": np.zeros(5)})
    traj = env.trajectories()
    assert set(traj) >= {"t", "x", "lane", "v", "uid", "is_cav"}
    assert traj["t"].max() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="record_trajectories"):
        MixedAutonomyRampEnv().trajectories()


def test_time_limit__timed_out_cavs_stay_in_the_final_observation():
    # A learner bootstraps a truncated transition from the final observation,
    # so a CAV still driving at the time limit must still be in it.
    env = MixedAutonomyRampEnv(config={"episode_seconds": 8.0, "cav_spawn_window": 4.0})
    env.reset(seed=0)
    m = env.cfg.n_cavs
    keep = {"lane": np.ones(m, dtype=np.int64), "accel": np.zeros(m)}
    while True:
        obs, _, terminated, truncated, info = env.step(keep)
        if terminated or truncated:
            break
    assert truncated
    timed_out = np.array(info["outcome"]) == "timeout"
    assert timed_out.any()
    assert obs["node_mask"][:m][timed_out].all()
    assert obs["cav_mask"][timed_out].all()
    assert (obs["nodes_F"][:m][timed_out] != 0.0).any(axis=1).all()
    assert info["done_slots"][timed_out].all()
