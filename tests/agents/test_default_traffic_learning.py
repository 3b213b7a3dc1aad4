"""The PAH learners in the default traffic: 5 CAVs among the HV flows.

- Default run: PAH-DNN's lane learner (EG-GDDQN) learns the lane commands in
  20 episodes while the accelerations come from the rule-based driver
  (``ScriptedDriver``'s IDM), so the L update alone is tested, at a budget CI
  affords (about 1 min on one core), with v0.3's route features (with
  today's, a sabotaged update learns the lane task too).
- Slow run: the whole PAH-MLGAT learner, the benchmark's quick cell.

The lane test fails with the double-DQN target's sign flipped (measured, the
figures are in the test).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch

import hierarchical_agents as ha
from hierarchical_agents.evaluation import TEST_SEED_BASE
from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.scripted import ScriptedDriver

torch.set_num_threads(1)


def default_env(name: str, extra: dict[str, Any] | None = None) -> MixedAutonomyRampEnv:
    """The default scenario in the graph mode ``name`` needs (and ``extra``)."""
    return MixedAutonomyRampEnv(
        config={**ha.algorithm_env_config(name), **(extra or {})}
    )


def drive_with_rule_based_accel(model: Any, env: MixedAutonomyRampEnv) -> None:
    """Give F's ``act`` the rule-based driver's accelerations on ``env``.

    F acts in normalised units; the driver's accelerations [m/s²] go back
    through the inverse of ``accel_from_normalised``.
    """
    driver = ScriptedDriver("slow_lane")

    def act(obs: Any, sigma: float, rng: np.random.Generator) -> np.ndarray:
        accel, _ = driver.act(env.simulator)
        u = np.where(accel < 0.0, -accel / model.a_dec, accel / model.a_acc)
        return np.clip(u, -1.0, 1.0).astype(np.float32)

    model.follow_agent.act = act


def greedy_rates(model: Any, env: MixedAutonomyRampEnv, n: int) -> dict[str, float]:
    """Exit and crash shares of ``n`` greedy test episodes (F rule-based)."""
    drive_with_rule_based_accel(model, env)
    results = ha.evaluate(model, env, n_episodes=n, seed=TEST_SEED_BASE)
    return {
        key: float(np.mean([r[key] for r in results]))
        for key in ("success_rate", "crash_rate")
    }


def train_episodes(model: Any, env: MixedAutonomyRampEnv, episodes: int) -> None:
    """``learn`` until ``episodes`` training episodes have ended."""
    model.learn(
        episodes * env.cfg.n_steps,
        callback=lambda *_: model.num_episodes < episodes,
        progress_bar=False,
    )


def test_lane_learner__learns_to_merge_and_exit_in_default_traffic() -> None:
    # 20 episodes (30 000 env steps, 6000 L steps) with Table III's update
    # schedule, lr 1e-3, γ 0.95 per decision, ε 0.6 → 0.02 over 3000 L steps,
    # learning from L step 300, uniform replay; then 5 greedy test episodes
    # (25 CAV trips).
    # The default traffic with v0.3's route features (negative distances past
    # a deadline, 250 m): with today's (deadlines ahead only, 500 m) a
    # sabotaged L learns the task as well as a sound one (with the target's
    # sign flipped seeds 0, 1, 2, 4 exit 76, 80, 44, 88 %, sound seeds 0–4
    # exit 4, 100, 96, 4, 44 %, crashes ≤ 4 % in both), so they cannot tell
    # the update from its sabotage.
    # Here: untrained, every CAV crashes at the acceleration lane's end (seeds
    # 0, 1, 2, 4; seed 3 merges and misses the exit). Trained, seeds 0–4 exit
    # 44, 100, 64, 16, 64 % and crash 56, 0, 0, 12, 0 %. With the double-DQN
    # target's sign flipped seeds 0, 1, 2 exit 0, 4, 0 % and crash 100, 88,
    # 88 %. The test runs seed 2 (the median exit share) against bounds all
    # five seeds meet.
    name = "PAH-DNN"
    v03_route = {"route_deadlines_ahead_only": False, "route_feature_scale": 250.0}
    env, test_env = default_env(name, v03_route), default_env(name, v03_route)
    lane = {
        "learning_rate": 1e-3,
        "gamma": 0.95,
        "exploration_steps": 3000,
        "learning_starts": 300,
        "priority_exponent": 0.0,  # the paper's uniform replay, as measured
    }
    model = ha.make_algorithm(
        name, env, seed=2, lane=lane, follow={"learning_starts": 10**9}
    )
    assert greedy_rates(model, test_env, 1)["crash_rate"] == 1.0
    drive_with_rule_based_accel(model, env)
    train_episodes(model, env, 20)
    after = greedy_rates(model, test_env, 5)
    assert after["success_rate"] >= 0.15 and after["crash_rate"] <= 0.6, after


@pytest.mark.slow
def test_pah_mlgat__learns_to_exit_in_default_traffic() -> None:
    # The benchmark's quick cell of PAH-MLGAT, seed 1: 100 episodes of the
    # default scenario (route features on), exploration scaled to that budget,
    # then its 10 greedy test episodes (50 CAV trips). Seeds 0–2 of the quick
    # profile exit 88, 98, 96 % on these episodes (docs/benchmark.md §
    # "`--profile quick` at the current defaults"); the test asks ≥ 60 %.
    # Untrained, no CAV exits. About 10 min on one core.
    from hierarchical_agents.benchmark.cell import CellSpec
    from hierarchical_agents.benchmark.profiles import PROFILES, exploration_overrides

    name, seed, episodes = "PAH-MLGAT", 1, 100
    env = default_env(name)
    profile = PROFILES["quick"]
    model = ha.make_algorithm(
        name, env, seed=seed, **exploration_overrides(name, profile)
    )
    test_seed = CellSpec(name, seed, "", episodes, 10, 10).test_seed

    def success(n: int) -> float:
        results = ha.evaluate(model, env, n_episodes=n, seed=test_seed)
        return float(np.mean([r["success_rate"] for r in results]))

    assert success(2) == 0.0
    train_episodes(model, env, episodes)
    assert success(10) >= 0.6
