"""Graph observations (features, adjacencies, node order) on hand-built states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mixed_autonomy_env.config import GraphConfig, RampConfig
from mixed_autonomy_env.observation import (
    BASIC_FEATURES,
    F_FEATURES,
    L_FEATURES,
    build_observation,
    feature_names,
    node_slots,
    observation_spaces,
)
from mixed_autonomy_env.sim.lanes import LaneOccupancy
from mixed_autonomy_env.sim.state import TrafficState

M, N = 3, 10
# The paper's features (route features are on by default, tested on their own).
ML = RampConfig(n_cavs=M, max_vehicles=N, route_features=False)
SCALE = RampConfig().route_feature_scale  # [m], a route feature of 1
BASIC = RampConfig(n_cavs=M, max_vehicles=N, graph="basic", route_features=False)


def make_state(cavs, hvs, n=N, m=M):
    """CAVs (slot, x, lane, speed) and HVs (slot, x, lane, speed)."""
    state = TrafficState.empty(n, m)
    for slot, x, lane, speed in [*cavs, *hvs]:
        state.active[slot] = True
        state.uid[slot] = 100 + slot
        state.x[slot] = x
        state.lane[slot] = state.target_lane[slot] = lane
        state.speed[slot] = speed
    return state


def observe(state, cfg=ML, command=None):
    command = np.zeros(cfg.n_cavs, dtype=np.int64) if command is None else command
    return build_observation(state, LaneOccupancy.of(state), command, cfg)


def node_of(state, slot, m=M):
    return int(np.flatnonzero(node_slots(state, m) == slot)[0])


def test_observation__matches_its_spaces():
    state = make_state([(0, 300.0, 1, 20.0)], [(5, 320.0, 1, 18.0)])
    for cfg in (ML, BASIC):
        obs = observe(state, cfg)
        spaces = observation_spaces(cfg)
        assert set(obs) == set(spaces)
        for key, space in spaces.items():
            assert space.contains(obs[key]), key
    assert observe(state)["nodes_L"].shape == (N, len(L_FEATURES))
    assert observe(state)["nodes_F"].shape == (N, len(F_FEATURES))
    assert observe(state, BASIC)["nodes_F"].shape == (N, len(BASIC_FEATURES))


def test_node_order__cavs_first_then_hvs_by_position_then_padding():
    state = make_state(
        [(0, 300.0, 1, 20.0), (2, 100.0, 0, 15.0)],
        [(5, 320.0, 1, 18.0), (3, 50.0, 2, 22.0), (7, 200.0, 0, 12.0)],
    )
    assert node_slots(state, M).tolist() == [0, -1, 2, 3, 7, 5, -1, -1, -1, -1]
    assert observe(state)["node_mask"].tolist() == [1, 0, 1, 1, 1, 1, 0, 0, 0, 0]


def test_l_weight__hv_10m_behind_on_adjacent_lane_is_0_8():
    state = make_state([(0, 300.0, 1, 20.0)], [(5, 290.0, 2, 20.0)])
    adj = observe(state)["adj_L"]
    assert adj[0, node_of(state, 5)] == pytest.approx(1.0 - 10.0 / 50.0)


def test_l_graph__same_lane_hv_is_no_lc_edge_but_same_lane_cav_is_cc():
    state = make_state(
        [(0, 300.0, 1, 20.0), (1, 320.0, 1, 20.0)], [(5, 310.0, 1, 20.0)]
    )
    adj = observe(state)["adj_L"]
    assert adj[0, node_of(state, 5)] == 0.0
    assert adj[0, 1] == pytest.approx(1.0 - 20.0 / 50.0)
    assert adj[1, 0] == pytest.approx(1.0 - 20.0 / 50.0)


def test_l_graph__distance_threshold_just_inside_and_outside():
    state = make_state(
        [(0, 300.0, 1, 20.0)], [(5, 349.9, 0, 20.0), (6, 250.0, 2, 20.0)]
    )
    adj = observe(state)["adj_L"]
    assert adj[0, node_of(state, 5)] == pytest.approx(0.1 / 50.0)
    assert adj[0, node_of(state, 6)] == 0.0  # Δd = X


def test_f_weight__same_lane_leader_matches_the_formula():
    state = make_state([(0, 300.0, 1, 20.0)], [(5, 330.0, 1, 18.0)])
    adj = observe(state)["adj_F"]
    expected = math.exp(-30.0 / 20.0 - 1.0 / 2.0)
    assert adj[0, node_of(state, 5)] == pytest.approx(expected, rel=1e-6)


def test_f_graph__thresholds_distance_or_speed_difference():
    g = ML.graph_params
    state = make_state(
        [(0, 300.0, 1, 20.0)],
        [
            (5, 349.0, 1, 20.0),  # Δd < Y, Δv = 0 -> floor 0.1
            (6, 360.0, 1, 22.0),  # Δd ≥ Y, Δv < ΔV -> no edge
            (7, 240.0, 1, 26.0),  # Δd ≥ Y, Δv ≥ ΔV -> edge
            (8, 310.0, 2, 20.0),  # adjacent lane -> no F edge
        ],
    )
    adj = observe(state)["adj_F"]
    assert adj[0, node_of(state, 5)] == pytest.approx(
        math.exp(-49.0 / g.lambda_d - g.lambda_v / g.min_speed_diff), rel=1e-5
    )
    assert adj[0, node_of(state, 6)] == 0.0
    assert adj[0, node_of(state, 7)] == pytest.approx(
        math.exp(-60.0 / 20.0 - 1.0 / 6.0), rel=1e-6
    )
    assert adj[0, node_of(state, 8)] == 0.0


def test_adjacency__hv_rows_hold_only_the_self_loop():
    state = make_state(
        [(0, 300.0, 1, 20.0)],
        [(5, 310.0, 1, 20.0), (6, 305.0, 0, 20.0), (7, 315.0, 1, 20.0)],
    )
    for cfg in (ML, BASIC):
        obs = observe(state, cfg)
        for key in ("adj_L", "adj_F"):
            hv_rows = obs[key][M:]
            assert np.array_equal(hv_rows, np.diag(obs["node_mask"])[M:])


def test_masked_nodes__absent_cav_and_padding_are_all_zero():
    state = make_state([(0, 300.0, 1, 20.0)], [(5, 310.0, 1, 20.0)])
    for cfg in (ML, BASIC):
        obs = observe(state, cfg, command=np.array([1, -1, 1]))
        absent = obs["node_mask"] == 0
        for key in ("nodes_L", "nodes_F"):
            assert not obs[key][absent].any()
        for key in ("adj_L", "adj_F"):
            assert not obs[key][absent].any() and not obs[key][:, absent].any()


def test_features__multilevel_normalisation_and_lane_command():
    state = make_state([(0, 350.0, 2, 28.0)], [(5, 500.0, -1, 17.5)])
    obs = observe(state, command=np.array([1, 0, 0]))
    cav, hv = obs["nodes_F"][0], obs["nodes_F"][node_of(state, 5)]
    names = list(F_FEATURES)
    assert cav[names.index("v")] == pytest.approx(28.0 / 35.0)
    assert cav[names.index("y")] == pytest.approx(0.35)
    assert cav[names.index("l")] == pytest.approx(1.0)
    assert cav[names.index("I")] == 1.0 and hv[names.index("I")] == 0.0
    assert cav[names.index("a_L")] == 1.0 and hv[names.index("a_L")] == 0.0
    assert hv[names.index("l")] == pytest.approx(-0.5)
    assert obs["nodes_L"][0, list(L_FEATURES).index("kappa_1")] == -1.0


@pytest.mark.parametrize("graph", ["multilevel", "basic"])
def test_route_features__distances_to_the_merge_end_and_the_diverge(graph):
    cfg = RampConfig(n_cavs=M, max_vehicles=N, graph=graph, route_features=True)
    # CAV 0 on the acceleration lane, CAV 1 before the diverge, one HV.
    state = make_state(
        [(0, 135.0, -1, 15.0), (1, 800.0, 0, 20.0)], [(5, 500.0, 1, 18.0)]
    )
    obs = observe(state, cfg, command=np.array([0, 1, 0]))
    spaces = observation_spaces(cfg)
    for key in ("nodes_L", "nodes_F"):
        assert spaces[key].contains(obs[key])
    for key, names in zip(
        ("nodes_L", "nodes_F"), feature_names(graph, True), strict=True
    ):
        nodes = obs[key]
        merge, diverge = names.index("d_merge"), names.index("d_diverge")
        assert nodes[0, merge] == pytest.approx((260.0 - 135.0) / SCALE)
        assert nodes[0, diverge] == 1.0  # 765 m away: clipped
        assert nodes[1, merge] == 1.0  # past the merge end: none ahead
        assert nodes[1, diverge] == pytest.approx(100.0 / SCALE)
        assert not nodes[node_of(state, 5), [merge, diverge]].any()  # HV
        assert not nodes[2].any()  # absent CAV slot
    # The other features are untouched; a_L stays last in nodes_F.
    paper = RampConfig(n_cavs=M, max_vehicles=N, graph=graph, route_features=False)
    plain = observe(state, paper, np.array([0, 1, 0]))
    assert RampConfig().route_features  # on by default
    names_l, names_f = feature_names(graph, True)
    keep_l = [i for i, n in enumerate(names_l) if not n.startswith("d_")]
    keep_f = [i for i, n in enumerate(names_f) if not n.startswith("d_")]
    np.testing.assert_array_equal(obs["nodes_L"][:, keep_l], plain["nodes_L"])
    np.testing.assert_array_equal(obs["nodes_F"][:, keep_f], plain["nodes_F"])
    if graph == "multilevel":
        assert names_f[-1] == "a_L" and obs["nodes_F"][1, -1] == 1.0


def test_basic_mode__binary_both_ways_with_self_loops_and_same_graphs():
    state = make_state(
        [(0, 300.0, 1, 20.0), (1, 340.0, 2, 25.0), (2, 420.0, 1, 20.0)],
        [(5, 330.0, 0, 12.0), (6, 345.0, 1, 12.0), (7, 260.0, 1, 18.0)],
    )
    obs = observe(state, BASIC)
    adj = obs["adj_L"]
    assert np.array_equal(adj, obs["adj_F"])
    assert np.array_equal(obs["nodes_L"], obs["nodes_F"])
    assert set(np.unique(adj)) <= {0.0, 1.0}
    assert adj[0, 1] == adj[1, 0] == 1.0  # CAV-CAV, adjacent lanes, 40 m
    assert adj[0, 2] == adj[2, 0] == 0.0  # 120 m apart
    assert adj[0, node_of(state, 5)] == 1.0  # HV on the adjacent lane, 30 m
    assert adj[1, node_of(state, 5)] == 0.0  # two lanes away
    assert adj[0, node_of(state, 7)] == 1.0  # same lane, 40 m behind
    assert adj[0, node_of(state, 6)] == 1.0  # same lane, 45 m ahead
    assert np.array_equal(np.diag(adj), obs["node_mask"].astype(np.float32))


def test_basic_mode__threshold_is_a_config_field():
    cfg = RampConfig(
        n_cavs=M,
        max_vehicles=N,
        graph="basic",
        graph_params=GraphConfig(basic_distance=20.0),
    )
    state = make_state([(0, 300.0, 1, 20.0)], [(5, 330.0, 1, 12.0)])
    assert observe(state, cfg)["adj_L"][0, node_of(state, 5)] == 0.0


def test_lane_changer__counts_in_both_of_its_lanes():
    # CAV moving from lane 0 to lane 1 (40 %): an HV on lane 1 is both a
    # same-lane (F) and an adjacent-lane (L) vehicle; one on lane 2 is adjacent.
    state = make_state(
        [(0, 300.0, 0, 20.0)], [(5, 320.0, 1, 20.0), (6, 310.0, 2, 20.0)]
    )
    state.target_lane[0] = 1
    state.lc_progress[0] = 0.4
    obs = observe(state)
    assert obs["adj_F"][0, node_of(state, 5)] > 0.0
    assert obs["adj_L"][0, node_of(state, 5)] == pytest.approx(0.6)
    assert obs["adj_L"][0, node_of(state, 6)] == pytest.approx(0.8)
    assert obs["nodes_L"][0, 2] == pytest.approx(0.4 / 2.0)  # l = lane position / 2


def test_permuting_hv_slots__permutes_nothing_in_the_observation():
    rng = np.random.default_rng(3)
    cavs = [(0, 300.0, 1, 20.0), (2, 330.0, 0, 15.0)]
    hv_values = [
        (float(rng.uniform(250, 400)), int(rng.integers(0, 3)), 18.0) for _ in range(5)
    ]
    slots = np.arange(M, M + 5)
    first = make_state(cavs, [(s, *v) for s, v in zip(slots, hv_values, strict=True)])
    perm = rng.permutation(slots)
    second = make_state(cavs, [(s, *v) for s, v in zip(perm, hv_values, strict=True)])
    for s, p in zip(slots, perm, strict=True):  # the same vehicles, other slots
        second.uid[p] = first.uid[s]
    for cfg in (ML, BASIC):
        a, b = observe(first, cfg), observe(second, cfg)
        for key in a:
            assert np.array_equal(a[key], b[key]), key
    order_a, order_b = node_slots(first, M), node_slots(second, M)
    assert np.array_equal(order_a[:M], order_b[:M])
    mapping = dict(zip(slots, perm, strict=True))
    assert [mapping.get(s, s) for s in order_a[M : M + 5]] == order_b[
        M : M + 5
    ].tolist()


@pytest.mark.parametrize("graph", ["multilevel", "basic"])
def test_route_features__scale_with_route_feature_scale(graph):
    state = make_state([(0, 500.0, 2, 25.0), (1, 160.0, -1, 15.0)], [])
    names = feature_names(graph, True)[0]
    merge, diverge = names.index("d_merge"), names.index("d_diverge")
    for scale in (250.0, 500.0):
        cfg = RampConfig(
            n_cavs=M,
            max_vehicles=N,
            graph=graph,
            route_feature_scale=scale,
            route_deadlines_ahead_only=False,  # a deadline behind scales too
        )
        nodes = observe(state, cfg, command=np.array([1, 1, 1]))["nodes_L"]
        assert nodes[0, diverge] == pytest.approx(min(400.0 / scale, 1.0))
        assert nodes[0, merge] == pytest.approx(max(-240.0 / scale, -1.0))
        assert nodes[1, merge] == pytest.approx(100.0 / scale)
    for bad in (0.0, -250.0, "far"):
        with pytest.raises(ValueError, match="route_feature_scale"):
            RampConfig(route_feature_scale=bad)


@pytest.mark.parametrize("graph", ["multilevel", "basic"])
def test_route_features__a_deadline_behind_reads_none_ahead_unless_asked(graph):
    # CAV 0 on the deceleration lane (past the merge end), CAV 1 just past it,
    # CAV 2 still on the acceleration lane.
    state = make_state(
        [(0, 800.0, -1, 15.0), (1, 270.0, 0, 20.0), (2, 200.0, -1, 15.0)], []
    )
    names = feature_names(graph, True)[1]
    merge, diverge = names.index("d_merge"), names.index("d_diverge")
    for ahead_only, passed in ((False, -1.0), (True, 1.0)):
        cfg = RampConfig(
            n_cavs=M,
            max_vehicles=N,
            graph=graph,
            route_deadlines_ahead_only=ahead_only,
        )
        nodes = observe(state, cfg, command=np.array([1, 1, 1]))["nodes_F"]
        assert nodes[0, merge] == passed
        assert nodes[1, merge] == (passed if ahead_only else -10.0 / SCALE)
        assert nodes[2, merge] == pytest.approx(60.0 / SCALE)  # ahead
        assert nodes[0, diverge] == pytest.approx(100.0 / SCALE)
    assert RampConfig().route_deadlines_ahead_only  # the default
    with pytest.raises(ValueError, match="route_deadlines_ahead_only"):
        RampConfig(route_deadlines_ahead_only="yes")
