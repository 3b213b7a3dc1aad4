"""PAH-GRL agents for ``mixed_autonomy_env``, with SB3's calling conventions.

>>> import hierarchical_agents as ha
>>> env = ha.make_env(ha.algorithm_env_config("PAH-MLGAT"))      # doctest: +SKIP
>>> model = ha.make_algorithm("PAH-MLGAT", env, seed=0)          # doctest: +SKIP
>>> model.learn(total_timesteps=15_000)                          # doctest: +SKIP
>>> model.save("pah_mlgat.zip")                                  # doctest: +SKIP
>>> model = ha.PAH.load("pah_mlgat.zip", env=env)                # doctest: +SKIP
>>> action, state = model.predict(obs, state)                    # doctest: +SKIP
"""

from __future__ import annotations

try:
    import torch  # noqa: F401  (checked first for the hint below)
except ModuleNotFoundError as err:  # pragma: no cover - exercised in a subprocess
    raise ModuleNotFoundError(
        "hierarchical_agents needs the `agents` extra (torch, torch-geometric, "
        "stable-baselines3): pip install 'mixed-autonomy-grl[agents]'",
        name=err.name,
    ) from err

from hierarchical_agents.adapter import make_env
from hierarchical_agents.base import CAVAlgorithm
from hierarchical_agents.buffers import GraphReplayBuffer, GraphReplaySamples
from hierarchical_agents.callbacks import ProgressBarCallback
from hierarchical_agents.d3qn import D3QN
from hierarchical_agents.evaluation import evaluate
from hierarchical_agents.extractors import (
    GCNExtractor,
    MGATExtractor,
    MLMGATExtractor,
    MLPExtractor,
)
from hierarchical_agents.gddqn import GDDQN
from hierarchical_agents.gdpg import GDPG
from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams
from hierarchical_agents.layers import RowGATConv, RowGCNConv
from hierarchical_agents.pah import PAH
from hierarchical_agents.registry import (
    ALGORITHMS,
    algorithm_env_config,
    load_algorithm,
    make_algorithm,
)
from hierarchical_agents.schedules import ExponentialSchedule
from mixed_autonomy_env import __version__

__all__ = [
    "ALGORITHMS",
    "__version__",
    "CAVAlgorithm",
    "D3QN",
    "DDPGHyperparams",
    "DQNHyperparams",
    "ExponentialSchedule",
    "GCNExtractor",
    "GDDQN",
    "GDPG",
    "GraphReplayBuffer",
    "GraphReplaySamples",
    "MGATExtractor",
    "MLMGATExtractor",
    "MLPExtractor",
    "PAH",
    "ProgressBarCallback",
    "RowGATConv",
    "RowGCNConv",
    "algorithm_env_config",
    "evaluate",
    "load_algorithm",
    "make_algorithm",
    "make_env",
]
