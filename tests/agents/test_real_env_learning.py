"""The PAH learners on the real env: one CAV on an empty, short road.

The default traffic's learning tests are in ``test_default_traffic_learning.py``.

The tiny problems: one CAV, no HVs. ``TINY_ROAD`` (200 m, acceleration lane
10–70 m, deceleration lane 110–180 m) holds the bookkeeping check of a scripted
episode and D3QN's merge. ``TINY_EXIT`` (300 m, acceleration lane 10–110 m,
deceleration lane 170–280 m) is where the learners must solve something: the
CAV must merge left from the acceleration lane (an unmerged CAV crashes at its
end, L −50) and command right from lane 0 in the diverge zone (else
``missed_exit``, L −25; exit +25); no fast-lane bonus, and every step in lane 0
or on the deceleration lane pays the slow-lane reward. With no HVs the env is
deterministic, so one greedy episode tells what a policy does.

- EG-GDDQN (L) learns to merge and exit while F holds the speed (its actor's
  output layer zeroed: u = 0, a = 0, no noise, no F training).
- EN-GDPG (F) learns to drive at the top of lane 0's legal speed range while
  the lane commands are scripted (merge, then exit).
- D3QN learns to merge on ``TINY_ROAD`` on most of three seeds (its lane
  part is read on 1 step in 5, so the exit is not asked).

Each learning test fails with a broken update: checked by hand with the reward
sign flipped in the DQN TD target (EG-GDDQN, D3QN) and with the actor loss's
sign flipped (EN-GDPG).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch
from conftest import SMALL_NETS

import hierarchical_agents as ha

torch.set_num_threads(1)
SLOW = pytest.mark.slow

TINY_ROAD: dict[str, Any] = {
    # The paper's state: the thresholds below were measured on it (the route
    # features, on by default, are measured by the default-traffic test).
    "route_features": False,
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


TINY_EXIT: dict[str, Any] = {
    **TINY_ROAD,
    "road_length": 300.0,
    "merge_end": 110.0,
    "diverge_start": 170.0,
    "diverge_end": 280.0,
    "episode_seconds": 40.0,
    "reward": {"fast_lane_zone": 50.0, "slow_lane_zone": 280.0, "fast_lane_reward": 0},
}

#: Updates on every decision, for budgets of a few thousand steps (small nets:
#: ``SMALL_NETS``).
TINY_LANE = {
    "learning_rate": 1e-3,
    "learning_starts": 100,
    "train_freq": 1,
    "gradient_steps": 4,
    "tau": 0.0125,  # after each of the 4 gradient steps: ≈ 0.05 per L step
    "exploration_initial": 1.0,
    "exploration_final": 0.05,
    "exploration_steps": 600,
    "gamma": 0.9,
    "buffer_size": 20_000,
}
TINY_FOLLOW = {
    "actor_learning_rate": 1e-3,
    "critic_learning_rate": 1e-3,
    "learning_starts": 300,
    "train_freq": 1,
    "gradient_steps": 1,
    "tau": 0.05,
    "noise_initial": 0.5,
    "noise_final": 0.05,
    "noise_steps": 3000,
    "gamma": 0.9,
    "buffer_size": 20_000,
    "critic_features_dim": 32,
    "critic_net_arch": (64, 64),
    "actor_net_arch": (32,),
}
FROZEN = {"learning_starts": 10**9}
FROZEN_FOLLOW = {**FROZEN, "noise_initial": 1e-9, "noise_final": 1e-9}


def tiny_env(name: str, road: dict[str, Any] = TINY_ROAD) -> Any:
    """A tiny 1-CAV empty-road env in the graph mode ``name`` needs."""
    from mixed_autonomy_env import MixedAutonomyRampEnv

    return MixedAutonomyRampEnv(config={**road, **ha.algorithm_env_config(name)})


def scripted_lane(sim: Any, exit_from: float = 115.0) -> int:
    """Merge as soon as possible, then take the exit: lane action 0, 1 or 2."""
    x, lane = sim.state.x[0], sim.state.reference_lane[0]
    if lane == -1 and x < 60.0:
        return 0
    if lane == 0 and x >= exit_from:
        return 2
    return 1


def greedy_exits(model: Any, env: Any) -> bool:
    """Whether the CAV exits in one greedy episode (deterministic on an empty road)."""
    return ha.evaluate(model, env, n_episodes=1, seed=0)[0]["success_rate"] == 1.0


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
    model.lane_agent.act = lambda *_: np.array([scripted_lane(sim)])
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


#: The seeds the multi-seed learning tests train; two of three must learn.
MAJORITY_SEEDS = (1, 2, 4)


def lane_learner(name: str, seed: int) -> tuple[Any, Any]:
    """``name`` on ``TINY_EXIT`` with F holding the speed, and an eval env."""
    env = tiny_env(name, TINY_EXIT)
    model = ha.make_algorithm(
        name,
        env,
        seed=seed,
        features_extractor_kwargs=SMALL_NETS,
        lane=TINY_LANE,
        follow=FROZEN_FOLLOW,
    )
    head = model.follow_agent.actor.head[-1]
    torch.nn.init.zeros_(head.weight)  # u = 0: a = 0, the CAV keeps 15 m/s
    torch.nn.init.zeros_(head.bias)
    return model, tiny_env(name, TINY_EXIT)


@pytest.mark.parametrize("name", ["PAH-DNN", pytest.param("PAH-MLGAT", marks=SLOW)])
def test_lane_learner__learns_to_merge_and_exit_on_the_tiny_road(name) -> None:
    # Seeds whose untrained greedy policy crashes or misses the exit. DQN at this
    # budget still oscillates, and where it stands at a given step differs across
    # machines (training drifts across CPUs), so the greedy policy is checked
    # after 6000, 8000 and 10000 steps and a seed passes if it exits at one of
    # them; two of three are asked (docs/agents.md, "Learning on the real env").
    learned = 0
    for seed in MAJORITY_SEEDS:
        if learned == 2:  # the third seed cannot change the outcome
            break
        untrained, eval_env = lane_learner(name, seed)
        assert not greedy_exits(untrained, eval_env)
        model, _ = lane_learner(name, seed)
        for steps in (6000, 2000, 2000):  # checks after 6000, 8000, 10000 steps
            model.learn(steps, reset_num_timesteps=False, progress_bar=False)
            if greedy_exits(model, eval_env):
                learned += 1
                break
    assert learned >= 2, learned


def follow_return(model: Any, env: Any) -> tuple[float, str]:
    """Greedy F return and outcome of one episode, the lane commands scripted."""
    obs, _ = env.reset(seed=0)
    state, total, done = None, 0.0, False
    while not done:
        action, state = model.predict(obs, state, deterministic=True)
        action = dict(action, lane=np.array([scripted_lane(env.simulator, 180.0)]))
        obs, _, terminated, truncated, info = env.step(action)
        total += float(info["reward_F"][0])
        done = terminated or truncated
    return total, str(info["outcome"][0])


@pytest.mark.parametrize(
    ("name", "seed", "steps"),
    [
        ("PAH-DNN", 1, 3000),
        ("PAH-DNN", 2, 3000),
        pytest.param("PAH-MLGAT", 1, 4000, marks=SLOW),
    ],
)
def test_follow_learner__learns_to_drive_at_the_top_of_the_speed_range(
    name, seed, steps
) -> None:
    # Untrained the greedy F return is 29.2 (PAH-DNN seed 1), 18.6 (seed 2) or
    # −68.7 (PAH-MLGAT seed 1: it stalls); after 4000 steps it is ≈ 49–52,
    # and after 3000 steps PAH-DNN seeds 0–4 reach 50.0, 49.5, 50.6, 47.2 and
    # 48.0 (after 2500 seed 3 is at 37.0); holding lane 0's 20 m/s all the
    # way pays ≈ 52. With the actor loss's sign flipped seeds 1 and 2 stall
    # (−122.2).
    env = tiny_env(name, TINY_EXIT)
    model = ha.make_algorithm(
        name,
        env,
        seed=seed,
        features_extractor_kwargs=SMALL_NETS,
        lane=FROZEN,
        follow=TINY_FOLLOW,
    )
    model.lane_agent.act = lambda *_: np.array([scripted_lane(env.simulator, 180.0)])
    eval_env = tiny_env(name, TINY_EXIT)
    before, _ = follow_return(model, eval_env)
    model.learn(steps, progress_bar=False)
    after, outcome = follow_return(model, eval_env)
    assert outcome == "exited"
    assert after >= 45.0 and after > before + 10.0, (before, after)


def test_d3qn__learns_to_merge_on_the_tiny_road() -> None:
    # The flat baseline's lane part is read on 1 step in 5, so at this budget
    # its greedy policy swings from one check to the next between merging,
    # stalling and crashing (on TINY_EXIT too), and the exit is not asked. On
    # TINY_ROAD's short episodes it learns the merge within 5000 steps: after
    # 2500 / 5000 steps seeds 0-5 end crash / exit, missed / exit, exit /
    # stall, crash / missed, missed / stall and missed / crash (AMD EPYC, CPU
    # family 23), so each merges without crashing or stalling at one of the
    # two checks. With the reward's sign flipped in the TD target every seed
    # stalls at both. So the claim: untrained, each of seeds 1, 2, 4 crashes
    # or stalls; trained, at least two of them merge without crashing or
    # stalling at one of the checks.
    dqn = {
        **TINY_LANE,
        "gradient_steps": 1,
        "exploration_steps": 4000,
        "learning_starts": 500,
        "gamma": 0.98,
    }
    merged = 0
    for seed in MAJORITY_SEEDS:
        if merged == 2:  # the third seed cannot change the outcome
            break
        model = ha.make_algorithm(
            "D3QN",
            tiny_env("D3QN"),
            seed=seed,
            features_extractor_kwargs=SMALL_NETS,
            dqn=dqn,
        )
        eval_env = tiny_env("D3QN")
        before = ha.evaluate(model, eval_env, n_episodes=1, seed=0)[0]
        assert before["crash_rate"] + before["timeout_rate"] == 1.0, seed
        for _ in range(2):  # checks after 2500 and 5000 steps
            model.learn(2500, reset_num_timesteps=False, progress_bar=False)
            after = ha.evaluate(model, eval_env, n_episodes=1, seed=0)[0]
            if after["crash_rate"] + after["timeout_rate"] == 0.0:
                merged += 1
                break
    assert merged >= 2, merged
