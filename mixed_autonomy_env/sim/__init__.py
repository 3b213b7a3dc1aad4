"""The traffic simulation core: vehicle arrays, IDM/MOBIL, energy, the step."""

from mixed_autonomy_env.sim.energy import PowerModel
from mixed_autonomy_env.sim.idm import DriverParams
from mixed_autonomy_env.sim.lanes import LaneOccupancy
from mixed_autonomy_env.sim.simulator import (
    LANE_KEEP,
    LANE_LEFT,
    LANE_RIGHT,
    RampSimulator,
    StepReport,
)
from mixed_autonomy_env.sim.state import FINAL_OUTCOMES, Outcome, TrafficState

__all__ = [
    "FINAL_OUTCOMES",
    "LANE_KEEP",
    "LANE_LEFT",
    "LANE_RIGHT",
    "DriverParams",
    "LaneOccupancy",
    "Outcome",
    "PowerModel",
    "RampSimulator",
    "StepReport",
    "TrafficState",
]
