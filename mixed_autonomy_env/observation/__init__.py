"""Graph observations of the traffic state (docs/environment.md § Observation space).

- :func:`build_observation`: node features, adjacencies and node mask of the L
  and F graphs; :func:`node_slots` gives the vehicle slot behind each node.
- :func:`safety_coefficients`: κ_1..κ_6 of every vehicle, shared with the rewards.
- :class:`GraphConfig`: thresholds and weight constants of the edges.
"""

from mixed_autonomy_env.observation.config import GraphConfig
from mixed_autonomy_env.observation.graph import (
    BASIC_FEATURES,
    F_FEATURES,
    L_FEATURES,
    ROUTE_FEATURES,
    SEGMENTS,
    build_observation,
    feature_names,
    node_slots,
    observation_spaces,
    road_segment,
)
from mixed_autonomy_env.observation.safety import (
    NEIGHBOURS,
    SafetyDistanceParams,
    neighbour_slots,
    safety_coefficient,
    safety_coefficients,
    safety_distance,
)

__all__ = [
    "BASIC_FEATURES",
    "F_FEATURES",
    "L_FEATURES",
    "NEIGHBOURS",
    "ROUTE_FEATURES",
    "SEGMENTS",
    "GraphConfig",
    "SafetyDistanceParams",
    "build_observation",
    "feature_names",
    "neighbour_slots",
    "node_slots",
    "observation_spaces",
    "road_segment",
    "safety_coefficient",
    "safety_coefficients",
    "safety_distance",
]
