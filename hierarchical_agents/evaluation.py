"""Greedy test episodes (§V-C: each model is tested 10 times)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from hierarchical_agents.adapter import INFO_METRICS, slot_rewards
from hierarchical_agents.base import CAVAlgorithm

TEST_SEED_BASE = 1_000_000
"""Test episodes use seeds from here on (the benchmark's training seed s tests
on ``TEST_SEED_BASE + 1000 s + k``); training episode k of seed s uses
``s + k`` (see ``CAVAlgorithm``), so the two never meet below a million
training episodes."""

VALIDATION_SEED_BASE = 2_000_000
"""Validation episodes (model selection during training) use seeds from here
on: seed s validates on ``VALIDATION_SEED_BASE + 1000 s + k``, disjoint from
its training and test episodes."""


def evaluate(
    model: CAVAlgorithm,
    env: gym.Env,
    n_episodes: int = 10,
    deterministic: bool = True,
    seed: int | None = None,
    render: bool = False,
    progress_bar: bool = False,
) -> list[dict[str, float]]:
    """Run test episodes and return one metrics dict per episode.

    Args:
        model: a trained algorithm.
        env: the env to test on (``render_mode`` set for rendering).
        n_episodes: number of episodes.
        deterministic: greedy actions.
        seed: episode k is reset with ``seed + k``; None leaves it unseeded.
        render: call ``env.render()`` every step.
        progress_bar: show a tqdm bar over episodes.

    Returns:
        Per episode: ``ep_reward_L``, ``ep_reward_F``, ``ep_len`` and the env's
        ``info["metrics"]`` metrics.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    results = []
    for k in tqdm(range(n_episodes), disable=not progress_bar, unit="episode"):
        obs, info = env.reset(seed=None if seed is None else seed + k)
        state: Any = None
        totals = {"ep_reward_L": 0.0, "ep_reward_F": 0.0, "ep_len": 0.0}
        done = False
        while not done:
            action, state = model.predict(
                obs,
                state,
                deterministic=deterministic,
                lane_decision=info.get("lane_decision"),
                action_masks=info.get("lane_action_mask"),
            )
            obs, _, terminated, truncated, info = env.step(action)
            r_l, r_f = slot_rewards(info, model.n_cavs)
            totals["ep_reward_L"] += float(r_l.sum())
            totals["ep_reward_F"] += float(r_f.sum())
            totals["ep_len"] += 1
            done = bool(terminated or truncated)
            if render:
                env.render()
        for key, value in dict(info.get(INFO_METRICS, {})).items():
            if np.isscalar(value) and not isinstance(value, str):
                totals[key] = float(value)
        results.append(totals)
    return results
