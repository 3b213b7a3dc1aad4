"""Numeric-only infos with the same keys on every return (TorchRL, RLlib, ...).

Some clients stack infos into tensors and fix the keys from the first info
(TorchRL's ``PettingZooWrapper``). :func:`numeric_info` rewrites one info of
either view (docs/environment.md § Info keys) as a flat dict of numbers or
numeric arrays whose keys never change within a config:

- ``reward_terms`` becomes ``reward_terms/L/<name>`` and
  ``reward_terms/F/<name>`` for every term of ``rewards.L_TERMS`` and
  ``rewards.F_TERMS`` (0 where the env returned none, e.g. after ``reset``).
- ``outcome`` becomes its :class:`~mixed_autonomy_env.sim.Outcome` code
  (0 pending, 1 driving, 2 exited, 3 missed_exit, 4 crashed, 5 timeout).
- The episode metrics become ``metrics/<name>`` on every return: 0.0 before
  the last step, the values of ``info["metrics"]`` on it (NaN where the env
  gives NaN, e.g. ``travel_time_exited`` when no CAV exited);
  ``metrics/final`` is 1.0 on the last step, else 0.0, and tells the two
  apart.
- Booleans stay booleans (``lane_decision``, ``padded``, ...); numbers and
  arrays keep their units ([m], [m/s], reward units).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.envs.views import METRICS_KEY
from mixed_autonomy_env.metrics import EpisodeMetrics
from mixed_autonomy_env.rewards import F_TERMS, L_TERMS
from mixed_autonomy_env.sim import Outcome

TERM_NAMES = tuple(f"L/{n}" for n in L_TERMS) + tuple(f"F/{n}" for n in F_TERMS)
"""Every ``reward_terms`` key, in order."""
_OUTCOME_CODES = {o.label: int(o) for o in Outcome}


def metric_names(cfg: RampConfig) -> tuple[str, ...]:
    """Keys of ``info["metrics"]`` under ``cfg``, in order."""
    return tuple(EpisodeMetrics(cfg).summary())


def numeric_info(info: Mapping[str, Any], metrics: tuple[str, ...]) -> dict:
    """The numeric, fixed-key version of one info (module docstring).

    Args:
        info: An info of either view (per agent, or per slot arrays).
        metrics: The metric names (:func:`metric_names`).

    Returns:
        A flat dict of Python numbers, bools or numeric NumPy arrays.

    Raises:
        ValueError: On a value that is neither numeric nor a known key.
    """
    out: dict[str, Any] = {}
    like = np.zeros_like(np.asarray(info.get("reward_F", 0.0), dtype=float))
    for key, value in info.items():
        if key == "reward_terms":
            for name in TERM_NAMES:
                out[f"reward_terms/{name}"] = _number(value.get(name, like))
        elif key == "outcome":
            codes = [_OUTCOME_CODES[v] for v in np.atleast_1d(np.asarray(value))]
            out[key] = codes[0] if isinstance(value, str) else np.array(codes)
        elif key != METRICS_KEY:
            out[key] = _number(value, key)
    final = info.get(METRICS_KEY)
    for name in metrics:
        out[f"{METRICS_KEY}/{name}"] = 0.0 if final is None else float(final[name])
    out[f"{METRICS_KEY}/final"] = 0.0 if final is None else 1.0
    return out


def _number(value: Any, key: str = "") -> Any:
    if isinstance(value, bool | int | float | np.number | np.bool_):
        return value
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        raise ValueError(f"info[{key!r}] = {value!r} is not numeric")
    return array.copy()


class NumericInfo(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """gymnasium wrapper: infos as :func:`numeric_info` makes them.

    Args:
        env: The gymnasium env (or a wrapper of it).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        self.metric_names = metric_names(env.unwrapped.cfg)

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset; the info is numeric."""
        obs, info = self.env.reset(**kwargs)
        return obs, numeric_info(info, self.metric_names)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Step; the info is numeric."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, numeric_info(info, self.metric_names)
