"""Pickle after render, NumPy config values, and seed validation in both views."""

import copy
import pickle

import gymnasium
import numpy as np
import pytest

import mixed_autonomy_env
from mixed_autonomy_env import RampConfig, make_config

SHORT = {"n_cavs": 2, "episode_seconds": 3.0, "cav_spawn_window": 1.0}


def _views(render_mode=None):
    return [
        gymnasium.make(
            mixed_autonomy_env.ENV_ID, config=SHORT, render_mode=render_mode
        ),
        mixed_autonomy_env.parallel_env(config=SHORT, render_mode=render_mode),
    ]


@pytest.mark.parametrize(
    "copier", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))]
)
def test_copy_after_render_round_trips(copier):
    for env in _views("rgb_array"):
        env.reset(seed=3)
        frame = env.render()
        clone = copier(env)
        assert clone.unwrapped._renderer is None  # dropped, rebuilt on demand
        np.testing.assert_array_equal(clone.render(), frame)
        assert env.render() is not None  # the original keeps drawing
        # The copy carries the episode on exactly as the original does.
        if isinstance(env, gymnasium.Env):
            action = {"lane": np.ones(2, dtype=np.int64), "accel": np.zeros(2)}
            a, b = env.step(action), clone.step(action)
            np.testing.assert_array_equal(a[0]["nodes_F"], b[0]["nodes_F"])
            assert a[1] == b[1]
        else:
            actions = {
                agent: {"lane": 1, "accel": np.zeros(1, dtype=np.float32)}
                for agent in env.agents
            }
            a, b = env.step(actions), clone.step(actions)
            assert a[1] == b[1]
        env.close()
        clone.close()


def test_numpy_scalar_config_values_are_accepted():
    cfg = make_config(
        {
            "n_cavs": np.int64(3),
            "max_vehicles": np.int32(40),
            "dt": np.float64(0.1),
            "cav_spawn_window": np.float32(20.0),
            "lane_decision_interval": np.uint8(5),
            "hv_flows": np.array([300.0, 600.0, 600.0]),
            "hv_lane_speeds": (np.float64(12), 18, np.int64(22)),
            "route_features": np.bool_(True),
            "graph_params": {"lc_distance": np.float32(40.0)},
            "reward": {
                "exit_bonus": np.int64(30),
                "lane_speed_ranges": np.array([[10, 20], [15, 27], [20, 35]]),
            },
        }
    )
    assert cfg.n_cavs == 3 and type(cfg.n_cavs) is int
    assert type(cfg.max_vehicles) is int and type(cfg.lane_decision_interval) is int
    assert type(cfg.dt) is float and type(cfg.cav_spawn_window) is float
    assert cfg.hv_flows == (300.0, 600.0, 600.0)
    assert all(type(v) is float for v in cfg.hv_flows)
    assert cfg.route_features is True
    assert cfg.graph_params.lc_distance == 40.0
    assert cfg.reward.exit_bonus == 30.0
    assert cfg.reward.lane_speed_ranges[2] == (20.0, 35.0)
    assert cfg == RampConfig(
        n_cavs=3,
        max_vehicles=40,
        cav_spawn_window=20.0,
        hv_flows=(300.0, 600.0, 600.0),
        route_features=True,
        graph_params=cfg.graph_params,
        reward=cfg.reward,
        dt=cfg.dt,
    )
    env = gymnasium.make(mixed_autonomy_env.ENV_ID, config={"n_cavs": np.int64(3)})
    assert env.action_space["accel"].shape == (3,)
    penv = mixed_autonomy_env.parallel_env(config={"n_cavs": np.int16(3)})
    assert penv.possible_agents == ["cav_0", "cav_1", "cav_2"]


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("n_cavs", np.float64(3.0)),  # a float is no integer, NumPy or not
        ("n_cavs", np.int64(0)),
        ("dt", np.float64(np.nan)),
        ("route_features", np.int64(1)),
        ("speed_limit", np.bool_(True)),
    ],
)
def test_numpy_values_get_the_python_checks(key, value):
    with pytest.raises(ValueError, match=key):
        make_config({key: value})


SEED_MESSAGE = r"the seed must be None or a non-negative integer"


@pytest.mark.parametrize("seed", [-1, -(2**40), 1.5, 2.0, np.float64(3), True, "7"])
def test_bad_seeds_are_rejected_the_same_way_in_both_views(seed):
    messages = []
    for env in _views():
        with pytest.raises(ValueError, match=SEED_MESSAGE) as err:
            env.reset(seed=seed)
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert repr(seed) in messages[0]


def test_numpy_integer_seeds_equal_python_ones():
    for env in _views():
        a = env.reset(seed=np.int64(5))
        b = env.reset(seed=5)
        key = "nodes_L"
        first = a[0] if isinstance(env, gymnasium.Env) else a[0]["cav_0"]
        second = b[0] if isinstance(env, gymnasium.Env) else b[0]["cav_0"]
        np.testing.assert_array_equal(first[key], second[key])


def test_parallel_env__is_freed_when_dropped():
    """Spaces are returned from attributes, not a class-level cache keyed by self."""
    import gc
    import weakref

    env = mixed_autonomy_env.parallel_env()
    assert env.observation_space("cav_0") is env.observation_space("cav_0")
    assert env.action_space("cav_1") is env.action_space("cav_1")
    ref = weakref.ref(env)
    del env
    gc.collect()
    assert ref() is None
