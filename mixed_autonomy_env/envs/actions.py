"""Action spaces of both APIs and strict validation of the actions.

See docs/environment.md § Action space.

A NaN or infinite acceleration, a lane value outside {0, 1, 2} or an action of
the wrong structure raises :class:`ValueError` saying what was expected; it is
never silently replaced. A finite acceleration outside [a_dec, a_acc] is clipped
by the simulator, as the Box bounds say.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from mixed_autonomy_env.config import RampConfig

N_LANE_ACTIONS = 3
"""Lane actions: 0 = left (toward the fast lane), 1 = keep, 2 = right."""
_KEYS = {"lane", "accel"}


def agent_action_space(cfg: RampConfig) -> spaces.Dict:
    """Per-agent action: ``Dict(lane=Discrete(3), accel=Box(a_dec, a_acc, (1,)))``."""
    return spaces.Dict(
        {
            "lane": spaces.Discrete(N_LANE_ACTIONS),
            "accel": spaces.Box(cfg.cav_accel_min, cfg.cav_accel_max, (1,), np.float32),
        }
    )


def joint_action_space(cfg: RampConfig) -> spaces.Dict:
    """Centralised action: ``lane=MultiDiscrete([3] * M)``, ``accel=Box(.., (M,))``."""
    m = cfg.n_cavs
    return spaces.Dict(
        {
            "lane": spaces.MultiDiscrete([N_LANE_ACTIONS] * m),
            "accel": spaces.Box(cfg.cav_accel_min, cfg.cav_accel_max, (m,), np.float32),
        }
    )


def _structure(action: Any, who: str) -> Mapping[str, Any]:
    if not isinstance(action, Mapping) or set(action) != _KEYS:
        raise ValueError(
            f"{who}: expected an action dict with keys 'lane' and 'accel', "
            f"got {action!r}"
        )
    return action


def _lanes(value: Any, shape: tuple[int, ...], who: str) -> np.ndarray:
    lane = np.asarray(value)
    ok = lane.shape == shape and lane.dtype.kind in "iuf"
    ok = ok and bool(np.all(np.isin(lane, np.arange(N_LANE_ACTIONS))))
    if not ok:
        raise ValueError(
            f"{who}: 'lane' must be integers in {{0, 1, 2}} of shape {shape} "
            f"(0 left, 1 keep, 2 right), got {value!r}"
        )
    return lane.astype(np.int64)


def _accels(value: Any, shape: tuple[int, ...], who: str) -> np.ndarray:
    try:
        accel = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{who}: 'accel' must be numbers, got {value!r}") from err
    if accel.shape != shape:
        raise ValueError(f"{who}: 'accel' must have shape {shape}, got {accel.shape}")
    if not np.isfinite(accel).all():
        raise ValueError(f"{who}: 'accel' must be finite [m/s^2], got {value!r}")
    return accel


def check_agent_action(action: Any, cfg: RampConfig, agent: str) -> tuple[int, float]:
    """Validate one agent's action; return ``(lane action, accel [m/s^2])``."""
    action = _structure(action, agent)
    lane_value = np.asarray(action["lane"])
    if lane_value.shape == (1,):
        lane_value = lane_value.reshape(())
    lane = _lanes(lane_value, (), agent)
    accel = _accels(action["accel"], (1,), agent)
    return int(lane), float(accel[0])


def check_joint_action(action: Any, cfg: RampConfig) -> tuple[np.ndarray, np.ndarray]:
    """Validate a centralised action; return lane actions [M] and accels [M]."""
    action = _structure(action, "action")
    m = cfg.n_cavs
    return _lanes(action["lane"], (m,), "action"), _accels(
        action["accel"], (m,), "action"
    )
