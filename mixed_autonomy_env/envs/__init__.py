"""The RL APIs over the simulator: PettingZoo parallel (also fixed-agent), gymnasium."""

from mixed_autonomy_env.envs.fixed import FixedAgentParallelEnv
from mixed_autonomy_env.envs.gym_env import MixedAutonomyRampEnv
from mixed_autonomy_env.envs.parallel import MixedAutonomyRampParallelEnv

__all__ = [
    "FixedAgentParallelEnv",
    "MixedAutonomyRampEnv",
    "MixedAutonomyRampParallelEnv",
]
