"""The PAH learner on the real env: one CAV on an empty, short road.

The tiny problem (``TINY_ROAD``): one CAV, no HVs, a 200 m road with the
acceleration lane at 10–70 m and the deceleration lane at 110–180 m, reward
zones scaled to the road. The CAV must merge left from the acceleration lane
(an unmerged CAV crashes at its end, L −50) and command right from lane 0 in
the diverge zone (else ``missed_exit``, L −25). With no HVs the env is
deterministic, so one greedy episode tells whether the policy exits.

What is checked here: the L bookkeeping on a scripted real episode (default
run), and, in the slow run, that PAH-MLGAT learns to exit in the default
traffic within 40 episodes (it fails with a sign-flipped L TD target: checked
once by hand). A learning check on the tiny road is still missing: an untrained
greedy PAH-DNN (seed 0) already exits on it and 8000 training steps do not
reliably improve on that (docs/agents.md, "Learning on the real env").
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch

import hierarchical_agents as ha

torch.set_num_threads(1)

TINY_ROAD: dict[str, Any] = {
    "n_cavs": 1,
    "hv_flows": (0, 0, 0),
    "road_length": 200.0,
    "merge_start": 10.0,
    "merge_end": 70.0,
    "diverge_start": 110.0,
    "diverge_end": 180.0,
    "episode_seconds": 30.0,
    "cav_spawn_window": 0.0,
    "reward": {"fast_lane_zone": 50.0, "slow_lane_zone": 70.0},
}


def tiny_env(name: str) -> Any:
    """The tiny 1-CAV empty-road env in the graph mode ``name`` needs."""
    from mixed_autonomy_env import MixedAutonomyRampEnv

    return MixedAutonomyRampEnv(config={**TINY_ROAD, **ha.algorithm_env_config(name)})


def scripted_lane(sim: Any) -> int:
    """Merge as soon as possible, then take the exit: lane action 0, 1 or 2."""
    x, lane = sim.state.x[0], sim.state.reference_lane[0]
    if lane == -1 and x < 60.0:
        return 0
    if lane == 0 and x >= 115.0:
        return 2
    return 1


def test_pah_stores_a_scripted_real_episode_as_its_l_windows() -> None:
    env = tiny_env("PAH-DNN")
    model = ha.make_algorithm(
        "PAH-DNN",
        env,
        seed=0,
        lane={"learning_starts": 10**6},
        follow={"learning_starts": 10**6, "noise_initial": 1e-6, "noise_final": 1e-6},
    )
    sim = env.simulator
    model.lane_agent.act = lambda obs, eps, rng: np.array([scripted_lane(sim)])
    rewards, outcomes = [], []
    step = env.step

    def recording_step(action: dict[str, np.ndarray]) -> tuple:
        out = step(action)
        rewards.append(float(out[4]["reward_L"][0]))
        outcomes.append(str(out[4]["outcome"][0]))
        return out

    env.step = recording_step
    model.learn(10_000, callback=lambda *_: model.num_episodes < 1, progress_bar=False)
    assert outcomes[-1] == "exited"
    buf = model.lane_buffer
    rows = np.flatnonzero(buf.valid[:, 0])
    # One transition per decision (every Δ = 5 steps), all rewards kept.
    assert rows.size == -(-len(rewards) // 5)
    assert buf.rewards[rows, 0].sum() == pytest.approx(sum(rewards), abs=1e-4)
    # Only the last is terminal and it holds the exit bonus; the others chain.
    assert buf.dones[rows, 0].tolist() == [0.0] * (rows.size - 1) + [1.0]
    assert buf.rewards[rows[-1], 0] > 20.0
    assert buf.next_index[rows[:-1], 0].tolist() == rows[1:].tolist()
    # The first decisions merge (action 0) and one later one takes the exit.
    assert buf.actions[rows[0], 0] == 0 and 2 in buf.actions[rows, 0]


@pytest.mark.slow
def test_pah_mlgat__learns_to_exit_in_default_traffic() -> None:
    # The benchmark's cut quick run (docs/benchmark.md): 40 episodes of the
    # default scenario, exploration scaled to that budget. Untrained, no CAV
    # exits; trained, 64 % do over 10 greedy test episodes (bit-identical
    # between runs). About 4 min on one core.
    from hierarchical_agents.benchmark.cell import TEST_SEED_BASE
    from hierarchical_agents.benchmark.profiles import PROFILES, exploration_overrides
    from mixed_autonomy_env import MixedAutonomyRampEnv

    name = "PAH-MLGAT"
    env = MixedAutonomyRampEnv(config=ha.algorithm_env_config(name))
    profile = PROFILES["quick"].with_changes(train_episodes=40)
    model = ha.make_algorithm(name, env, seed=0, **exploration_overrides(name, profile))

    def success(n: int = 5) -> float:
        results = ha.evaluate(model, env, n_episodes=n, seed=TEST_SEED_BASE)
        return float(np.mean([r["success_rate"] for r in results]))

    assert success() == 0.0
    model.learn(
        40 * env.cfg.n_steps,
        callback=lambda *_: model.num_episodes < 40,
        progress_bar=False,
    )
    assert success() >= 0.3
