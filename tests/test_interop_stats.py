"""Episode-statistics wrappers own info["episode"]; our metrics stay readable."""

import gymnasium
import numpy as np
import pytest
from gymnasium.wrappers import RecordEpisodeStatistics
from gymnasium.wrappers.vector import (
    RecordEpisodeStatistics as VectorRecordEpisodeStatistics,
)

import mixed_autonomy_env
from mixed_autonomy_env.envs.views import METRICS_KEY

SHORT = {"n_cavs": 2, "episode_seconds": 3.0, "cav_spawn_window": 1.0}


def _make():
    return gymnasium.make(mixed_autonomy_env.ENV_ID, config=SHORT)


def _run_episode(env, seed=0):
    env.action_space.seed(seed)
    env.reset(seed=seed)
    steps, total = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps, total = steps + 1, total + reward
        if terminated or truncated:
            return steps, total, info


def test_record_episode_statistics_single():
    env = RecordEpisodeStatistics(_make())
    steps, total, info = _run_episode(env)
    assert info["episode"]["l"] == steps
    assert info["episode"]["r"] == pytest.approx(total)
    assert 0.0 <= info[METRICS_KEY]["success_rate"] <= 1.0
    assert info[METRICS_KEY]["n_appeared"] >= 1


def test_record_episode_statistics_vector():
    envs = VectorRecordEpisodeStatistics(gymnasium.vector.SyncVectorEnv([_make, _make]))
    envs.reset(seed=[0, 1])
    envs.action_space.seed(0)
    finished = np.zeros(2, dtype=bool)
    for _ in range(200):
        _, _, terminated, truncated, infos = envs.step(envs.action_space.sample())
        done = terminated | truncated
        if done.any():
            assert np.array_equal(infos["_episode"], done)
            assert np.array_equal(infos[f"_{METRICS_KEY}"], done)
            for i in np.flatnonzero(done):
                assert infos["episode"]["l"][i] > 0
                assert 0.0 <= infos[METRICS_KEY]["success_rate"][i] <= 1.0
        finished |= done
        if finished.all():
            break
    assert finished.all()


def test_sb3_monitor_keeps_our_metrics():
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(_make())
    steps, total, info = _run_episode(env)
    assert set(info["episode"]) == {"r", "l", "t"}
    assert info["episode"]["l"] == steps
    assert info["episode"]["r"] == pytest.approx(total, abs=1e-5)
    assert "success_rate" in info[METRICS_KEY]
