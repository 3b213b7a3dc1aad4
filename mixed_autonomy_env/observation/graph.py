"""Node features and adjacencies of the traffic graphs (paper §III).

Nodes ``0 .. M-1`` are the CAV slots (all-zero while a CAV is absent), then the
HVs on the road ordered by longitudinal position (ties by lane, then uid), then
zero padding up to ``N = max_vehicles``. :func:`node_slots` gives the slot of
each node. Row ``i`` of an adjacency holds what node ``i`` receives; only CAV
rows have edges to other nodes, every present node has its self-loop.

Lane relations count every lane a vehicle occupies: its ``lane`` and, while it
changes lanes, its ``target_lane`` too (the simulator's leader/follower rule).
Two vehicles are on the *same lane* when they share an occupied lane, on an
*adjacent lane* when some lane of one is next to some lane of the other, so a
vehicle mid-change is related to the vehicles of both its lanes.

Multilevel mode (``cfg.graph == "multilevel"``, eqs. state, weighted_L/F):

- ``nodes_L`` = [v, y, l, κ_1..κ_6, I], ``nodes_F`` = [v, y, l, κ_1, κ_4, I, a_L].
- L edges: CAV ← HV on an adjacent lane (LC) and CAV ← CAV on the same or an
  adjacent lane (CC), weight ``max(0, 1 − Δd/X)``.
- F edges: CAV ← HV (FL) and CAV ← CAV (CC) on the same lane, weight
  ``exp(−Δd/λ_d − λ_v/Δv)`` where ``Δd < Y`` or ``Δv ≥ ΔV``, else 0.

Basic mode (``"basic"``, §III-A): both graphs carry the features
[V, X, Y, R, L, I, κ_1..κ_6] and the binary adjacency of assumptions a)–d):
CAV ← any vehicle on the same or an adjacent lane with ``Δd < basic_distance``
(CAV–CAV edges come both ways), no HV–HV edges, self-loops.

Route features (``cfg.route_features``, off in the paper's setting): two more
columns on every node matrix (before a_L in ``nodes_F``), the distance of a CAV
to the end of the acceleration lane and to the diverge point, ``(merge_end − x)
/ s`` and ``(diverge_end − x) / s`` with ``s = cfg.route_feature_scale`` (0 for
HVs). They are the two deadlines of the task. Past a deadline the distance
reads 1 ("none ahead", ``cfg.route_deadlines_ahead_only``, the default);
without that option it turns negative (clipped to −1). Without the route
features the L network must read the deadlines off the position
x / road_length, where the merge end (0.26) and the diverge point (0.9) are
thin slivers of the input.

Normalisation (every feature in [−1, 1], clipped): speeds / ``speed_limit``,
longitudinal position / ``road_length``, lane numbers / 2 (the auxiliary lane
is −0.5), road segment id / 4, κ as it is, I = 1 for a CAV and 0 for an HV,
a_L the CAV's latest lane command in the paper's −1 (left) / 0 / +1 (right).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from mixed_autonomy_env.config import GraphConfig, RampConfig
from mixed_autonomy_env.observation.safety import safety_coefficients
from mixed_autonomy_env.road import FAST_LANE

if TYPE_CHECKING:
    from mixed_autonomy_env.sim.lanes import LaneOccupancy
    from mixed_autonomy_env.sim.state import TrafficState

KAPPA_FEATURES = tuple(f"kappa_{j}" for j in range(1, 7))
"""κ_1..κ_6: front, left-front, right-front, rear, left-rear, right-rear."""
L_FEATURES = ("v", "y", "l", *KAPPA_FEATURES, "I")
"""Columns of ``nodes_L`` in multilevel mode."""
F_FEATURES = ("v", "y", "l", "kappa_1", "kappa_4", "I", "a_L")
"""Columns of ``nodes_F`` in multilevel mode (a_L last)."""
BASIC_FEATURES = ("V", "X", "Y", "R", "L", "I", *KAPPA_FEATURES)
"""Columns of both node matrices in basic mode."""
ROUTE_FEATURES = ("d_merge", "d_diverge")
"""Route columns (``cfg.route_features``): distances to the two deadlines."""
SEGMENTS = ("on_ramp", "merge", "main", "diverge", "downstream")
"""Road segments of feature R, upstream to downstream (id = index)."""

_TABLE_FEATURES = (*L_FEATURES, "a_L")  # multilevel per-slot table columns
_N_TABLE = len(_TABLE_FEATURES)
_F_COLUMNS = [_TABLE_FEATURES.index(name) for name in F_FEATURES]


def feature_names(
    graph: str, route_features: bool = False
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Column names of ``(nodes_L, nodes_F)`` for a graph mode.

    Args:
        graph: ``"multilevel"`` or ``"basic"``.
        route_features: Whether the :data:`ROUTE_FEATURES` are added.

    Raises:
        ValueError: For a mode other than ``"multilevel"`` or ``"basic"``.
    """
    route = ROUTE_FEATURES if route_features else ()
    if graph == "multilevel":
        return (*L_FEATURES, *route), (*F_FEATURES[:-1], *route, F_FEATURES[-1])
    if graph == "basic":
        return (*BASIC_FEATURES, *route), (*BASIC_FEATURES, *route)
    raise ValueError(f"graph={graph!r}: allowed values are ('multilevel', 'basic')")


def observation_spaces(cfg: RampConfig) -> dict[str, spaces.Space]:
    """Spaces of the graph keys that :func:`build_observation` returns.

    The env adds ``ego`` or ``cav_mask`` to these.
    """
    n = cfg.max_vehicles
    f_l, f_f = (len(names) for names in feature_names(cfg.graph, cfg.route_features))
    return {
        "nodes_L": spaces.Box(-1.0, 1.0, (n, f_l), np.float32),
        "adj_L": spaces.Box(0.0, 1.0, (n, n), np.float32),
        "nodes_F": spaces.Box(-1.0, 1.0, (n, f_f), np.float32),
        "adj_F": spaces.Box(0.0, 1.0, (n, n), np.float32),
        "node_mask": spaces.Box(0, 1, (n,), np.int8),
    }


def node_slots(state: TrafficState, n_cavs: int) -> np.ndarray:
    """Vehicle slot of each graph node, −1 where the node holds no vehicle.

    Args:
        state: The traffic state (N slots, the first ``n_cavs`` CAV slots).
        n_cavs: M, the number of CAV slots.

    Returns:
        [N] int64: node ``i < M`` is CAV slot ``i`` (−1 while absent); then the
        active HVs by position ``x`` (ties by lane, then uid); then −1.
    """
    order = np.full(len(state.x), -1, dtype=np.int64)
    order[:n_cavs] = np.where(state.active[:n_cavs], np.arange(n_cavs), -1)
    hv_active = state.active[n_cavs:]
    key = np.where(hv_active, state.x[n_cavs:], np.inf)  # absent HVs sort last
    hv = np.lexsort((state.uid[n_cavs:], state.lane[n_cavs:], key))
    n_hv = np.count_nonzero(hv_active)
    order[n_cavs : n_cavs + n_hv] = hv[:n_hv] + n_cavs
    return order


def road_segment(x: np.ndarray, cfg: RampConfig) -> np.ndarray:
    """Index into :data:`SEGMENTS` of longitudinal positions ``x`` [m]."""
    bounds = [cfg.merge_start, cfg.merge_end, cfg.diverge_start, cfg.diverge_end]
    return np.searchsorted(bounds, x, side="right")


def build_observation(
    state: TrafficState,
    occupancy: LaneOccupancy,
    last_lane_command: np.ndarray,
    cfg: RampConfig,
    kappa: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Graph observation of the whole traffic state.

    Args:
        state: The traffic state.
        occupancy: Lane occupancy of ``state``.
        last_lane_command: [M] latest lane command a_L of each CAV in the
            paper's convention (−1 left, 0 keep, +1 right).
        cfg: Scenario configuration; ``cfg.graph`` picks the mode and
            ``cfg.graph_params`` holds the thresholds.
        kappa: [N, 6] κ of every slot, as :func:`safety_coefficients` returns;
            computed here when None (pass it to share it with the rewards).

    Returns:
        ``nodes_L`` [N, F_L], ``adj_L`` [N, N], ``nodes_F`` [N, F_F],
        ``adj_F`` [N, N] float32 and ``node_mask`` [N] int8.
    """
    m, n = cfg.n_cavs, len(state.x)
    if kappa is None:
        kappa = safety_coefficients(state, occupancy, cfg)
    slots = node_slots(state, m)
    present = slots >= 0
    # Per-slot feature table with a zero row at index -1: gathering it by
    # ``slots`` orders the nodes and zeroes the absent ones in one step.
    basic = cfg.graph == "basic"
    table = np.zeros((n + 1, len(BASIC_FEATURES) if basic else _N_TABLE), np.float32)
    rows = table[:n]
    rows[:, 0] = state.speed / cfg.speed_limit
    lane_pos = state.lane_position / FAST_LANE
    y = state.x / cfg.road_length
    if basic:
        rows[:, 1] = lane_pos
        rows[:, 2] = y
        rows[:, 3] = road_segment(state.x, cfg) / (len(SEGMENTS) - 1)
        rows[:, 4] = state.reference_lane / FAST_LANE
        rows[:m, 5] = 1.0
        rows[:, 6:] = kappa
    else:
        rows[:, 1] = y
        rows[:, 2] = lane_pos
        rows[:, 3:9] = kappa
        rows[:m, 9] = 1.0
        rows[:m, 10] = last_lane_command
    np.clip(table, -1.0, 1.0, out=table)
    nodes = table[slots]
    route = _route_columns(state, slots, cfg) if cfg.route_features else None

    s = np.maximum(slots, 0)
    rel = _CavRelations(
        state.x[s], state.speed[s], state.lane[s], state.target_lane[s], present, m
    )
    g = cfg.graph_params
    if basic:
        adj_l = rel.adjacency((rel.same | rel.adjacent) & (rel.dx < g.basic_distance))
        if route is not None:
            nodes = np.concatenate([nodes, route], axis=1)
        nodes_l, nodes_f, adj_f = nodes, nodes.copy(), adj_l.copy()
    else:
        nodes_l, nodes_f = nodes[:, : len(L_FEATURES)], nodes[:, _F_COLUMNS]
        if route is not None:
            nodes_l = np.concatenate([nodes_l, route], axis=1)
            nodes_f = np.concatenate([nodes_f[:, :-1], route, nodes_f[:, -1:]], 1)
        adj_l = rel.adjacency(rel.lane_weights(g))
        adj_f = rel.adjacency(rel.follow_weights(g))
    return {
        "nodes_L": np.ascontiguousarray(nodes_l),
        "adj_L": adj_l,
        "nodes_F": np.ascontiguousarray(nodes_f),
        "adj_F": adj_f,
        "node_mask": present.astype(np.int8),
    }


def _route_columns(
    state: TrafficState, slots: np.ndarray, cfg: RampConfig
) -> np.ndarray:
    """[N, 2] float32 :data:`ROUTE_FEATURES` per node (0 for HVs and padding)."""
    m = cfg.n_cavs
    x = state.x[:m]
    table = np.zeros((len(state.x) + 1, len(ROUTE_FEATURES)), np.float32)
    table[:m, 0] = (cfg.merge_end - x) / cfg.route_feature_scale
    table[:m, 1] = (cfg.diverge_end - x) / cfg.route_feature_scale
    if cfg.route_deadlines_ahead_only:
        table[:m][table[:m] < 0.0] = 1.0
    np.clip(table, -1.0, 1.0, out=table)
    return table[np.where(slots < m, slots, -1)]


class _CavRelations:
    """Pairwise relations of the M CAV rows to all N nodes ([M, N] arrays).

    Each node's occupied lanes are a bit mask (bit ``lane + 1``), zero for an
    absent node, so two nodes share a lane when their masks intersect and sit
    on adjacent lanes when one mask meets the other shifted by one lane. The
    diagonal (a CAV and itself) is overwritten by the self-loops.

    Attributes:
        dx: Longitudinal centre distance Δd [m].
        dv: Speed difference |v_i − v_j| [m/s].
        same: The pair shares an occupied lane.
        adjacent: Some occupied lane of one is next to one of the other.
    """

    def __init__(
        self,
        x: np.ndarray,
        speed: np.ndarray,
        lane: np.ndarray,
        target: np.ndarray,
        present: np.ndarray,
        m: int,
    ) -> None:
        self.m = m
        self.present = present
        mask = ((1 << (lane + 1)) | (1 << (target + 1))) * present
        beside = (mask << 1) | (mask >> 1)
        self.dx = np.abs(x[:m, None] - x)
        self.dv = np.abs(speed[:m, None] - speed)
        self.same = (mask[:m, None] & mask) != 0
        self.adjacent = (mask[:m, None] & beside) != 0

    def lane_weights(self, g: GraphConfig) -> np.ndarray:
        """L weights: LC (HV on an adjacent lane) and CC (CAV, same/adjacent)."""
        edge = self.adjacent.copy()
        edge[:, : self.m] |= self.same[:, : self.m]
        return np.maximum(0.0, 1.0 - self.dx / g.lc_distance) * edge

    def follow_weights(self, g: GraphConfig) -> np.ndarray:
        """F weights: FL (HV) and CC (CAV) edges on the same lane."""
        dv = np.maximum(self.dv, g.min_speed_diff)
        inside = (self.dx < g.fl_distance) | (dv >= g.speed_diff_threshold)
        weight = np.exp(-self.dx / g.lambda_d - g.lambda_v / dv)
        return weight * (self.same & inside)

    def adjacency(self, cav_rows: np.ndarray) -> np.ndarray:
        """[N, N] float32 adjacency: ``cav_rows`` on rows 0..M-1, self-loops."""
        n = len(self.present)
        adj = np.zeros((n, n), dtype=np.float32)
        adj[: self.m] = cav_rows
        adj.flat[:: n + 1] = self.present
        return adj
