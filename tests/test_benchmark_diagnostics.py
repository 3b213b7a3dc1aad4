"""The cell diagnostics: trips, stops and L's Q-values of a replayed test."""

from __future__ import annotations

import subprocess
import sys
from collections import Counter
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hierarchical_agents.benchmark.cell import (
    CellSpec,
    read_csv,
    run_cell,
    write_settings,
)
from hierarchical_agents.benchmark.diagnostics import (
    LaneDecision,
    _observe,
    load_cell,
    q_values_by_position,
    replay,
    replay_cell,
    without_lane_edges,
)
from hierarchical_agents.evaluation import TEST_SEED_BASE
from hierarchical_agents.registry import algorithm_env_config, make_algorithm
from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.scripted import ScriptedPolicy, drive_episode

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"episode_seconds": 20.0, "cav_spawn_window": 5.0}
RATES = {
    "exited": "success_rate",
    "crashed": "crash_rate",
    "missed_exit": "missed_exit_rate",
    "timeout": "timeout_rate",
}


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    spec = CellSpec(
        "PAH-DNN",
        seed=1,
        out_dir=str(tmp_path_factory.mktemp("cell")),
        train_episodes=1,
        test_episodes=2,
        checkpoint_every=1,
        env_config=SHORT,
    )
    result = run_cell(spec)
    assert result.status == "done", result.error
    return spec


def test_replay_cell__reproduces_the_cells_test_outcomes(cell):
    record = replay_cell(cell.folder, 2)
    rows = read_csv(cell.folder / "test_episodes.csv")
    n_cavs = 5
    for k, row in enumerate(rows):
        counts = Counter(t.outcome for t in record.trips if t.episode == k)
        assert sum(counts.values()) == n_cavs  # every CAV enters in 5 s
        for outcome, column in RATES.items():
            assert counts[outcome] / n_cavs == pytest.approx(row[column])


def test_inspect_cell_script__prints_every_trip_with_its_end_and_last_command(cell):
    record = replay_cell(cell.folder, 2)
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "inspect_cell.py"),
            str(cell.folder),
            "--episodes",
            "2",
            "--all-trips",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    rows = [
        [c.strip() for c in line.strip("|").split("|")]
        for line in run.stdout.splitlines()
        if line.count("|") == 7 and not line.startswith("| ---")
    ]
    assert rows[0][3:] == [
        "lanes (x [m]:lane)",
        "last seen (x [m]:lane)",
        "last lane command (s before the end; κ front / rear toward its lane)",
    ]
    trips = rows[1:]
    assert len(trips) == len(record.trips) == 10
    for printed, trip in zip(trips, record.trips, strict=True):
        assert printed[:3] == [str(trip.episode), str(trip.uid), trip.outcome]
        assert printed[4] == f"{trip.end_x:.0f}:{trip.end_lane}"
        front, rear = trip.command_kappa
        assert printed[5] == (
            f"{trip.last_command} ({trip.command_age:.1f}; {front:.2f} / {rear:.2f})"
        )
    starts = [v for t in record.trips for _, v in t.lane_change_starts]
    at_rest = sum(v < 0.5 for v in starts)
    assert (
        f"{len(starts)} lane changes started ({len(starts) / 10:.2f} per trip), "
        f"{at_rest} of them at rest"
    ) in run.stdout
    crashed = sum(t.outcome == "crashed" for t in record.trips)
    assert (f"of {crashed} crashes in the step of a lane decision" in run.stdout) == (
        crashed > 0
    )


def test_replay__records_every_lane_decision_with_ls_q_values(cell):
    model, env, seed = load_cell(cell.folder)
    record = replay(model, env, seed, 1)
    obs, info = env.reset(seed=seed)
    expected, expected_allowed, commands, state, done = [], [], [], None, False
    # nodes_L = [v, y, l, κ_1..κ_6, I, ...]: (front, rear) toward the lane of
    # left (κ_2, κ_5), keep (κ_1, κ_4), right (κ_3, κ_6).
    columns = {0: [4, 7], 1: [3, 6], 2: [5, 8]}
    last_kappa = {}  # uid -> κ pair of its last decision
    while not done:
        deciding = info["lane_decision"] & (obs["cav_mask"] == 1)
        if deciding.any():
            q = model.lane_agent.q_values(model.obs_tensor(obs, "L"))
            expected.extend(q[deciding])
            expected_allowed.extend(info["lane_action_mask"][deciding])
        action, state = model.predict(
            obs, state, deterministic=True, lane_decision=info["lane_decision"]
        )
        commands.extend(action["lane"][deciding].tolist())
        for i in np.flatnonzero(deciding):
            uid = int(env.simulator.state.uid[i])
            pair = obs["nodes_L"][i, columns[action["lane"][i]]]
            last_kappa[uid] = (float(pair[0]), float(pair[1]))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert len(record.decisions) == len(expected) > 0
    for decision, q, allowed in zip(
        record.decisions, expected, expected_allowed, strict=True
    ):
        np.testing.assert_array_equal(decision.q_values, q)
        np.testing.assert_array_equal(decision.allowed, allowed)
    assert any(not d.allowed.all() for d in record.decisions)
    assert [d.command for d in record.decisions] == commands
    assert all(d.follow_accel_shift == 0.0 for d in record.decisions if d.command == 1)
    # the DNN reads no adjacency: cutting the L graph's edges changes nothing
    assert all(d.command_without_edges == d.command for d in record.decisions)
    assert {t.uid: t.command_kappa for t in record.trips} == last_kappa


def test_replay__measures_how_far_each_command_moves_fs_acceleration():
    env = MixedAutonomyRampEnv(config={**SHORT, **algorithm_env_config("PAH-MLGAT")})
    model = make_algorithm("PAH-MLGAT", env, seed=1)  # gives "right" (untrained)
    record = replay(model, env, TEST_SEED_BASE, 1)
    # F's acceleration with a_L set by hand (−1 left, 0 keep, +1 right in
    # the last column of nodes_F), against what the replay recorded
    obs, info = env.reset(seed=TEST_SEED_BASE)
    expected, state, done = [], None, False
    while not done:
        deciding = info["lane_decision"] & (obs["cav_mask"] == 1)
        action, state = model.predict(
            obs, state, deterministic=True, lane_decision=info["lane_decision"]
        )
        for i in np.flatnonzero(deciding):
            accel = []
            for feature in (action["lane"][i] - 1.0, 0.0):
                nodes = obs["nodes_F"].copy()
                cavs = nodes[: model.n_cavs]  # the CAV slots' rows (a view)
                cavs[deciding, -1] = action["lane"][deciding] - 1.0
                cavs[i, -1] = feature
                u = model.follow_agent.act(
                    model.obs_tensor({**obs, "nodes_F": nodes}, "F"), 0.0, model.rng
                )
                accel.append(model.accel_from_normalised(u)[i])
            expected.append((int(action["lane"][i]), accel[0] - accel[1]))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    got = [(d.command, d.follow_accel_shift) for d in record.decisions]
    assert [c for c, _ in got] == [c for c, _ in expected]
    np.testing.assert_allclose([a for _, a in got], [a for _, a in expected])
    assert all(a == 0.0 for c, a in got if c == 1)
    assert any(a != 0.0 for c, a in got if c != 1)
    # PAH-GAT's basic graph gives F no a_L: no command steers it
    basic = MixedAutonomyRampEnv(config={**SHORT, **algorithm_env_config("PAH-GAT")})
    record = replay(make_algorithm("PAH-GAT", basic, seed=1), basic, TEST_SEED_BASE, 1)
    assert record.decisions
    assert all(np.isnan(d.follow_accel_shift) for d in record.decisions)


@pytest.mark.parametrize(("plan", "top_lane"), [("slow_lane", 0), ("fast_lane", 2)])
def test_replay__traces_the_lanes_of_a_rule_based_drivers_trips(plan, top_lane):
    env = MixedAutonomyRampEnv()
    policy = ScriptedPolicy(env, plan)
    record = replay(policy, env, TEST_SEED_BASE, 1)
    metrics = drive_episode(policy, TEST_SEED_BASE)
    exited = [t for t in record.trips if t.outcome == "exited"]
    assert len(record.trips) == 5
    assert exited
    assert len(exited) / 5 == pytest.approx(metrics["success_rate"])
    for trip in exited:
        lanes = [lane for _, lane in trip.lanes]
        assert lanes[:2] == [-1, 0] and lanes[-1] == -1  # on-ramp to off-ramp
        assert all(abs(b - a) == 1 for a, b in zip(lanes, lanes[1:], strict=False))
        xs = [x for x, _ in trip.lanes]
        assert xs == sorted(xs) and xs[0] == 0.0
    assert max(lane for t in exited for _, lane in t.lanes) == top_lane
    assert record.decisions == []  # no L network
    for trip in exited:
        assert trip.end_lane == -1 and trip.end_x > trip.lanes[-1][0]
        assert trip.last_command in ("keep", "right")  # into the off-ramp


class AlwaysLeft(ScriptedPolicy):
    """The rule-based driver's accelerations with "left" at every decision."""

    def predict(
        self,
        observation,
        state=None,
        deterministic=True,
        lane_decision=None,
        action_masks=None,
    ):
        action, state = super().predict(observation, state)
        return {**action, "lane": np.zeros_like(action["lane"])}, state


def test_replay__records_each_trips_last_lane_command_and_its_age():
    env = MixedAutonomyRampEnv(config={"lane_decision_interval": 3})
    record = replay(AlwaysLeft(env), env, TEST_SEED_BASE, 1)
    assert len(record.trips) == 5
    interval = 3 * env.cfg.dt  # [s] between a CAV's lane decisions
    for trip in record.trips:
        assert trip.last_command == "left"
        assert 0.0 <= trip.command_age < interval - 1e-9
    steps = np.array([t.command_age for t in record.trips]) / env.cfg.dt
    np.testing.assert_allclose(steps, steps.round(), atol=1e-6)  # whole steps
    assert steps.max() >= 1.0  # the age grows between decisions
    ended = [t for t in record.trips if t.outcome]
    assert ended and all(t.end_x > 0.0 for t in ended)


def test_replay__records_where_and_how_fast_each_lane_change_started():
    env = MixedAutonomyRampEnv()
    record = replay(ScriptedPolicy(env, "slow_lane"), env, TEST_SEED_BASE, 1)
    counts = env.simulator.state.n_lane_changes[: env.cfg.n_cavs]  # at the end
    assert len(record.trips) == env.cfg.n_cavs
    assert sum(len(t.lane_change_starts) for t in record.trips) == counts.sum() > 0
    merge_end = env.cfg.merge_end
    for trip in record.trips:
        if trip.outcome == "exited":  # the merge, then the move to the exit
            (merge_x, merge_v), (exit_x, _) = trip.lane_change_starts
            assert trip.lanes[0][1] == -1 and merge_x < merge_end < exit_x
            assert merge_x <= trip.lanes[1][0] and merge_v > 0.0


def test_observe__keeps_the_first_stop_and_a_new_trip_per_vehicle():
    trips: dict = {}

    def see(uid: int, x: float, lane: int, speed: float) -> None:
        sim = SimpleNamespace(
            uid=np.array([uid]),
            x=np.array([x]),
            lane=np.array([lane]),
            speed=np.array([speed]),
        )
        _observe(trips, 0, sim, 0)

    see(7, 100.0, 0, 10.0)
    see(7, 150.0, 0, 0.4)  # below STOPPED_SPEED
    see(7, 151.0, 1, 0.0)
    first = trips[0]
    assert first.stop_x == 150.0
    assert first.lanes == [(100.0, 0), (151.0, 1)]
    see(8, 0.0, -1, 20.0)  # the slot's next CAV
    assert trips[0].uid == 8 and trips[0].stop_x is None


def test_load_cell__replays_the_rule_based_cell_with_its_driver(tmp_path):
    spec = CellSpec("Rule-based", 0, str(tmp_path), 0, 2, 1, env_config=SHORT)
    assert run_cell(spec).status == "done"
    model, _, _ = load_cell(spec.folder)
    assert isinstance(model, ScriptedPolicy) and model.driver.plan == "slow_lane"
    record = replay_cell(spec.folder, 2)
    for k, row in enumerate(read_csv(spec.folder / "test_episodes.csv")):
        exits = sum(t.outcome == "exited" for t in record.trips if t.episode == k)
        assert exits / 5 == pytest.approx(row["success_rate"])
    assert not record.decisions  # no L network, no Q-values


def test_load_cell__refuses_an_unfinished_cell(tmp_path):
    unfinished = CellSpec("PAH-DNN", 0, str(tmp_path), 1, 1, 1, env_config=SHORT)
    write_settings(unfinished)
    with pytest.raises(ValueError, match="no trained model"):
        load_cell(unfinished.folder)


def test_q_values_by_position__means_and_given_command_shares_per_lane_and_bin():
    every, no_left, no_right = (
        np.array(a, dtype=bool) for a in ([1, 1, 1], [0, 1, 1], [1, 1, 0])
    )
    decisions = [  # (x, lane, Q, allowed, command given, F's shift [m/s²],
        # command given without the L graph's edges)
        LaneDecision(410.0, 2, np.array([1.0, 3.0, 2.0]), no_left, 1, 0.0, 1),
        # greedy "right" is ignored; among the allowed, "left" beats "keep"
        LaneDecision(449.0, 2, np.array([3.0, -1.0, 4.0]), no_right, 2, -1.5, 1),
        LaneDecision(455.0, 2, np.array([0.0, 5.0, 1.0]), every, 1, 0.0, 1),
        # greedy "left" is ignored; among the allowed, "keep" beats "right"
        LaneDecision(420.0, 1, np.array([2.0, 1.0, 0.0]), no_left, 0, np.nan, 0),
        # a masked model: it gives the best allowed command, "keep", not "right"
        LaneDecision(310.0, 0, np.array([0.0, 1.0, 5.0]), no_right, 1, 0.0, 1),
        # both changes allowed: one "right", one "left"
        LaneDecision(320.0, 1, np.array([0.0, 1.0, 2.0]), every, 2, 0.5, 1),
        LaneDecision(330.0, 1, np.array([3.0, 1.0, 0.0]), every, 0, 0.5, 2),
    ]
    rows = q_values_by_position(decisions, bin_width=50.0)
    masked, both = rows.pop(0), rows.pop(0)
    assert (both["lane"], both["taken_left"], both["taken_right"]) == (1, 0.5, 0.5)
    assert both["share_decided_by_edges"] == 1.0  # both differ without the edges
    assert masked["share_decided_by_edges"] == 0.0
    assert masked["taken_left"] == 0.0 and np.isnan(masked["taken_right"])
    assert [(r["lane"], r["x_from"], r["n"]) for r in rows] == [
        (1, 400.0, 1),
        (2, 400.0, 2),
        (2, 450.0, 1),
    ]
    assert (masked["lane"], masked["q_right"], masked["share_keep"]) == (0, 5.0, 1.0)
    assert masked["share_right"] == masked["share_ignored"] == 0.0
    lane2 = rows[1]
    assert lane2["x_to"] == 450.0
    assert (lane2["q_left"], lane2["q_keep"], lane2["q_right"]) == (2.0, 1.0, 3.0)
    assert lane2["right_minus_keep"] == pytest.approx(2.0)  # (-1 + 5) / 2
    assert (lane2["share_keep"], lane2["share_right"]) == (0.5, 0.5)
    assert (lane2["share_ignored"], lane2["share_masked_change"]) == (0.5, 0.5)
    assert rows[0]["share_left"] == 1.0
    assert (rows[0]["share_ignored"], rows[0]["share_masked_change"]) == (1.0, 0.0)
    assert rows[2]["share_ignored"] == rows[2]["share_masked_change"] == 0.0
    assert [r["share_decided_by_edges"] for r in rows] == [0.0, 0.5, 0.0]
    # "left" is allowed at 449 m only (given "right"), "right" at 410 m (given "keep")
    assert (lane2["taken_left"], lane2["taken_right"]) == (0.0, 0.0)
    assert np.isnan(rows[0]["taken_left"]) and rows[0]["taken_right"] == 0.0
    assert lane2["accel_shift_ignored"] == 1.5  # |−1.5|, the one ignored command
    assert np.isnan(rows[0]["accel_shift_ignored"])  # F reads no a_L
    assert np.isnan(rows[2]["accel_shift_ignored"])  # no ignored command
    with pytest.raises(ValueError, match="bin_width"):
        q_values_by_position(decisions, bin_width=0.0)


def test_without_lane_edges__leaves_each_present_node_its_self_loop_only():
    env = MixedAutonomyRampEnv(config={**SHORT, **algorithm_env_config("PAH-MLGAT")})
    obs, _ = env.reset(seed=3)
    m = env.cfg.n_cavs
    keep = {"lane": np.ones(m, dtype=np.int64), "accel": np.zeros(m, np.float32)}
    for _ in range(100):  # until a CAV has a neighbour
        if (obs["adj_L"] * (1 - np.eye(len(obs["adj_L"])))).any():
            break
        obs, *_ = env.step(keep)
    else:
        pytest.fail("no CAV met a neighbour in 10 s")
    before = {k: v.copy() for k, v in obs.items()}
    cut = without_lane_edges(obs)
    present = obs["node_mask"].astype(bool)
    np.testing.assert_array_equal(cut["adj_L"], np.diag(present).astype(np.float32))
    assert cut["adj_L"].dtype == obs["adj_L"].dtype
    for key, value in before.items():  # the observation itself is unchanged
        np.testing.assert_array_equal(obs[key], value)
        if key != "adj_L":
            np.testing.assert_array_equal(cut[key], value)
