"""Road geometry of the on/off-ramp highway, built from highway-env's road classes.

The simulator itself is one-dimensional per lane (a longitudinal coordinate ``x``
along the main road and a lane number); this module maps that onto a
:class:`highway_env.road.road.RoadNetwork` so highway-env's renderer can draw it.

Lane numbering follows the paper: lane 0 is the slow lane next to the ramps,
lane 2 the fast lane; :data:`AUX_LANE` (-1) is the auxiliary lane right of lane 0,
which is the on-ramp and acceleration lane near the start and the deceleration
lane near the end. highway-env numbers lanes from the left (its y axis points
right of the direction of travel), so main lane ``k`` lies at ``y = (2 - k) * w``
and has highway-env lane id ``2 - k`` in its road segment (the auxiliary lane:
id 3), which keeps highway-env's side-lane logic (``RoadNetwork.side_lanes``)
right: the auxiliary lane is next to lane 0.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import LineType, SineLane, StraightLane
from highway_env.road.road import RoadNetwork

from mixed_autonomy_env.config import RampConfig

SLOW_LANE = 0
MIDDLE_LANE = 1
FAST_LANE = 2
AUX_LANE = -1
"""The acceleration lane (near the start) or deceleration lane (near the end)."""

# highway-env node names of the road parts, upstream to downstream.
MAIN_START = "main_start"
MERGE_START = "merge_start"
MERGE_END = "merge_end"
DIVERGE_START = "diverge_start"
DIVERGE_END = "diverge_end"
MAIN_END = "main_end"
RAMP_START = "ramp_start"
OFF_RAMP_END = "off_ramp_end"

RAMP_OFFSET = 8.0  # [m] lateral offset of the ramps' far ends from the aux lane


def highway_env_lane_id(lane: int) -> int:
    """highway-env lane id (within a road segment) of our lane number."""
    return FAST_LANE - lane


def lateral_position(lane: np.ndarray | float, lane_width: float) -> np.ndarray:
    """Lateral highway-env coordinate of a (possibly fractional) lane number [m]."""
    return (FAST_LANE - np.asarray(lane, dtype=float)) * lane_width


def aux_lane_exists(x: np.ndarray, cfg: RampConfig) -> np.ndarray:
    """Whether the auxiliary lane exists at longitudinal positions ``x`` [m]."""
    return ((x >= 0.0) & (x < cfg.merge_end)) | (
        (x >= cfg.diverge_start) & (x < cfg.diverge_end)
    )


def build_road_network(cfg: RampConfig) -> RoadNetwork:
    """Build the main road, on-ramp and off-ramp as a highway-env network.

    Main lanes are split at the merge and diverge points so that lane 0's right
    marking can be striped beside the auxiliary lanes and solid elsewhere.
    """
    net = RoadNetwork()
    w = cfg.lane_width
    c, s, n = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE
    limit = cfg.speed_limit
    cuts = [
        (MAIN_START, MERGE_START, 0.0, cfg.merge_start, False),
        (MERGE_START, MERGE_END, cfg.merge_start, cfg.merge_end, True),
        (MERGE_END, DIVERGE_START, cfg.merge_end, cfg.diverge_start, False),
        (DIVERGE_START, DIVERGE_END, cfg.diverge_start, cfg.diverge_end, True),
        (DIVERGE_END, MAIN_END, cfg.diverge_end, cfg.road_length, False),
    ]
    for start, end, x0, x1, beside_aux in cuts:
        for lane in range(FAST_LANE, SLOW_LANE - 1, -1):  # highway-env ids 0, 1, 2
            y = float(lateral_position(lane, w))
            left = c if lane == FAST_LANE else s
            right = (s if beside_aux else c) if lane == SLOW_LANE else n
            net.add_lane(
                start,
                end,
                StraightLane(
                    [x0, y], [x1, y], line_types=(left, right), speed_limit=limit
                ),
            )
    y_aux = float(lateral_position(AUX_LANE, w))
    amplitude = RAMP_OFFSET / 2
    on_ramp = SineLane(
        [0.0, y_aux + amplitude],
        [cfg.merge_start, y_aux + amplitude],
        amplitude=amplitude,
        pulsation=np.pi / max(cfg.merge_start, 1e-6),
        phase=np.pi / 2,
        line_types=(c, c),
        speed_limit=limit,
    )
    net.add_lane(RAMP_START, MERGE_START, on_ramp)
    accel_lane = StraightLane(
        [cfg.merge_start, y_aux],
        [cfg.merge_end, y_aux],
        line_types=(n, c),
        speed_limit=limit,
        forbidden=True,
    )
    net.add_lane(MERGE_START, MERGE_END, accel_lane)
    decel_lane = StraightLane(
        [cfg.diverge_start, y_aux],
        [cfg.diverge_end, y_aux],
        line_types=(n, c),
        speed_limit=limit,
    )
    net.add_lane(DIVERGE_START, DIVERGE_END, decel_lane)
    ramp_length = max(cfg.road_length - cfg.diverge_end, 1.0)
    off_ramp = SineLane(
        [cfg.diverge_end, y_aux + amplitude],
        [cfg.diverge_end + ramp_length, y_aux + amplitude],
        amplitude=amplitude,
        pulsation=np.pi / ramp_length,
        phase=-np.pi / 2,
        line_types=(c, c),
        speed_limit=limit,
    )
    net.add_lane(DIVERGE_END, OFF_RAMP_END, off_ramp)
    return net
