"""The RL APIs over the simulator: PettingZoo parallel and gymnasium."""

from mixed_autonomy_env.envs.gym_env import MixedAutonomyRampEnv
from mixed_autonomy_env.envs.parallel import MixedAutonomyRampParallelEnv

__all__ = ["MixedAutonomyRampEnv", "MixedAutonomyRampParallelEnv"]
