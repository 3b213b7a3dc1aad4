"""Rule-based drivers: the feasibility ceiling and the env action encoding."""

from __future__ import annotations

import numpy as np

from hierarchical_agents.evaluation import (
    TEST_SEED_BASE,
)  # the benchmark's test episodes
from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.scripted import ScriptedDriver, ScriptedPolicy, drive_episode


def _outcomes(plan: str, episodes: int) -> dict[str, float]:
    policy = ScriptedPolicy(MixedAutonomyRampEnv(), plan)
    runs = [drive_episode(policy, TEST_SEED_BASE + k) for k in range(episodes)]
    return {key: float(np.mean([r[key] for r in runs])) for key in runs[0]}


def test_slow_lane_driver__exits_at_least_90_percent_in_default_traffic():
    # The feasibility ceiling (docs/environment.md): 50 test episodes gave
    # 96.8 % exits, 3.2 % crashes; these 20 episodes hold 100 CAV trips.
    rates = _outcomes("slow_lane", 20)
    assert rates["success_rate"] >= 0.90, rates
    assert rates["timeout_rate"] == 0.0, rates


def test_never_merge_driver__crashes_every_cav():
    rates = _outcomes("never_merge", 2)
    assert rates["crash_rate"] == 1.0, rates


def test_env_action__is_the_lane_command_in_the_env_encoding():
    env = MixedAutonomyRampEnv()
    env.reset(seed=0)
    driver = ScriptedDriver("fast_lane")
    accel, command = driver.act(env.simulator)
    action = driver.env_action(env.simulator)
    np.testing.assert_array_equal(action["lane"], command + 1)  # -1/0/1 -> 0/1/2
    np.testing.assert_array_equal(action["accel"], accel)
    assert env.action_space.contains(
        {"lane": action["lane"], "accel": action["accel"].astype(np.float32)}
    )
