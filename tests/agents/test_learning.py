"""Each learner must solve the fake env's tasks: fails if an update is wrong."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import FAST_LANE, SMALL_NETS, batch_obs, fast_pah_kwargs
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha


def lane_accuracy_and_accel_error(model: ha.PAH, env: FakeRampEnv) -> tuple:
    obs = batch_obs(env, 64, seed=123)
    present = obs["node_mask"][:, : env.m] == 1
    with torch.no_grad():
        lane = model.lane_agent.q_net(obs).argmax(-1)
        accel = model.follow_agent.actor(obs)
    target_lane = obs["nodes_L"][:, : env.m, 2] + 1
    target_accel = obs["nodes_F"][:, : env.m, 0]
    accuracy = (lane == target_lane)[present].float().mean().item()
    error = (accel - target_accel).abs()[present].mean().item()
    return accuracy, error


@pytest.mark.parametrize(
    "name",
    [
        "PAH-DNN",
        "PAH-MLGAT",
        pytest.param("PAH-MLGCN", marks=pytest.mark.slow),
        pytest.param("PAH-GCN", marks=pytest.mark.slow),
        pytest.param("PAH-GAT", marks=pytest.mark.slow),
    ],
)
def test_pah__solves_lane_and_following_tasks(name: str) -> None:
    env = FakeRampEnv(graph=ha.algorithm_env_config(name)["graph"])
    model = ha.make_algorithm(name, env, seed=0, **fast_pah_kwargs())
    model.learn(1500, progress_bar=False)
    accuracy, error = lane_accuracy_and_accel_error(model, env)
    assert accuracy > 0.9, accuracy
    assert error < 0.2, error


def test_d3qn__learns_the_joint_task() -> None:
    # The flat baseline's lane part is read on 1 step in 5 and paid Δ steps
    # later, which it cannot see (the handicap PAH removes); its acceleration
    # part must be learned, and its greedy return must beat an untrained net.
    env = FakeRampEnv()
    accelerations = (-5.0, -3.0, -1.0, 1.0, 3.0)
    dqn = dict(FAST_LANE, exploration_steps=1500, learning_starts=100, gamma=0.9)
    kwargs = {"accelerations": accelerations, "features_extractor_kwargs": SMALL_NETS}
    model = ha.make_algorithm("D3QN", env, seed=0, dqn=dqn, **kwargs)
    model.learn(2500, progress_bar=False)
    obs = batch_obs(env, 64, seed=123)
    present = obs["node_mask"][:, : env.m] == 1
    with torch.no_grad():
        joint = model.agent.q_net(obs).argmax(-1)
    accel = torch.tensor(accelerations)[joint % len(accelerations)]
    accel_norm = 2 * (accel + 5.0) / 8.0 - 1.0
    error = (accel_norm - obs["nodes_F"][:, : env.m, 0]).abs()[present].mean()
    assert error < 0.3, error
    untrained = ha.make_algorithm("D3QN", env, seed=1, **kwargs)
    score = [
        np.mean([r["ep_reward_L"] + r["ep_reward_F"] for r in results])
        for results in (
            ha.evaluate(m, FakeRampEnv(), n_episodes=4, seed=50)
            for m in (model, untrained)
        )
    ]
    assert score[0] > score[1] + 5, score
