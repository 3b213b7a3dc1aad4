from __future__ import annotations

import numpy as np
import pytest
import torch
from fake_ramp_env import FakeRampEnv

# Tiny tensors: one thread is faster and keeps runs reproducible.
torch.set_num_threads(1)

SMALL_NETS = {"features_dim": 32, "hidden_dim": 32}

FAST_LANE = {
    "learning_rate": 1e-3,
    "learning_starts": 20,
    "train_freq": 1,
    "gradient_steps": 1,
    "tau": 0.05,
    "exploration_initial": 1.0,
    "exploration_final": 0.05,
    "exploration_steps": 250,
    "gamma": 0.5,
    "buffer_size": 4000,
}
FAST_FOLLOW = {
    "actor_learning_rate": 1e-3,
    "critic_learning_rate": 1e-3,
    "learning_starts": 100,
    "train_freq": 1,
    "gradient_steps": 1,
    "tau": 0.05,
    "noise_initial": 0.5,
    "noise_final": 0.1,
    "noise_steps": 1500,
    "gamma": 0.5,
    "buffer_size": 4000,
    "critic_features_dim": 64,
    "critic_net_arch": (64, 64),
}


def fast_pah_kwargs() -> dict:
    return {
        "features_extractor_kwargs": dict(SMALL_NETS),
        "lane": dict(FAST_LANE),
        "follow": dict(FAST_FOLLOW),
    }


@pytest.fixture
def env() -> FakeRampEnv:
    return FakeRampEnv()


def batch_obs(env: FakeRampEnv, n: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """n observations of the fake env stacked into a batch of tensors."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    obs_list = []
    for _ in range(n):
        env.t = int(rng.integers(0, 20))
        env._draw_graph()
        obs_list.append(env._obs())
    return {
        k: torch.as_tensor(np.stack([o[k] for o in obs_list]), dtype=torch.float32)
        for k in obs_list[0]
    }
