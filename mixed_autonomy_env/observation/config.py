"""Thresholds and constants of the traffic graphs (eqs. weighted_L/F).

:class:`GraphConfig` is defined in :mod:`mixed_autonomy_env.config` with every
other config dataclass (that module imports nothing else of the package, so
nothing can form an import cycle through it); it is re-exported here.
"""

from mixed_autonomy_env.config import GraphConfig

__all__ = ["GraphConfig"]
