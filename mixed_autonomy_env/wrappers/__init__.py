"""Adapters for third-party RL clients (docs/interop.md).

gymnasium view (``gymnasium.make("MixedAutonomyRamp-v0")``):

- :class:`FlatObservation`: the Dict graph observation as one float32 ``Box``.
- :class:`BoxAction`, :class:`MultiDiscreteAction`, :class:`DiscreteAction`:
  the ``Dict(lane, accel)`` action as a space stock SB3 algorithms accept
  (PPO/SAC/TD3, PPO/A2C, DQN).
- :class:`NumericInfo`: numeric infos with fixed keys.
- :class:`RecordFrames`: an episode's frames, written as an animated GIF.

PettingZoo view (``mixed_autonomy_env.parallel_env(fixed_agents=True)``):

- :class:`ParallelAdapter`: all of the above per agent.

The mappings and their units are in each module's docstring.
"""

from mixed_autonomy_env.wrappers.actions import (
    BoxAction,
    BoxActionCodec,
    DiscreteAction,
    DiscreteActionCodec,
    MultiDiscreteAction,
    MultiDiscreteActionCodec,
    default_accels,
)
from mixed_autonomy_env.wrappers.flatten import FlatObservation, GraphFlattener
from mixed_autonomy_env.wrappers.info import NumericInfo, metric_names, numeric_info
from mixed_autonomy_env.wrappers.parallel import ParallelAdapter
from mixed_autonomy_env.wrappers.video import RecordFrames, check_video_path

__all__ = [
    "BoxAction",
    "BoxActionCodec",
    "DiscreteAction",
    "DiscreteActionCodec",
    "FlatObservation",
    "GraphFlattener",
    "MultiDiscreteAction",
    "MultiDiscreteActionCodec",
    "NumericInfo",
    "ParallelAdapter",
    "RecordFrames",
    "check_video_path",
    "default_accels",
    "metric_names",
    "numeric_info",
]
