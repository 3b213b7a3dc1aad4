from __future__ import annotations

import numpy as np
import pytest
from conftest import fast_pah_kwargs
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha


def test_pah__one_lane_transition_per_decision_with_all_reward(env) -> None:
    # No training, so the buffers hold exactly one episode (30 steps).
    model = ha.PAH(
        env,
        ha.MLPExtractor,
        lane={"learning_starts": 10**6},
        follow={"learning_starts": 10**6},
        seed=0,
    )
    model.learn(30, progress_bar=False)
    buf = model.lane_buffer
    # slot 0: decisions at 0, 5, .., 25 → 6 transitions, the last bootstrapped
    # at the time limit; slot 1: appears at 3, decides at 3, 8, 13, 18 and
    # exits at 20 → 4 transitions, the last terminal.
    assert buf.valid[:, 0].sum() == 6 and buf.valid[:, 1].sum() == 4
    assert buf.dones[buf.valid[:, 0], 0].sum() == 0
    assert buf.dones[buf.valid[:, 1], 1].sum() == 1
    env_total = model.ep_info_buffer[-1]["ep_reward_L"]
    assert buf.rewards[buf.valid].sum() == pytest.approx(env_total)
    # F: one transition per present slot and step (30 + 17).
    assert len(model.follow_buffer) == 30 + 17


def test_pah__f_sees_the_fresh_lane_command_on_decision_steps(env) -> None:
    model = ha.PAH(
        env,
        ha.MLPExtractor,
        lane={"learning_starts": 10**6},
        follow={"learning_starts": 10**6},
        seed=1,
    )
    model.learn(30, progress_bar=False)
    lane, follow = model.lane_buffer, model.follow_buffer
    # slot 0 decides at steps 0, 5, ...; F snapshot k is step k's observation.
    for k in range(0, 30, 5):
        idx = np.flatnonzero(lane.valid[:, 0])[k // 5]
        command = lane.actions[idx, 0]
        assert follow.nodes[k, 0, env.lane_column] == command - 1.0


def test_make_algorithm__names_configs_and_errors(env) -> None:
    assert ha.algorithm_env_config("PAH-GAT") == {"graph": "basic"}
    assert ha.algorithm_env_config("PAH-MLGAT") == {"graph": "multilevel"}
    model = ha.make_algorithm("PAH-MLGCN", env, seed=0)
    assert isinstance(model.lane_agent.q_net.features_extractor, ha.GCNExtractor)
    assert isinstance(ha.make_algorithm("D3QN", env, seed=0), ha.D3QN)
    with pytest.raises(ValueError, match="PAH-MLGAT"):
        ha.make_algorithm("PAH-XYZ", env)
    with pytest.raises(ValueError, match="graph='basic'"):
        ha.make_algorithm("PAH-GCN", env)
    with pytest.raises(ValueError, match="valid keys"):
        ha.make_algorithm("PAH-DNN", env, lane={"lr": 1.0})


def test_pah__works_on_basic_graphs_without_a_lane_feature() -> None:
    env = FakeRampEnv(graph="basic")
    model = ha.make_algorithm("PAH-GAT", env, seed=0, **fast_pah_kwargs())
    model.learn(150, progress_bar=False)
    action, _ = model.predict(env.reset(seed=3)[0])
    assert action["lane"].shape == (env.m,) and action["accel"].shape == (env.m,)


def test_pah__decision_on_the_final_step_gets_its_own_terminal_transition() -> None:
    # Slot 1 decides at steps 3, 8, 13, 18 and leaves with the step taken at
    # 18: that decision was read by the env, so it must get the terminal
    # (one-step) transition, and the window opened at 13 must bootstrap from
    # the observation of step 18 instead of taking the outcome's reward.
    env = FakeRampEnv()
    env.leave = np.array([env.episode_steps + 1, 19])
    model = ha.PAH(
        env,
        ha.MLPExtractor,
        lane={"learning_starts": 10**6},
        follow={"learning_starts": 10**6},
        seed=0,
    )
    model.learn(30, progress_bar=False)
    buf = model.lane_buffer
    rows = np.flatnonzero(buf.valid[:, 1])
    assert rows.size == 4
    assert buf.dones[rows, 1].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert buf.next_index[rows[:-1], 1].tolist() == rows[1:].tolist()
    # The last transition holds exactly the final step's reward (1 if its
    # command hit the target), the one before its five steps' rewards.
    last_command = buf.actions[rows[-1], 1]
    target = round(buf.nodes[rows[-1], 1, 2] + 1.0)
    assert buf.rewards[rows[-1], 1] == float(last_command == target)
    env_total = model.ep_info_buffer[-1]["ep_reward_L"]
    assert buf.rewards[buf.valid].sum() == pytest.approx(env_total)


@pytest.mark.parametrize("bootstrap_at_trip_end", [False, True])
def test_pah__how_f_returns_end_with_the_trip(bootstrap_at_trip_end: bool) -> None:
    # Slot 0 times out, slot 1 exits at step 20, slot 2 (from step 5) crashes
    # at step 25. A crash always ends F's return; an exit does only without
    # bootstrap_at_trip_end, else it bootstraps from the slot's own last
    # snapshot (the next one no longer shows the CAV).
    env = FakeRampEnv(n_cavs=3)
    env.end_outcome[2] = "crashed"
    model = ha.PAH(
        env,
        ha.MLPExtractor,
        lane={"learning_starts": 10**6},
        follow={
            "learning_starts": 10**6,
            "bootstrap_at_trip_end": bootstrap_at_trip_end,
        },
        seed=0,
    )
    model.learn(30, progress_bar=False)
    buf = model.follow_buffer
    last = {slot: np.flatnonzero(buf.valid[:, slot])[-1] for slot in range(3)}
    assert last == {0: 29, 1: 19, 2: 24}
    exit_done, exit_next = buf.dones[19, 1], buf.next_index[19, 1]
    if bootstrap_at_trip_end:
        assert (exit_done, exit_next) == (0.0, 19)
    else:
        assert (exit_done, exit_next) == (1.0, 20)
    assert (buf.dones[24, 2], buf.next_index[24, 2]) == (1.0, 25)
    assert (buf.dones[29, 0], buf.next_index[29, 0]) == (0.0, 30)  # time limit
    assert buf.dones[buf.valid].sum() == (1 if bootstrap_at_trip_end else 2)
