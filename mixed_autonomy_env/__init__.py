"""MixedAutonomyRamp: CAVs among IDM/MOBIL human drivers on an on/off-ramp highway.

Importing the package registers ``"MixedAutonomyRamp-v0"`` with gymnasium (once;
importing again is harmless)::

    import gymnasium, mixed_autonomy_env
    env = gymnasium.make("MixedAutonomyRamp-v0", config={"graph": "multilevel"})
    penv = mixed_autonomy_env.parallel_env(config=None, render_mode=None)

Layout: :mod:`~mixed_autonomy_env.sim` (traffic simulation core),
:mod:`~mixed_autonomy_env.observation` (dual graphs), :mod:`.rewards`,
:mod:`.metrics`, :mod:`~mixed_autonomy_env.envs` (the two APIs),
:mod:`.rendering`, :mod:`.scripted` (rule-based drivers).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium

from mixed_autonomy_env.config import GraphConfig, RampConfig, RewardConfig, make_config
from mixed_autonomy_env.envs import (
    FixedAgentParallelEnv,
    MixedAutonomyRampEnv,
    MixedAutonomyRampParallelEnv,
)

__version__ = "0.3.0"
"""Package version (the agents and the benchmark report the same)."""

ENV_ID = "MixedAutonomyRamp-v0"

__all__ = [
    "ENV_ID",
    "FixedAgentParallelEnv",
    "__version__",
    "GraphConfig",
    "MixedAutonomyRampEnv",
    "MixedAutonomyRampParallelEnv",
    "RampConfig",
    "RewardConfig",
    "make_config",
    "parallel_env",
]


def parallel_env(
    config: RampConfig | Mapping[str, Any] | None = None,
    render_mode: str | None = None,
    fixed_agents: bool = False,
) -> MixedAutonomyRampParallelEnv:
    """The PettingZoo parallel env (one agent per CAV).

    Args:
        config: A :class:`RampConfig`, a mapping of its fields, or None.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
        fixed_agents: Every ``cav_i`` is an agent from ``reset`` to the end,
            padded while its CAV is not on the road
            (:class:`~mixed_autonomy_env.envs.fixed.FixedAgentParallelEnv`);
            by default agents join when their CAV appears and leave when its
            trip ends.

    Raises:
        ValueError: If ``fixed_agents`` is not a bool.
    """
    if not isinstance(fixed_agents, bool):
        raise ValueError(f"fixed_agents={fixed_agents!r}: must be a bool")
    if fixed_agents:
        return FixedAgentParallelEnv(config=config, render_mode=render_mode)
    return MixedAutonomyRampParallelEnv(config=config, render_mode=render_mode)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="mixed_autonomy_env.envs.gym_env:MixedAutonomyRampEnv",
        disable_env_checker=False,
    )
