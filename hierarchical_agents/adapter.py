"""The one place that knows the environment's observation and ``info`` contract.

Everything the learners read from ``mixed_autonomy_env`` (docs/environment.md) goes
through this module, so a change in the environment's keys or encodings is a
change here only.

Contract (centralised gymnasium view, ``N`` nodes, ``M`` CAV slots):

============== ================= ==============================================
key            shape             meaning
============== ================= ==============================================
``nodes_L``    [N, F_L] float32  lane-changing node features
``adj_L``      [N, N] float32    lane-changing adjacency, row i = what i receives
``nodes_F``    [N, F_F] float32  following node features
``adj_F``      [N, N] float32    following adjacency
``node_mask``  [N] int8          1 where a vehicle is present
``cav_mask``   [M] int8          1 where a CAV slot is on the road
============== ================= ==============================================

Nodes ``0..M-1`` are the CAV slots. Only CAV rows of the adjacencies have
neighbours (HV rows hold their self-loop only), which the graph layers exploit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hierarchical_agents.hyperparams import MASK_SCOPES

ENV_ID = "MixedAutonomyRamp-v0"
DIMENSIONS = ("L", "F")
NODE_MASK = "node_mask"
CAV_MASK = "cav_mask"

INFO_REWARD_L = "reward_L"
INFO_REWARD_F = "reward_F"
INFO_LANE_DECISION = "lane_decision"
INFO_LANE_ACTION_MASK = "lane_action_mask"
INFO_OUTCOME = "outcome"
INFO_DONE_SLOTS = "done_slots"
INFO_METRICS = "metrics"

#: Outcome strings that mean "still on the road" (anything else is final).
LIVE_OUTCOMES = frozenset({"", "pending", "driving", "none", "active"})
#: Final outcome that is a time-limit truncation: the learner bootstraps it.
TRUNCATED_OUTCOMES = frozenset({"timeout"})
#: Final outcome that is a collision (the F learner's own failure).
CRASHED_OUTCOMES = frozenset({"crashed"})

#: Lane action index of "keep": what the env runs in place of a lane command it
#: cannot (docs/environment.md), and the one command every lane mask allows.
LANE_KEEP_INDEX = 1

#: The env's a_L feature value for lane index 0, 1, 2 (0 → −1 left,
#: 1 → 0 keep, 2 → +1 right). Used to feed a fresh lane decision into F's nodes.
LANE_COMMAND_FEATURE = np.array([-1.0, 0.0, 1.0], dtype=np.float32)

#: ``info["lane_decision"]`` returned with an observation flags the slots whose
#: lane command the *next* step reads (``mixed_autonomy_env.envs.core``), and a
#: decision window's L reward is returned by the step that closes it (the last
#: step before the slot's next decision, or its final step). False: the L reward
#: returned by a decision step belongs to the transition that step opens. True
#: would credit it to the transition it closes (an env paying on decision steps).
L_REWARD_PAYS_PREVIOUS_COMMAND = False

DEFAULT_LANE_DECISION_INTERVAL = 5  # [steps]


def nodes_key(dimension: str) -> str:
    """Observation key of a dimension's node features."""
    _check_dimension(dimension)
    return f"nodes_{dimension}"


def adj_key(dimension: str) -> str:
    """Observation key of a dimension's adjacency."""
    _check_dimension(dimension)
    return f"adj_{dimension}"


def _check_dimension(dimension: str) -> None:
    if dimension not in DIMENSIONS:
        raise ValueError(f"dimension must be one of {DIMENSIONS}, got {dimension!r}")


def check_observation_space(observation_space: spaces.Space) -> spaces.Dict:
    """Check that a space follows the graph observation contract.

    Args:
        observation_space: the env's observation space.

    Returns:
        The same space, typed as a Dict.

    Raises:
        ValueError: if a key is missing or the shapes disagree.
    """
    needed = ("nodes_L", "adj_L", "nodes_F", "adj_F", NODE_MASK, CAV_MASK)
    if not isinstance(observation_space, spaces.Dict):
        raise ValueError(f"expected a Dict observation space, got {observation_space}")
    missing = [k for k in needed if k not in observation_space.spaces]
    if missing:
        raise ValueError(f"observation space lacks keys {missing}; needs {needed}")
    n = observation_space[NODE_MASK].shape[0]
    m = observation_space[CAV_MASK].shape[0]
    for d in DIMENSIONS:
        if observation_space[adj_key(d)].shape != (n, n):
            raise ValueError(f"{adj_key(d)} must have shape ({n}, {n})")
        if observation_space[nodes_key(d)].shape[0] != n:
            raise ValueError(f"{nodes_key(d)} must have {n} rows")
    if not 0 < m <= n:
        raise ValueError(f"cav_mask length {m} must be in 1..{n}")
    return observation_space


def graph_sizes(observation_space: spaces.Dict) -> tuple[int, int]:
    """Return (N nodes, M CAV slots) of an observation space."""
    return observation_space[NODE_MASK].shape[0], observation_space[CAV_MASK].shape[0]


def lane_command_column(observation_space: spaces.Dict) -> int | None:
    """Column of a_L in ``nodes_F``, or None where F carries no a_L.

    Multilevel mode (F_L != F_F) puts a_L last in F's features; basic
    mode gives L and F the same features, with no a_L.
    """
    f_l = observation_space["nodes_L"].shape[-1]
    f_f = observation_space["nodes_F"].shape[-1]
    return f_f - 1 if f_l != f_f else None


def accel_bounds(action_space: spaces.Dict) -> tuple[float, float]:
    """Return (a_dec, a_acc) [m/s²] of the centralised action space."""
    box = action_space["accel"]
    return float(box.low.min()), float(box.high.max())


def slot_outcomes(
    info: Mapping[str, Any], was_present: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Which CAV slots reached a final outcome in this step.

    Args:
        info: the step's info.
        was_present: [M] bool, slots on the road before the step.

    Returns:
        ``(terminal, truncated)``, each [M] bool: terminal outcomes (exited,
        missed_exit, crashed) end the slot's return; truncated ones (timeout)
        are bootstrapped.
    """
    outcome = _slot_outcome_names(info, was_present.shape[0])
    final = np.array([o not in LIVE_OUTCOMES for o in outcome], dtype=bool)
    if INFO_DONE_SLOTS in info:
        final |= np.asarray(info[INFO_DONE_SLOTS], dtype=bool)
    truncated = np.array([o in TRUNCATED_OUTCOMES for o in outcome], dtype=bool)
    final &= was_present
    return final & ~truncated, final & truncated


def slot_crashes(info: Mapping[str, Any], was_present: np.ndarray) -> np.ndarray:
    """[M] bool, the slots on the road before the step that crashed in it."""
    outcome = _slot_outcome_names(info, was_present.shape[0])
    crashed = np.array([o in CRASHED_OUTCOMES for o in outcome], dtype=bool)
    return crashed & was_present


def _slot_outcome_names(info: Mapping[str, Any], m: int) -> list[str]:
    """Each slot's outcome in this step as a string ("" where info has none)."""
    return [str(o) for o in info.get(INFO_OUTCOME, [""] * m)]


def slot_rewards(info: Mapping[str, Any], m: int) -> tuple[np.ndarray, np.ndarray]:
    """Return per-slot (reward_L, reward_F), each [M] float32."""
    r_l = np.asarray(info.get(INFO_REWARD_L, np.zeros(m)), dtype=np.float32)
    r_f = np.asarray(info.get(INFO_REWARD_F, np.zeros(m)), dtype=np.float32)
    return r_l, r_f


def lane_decisions(info: Mapping[str, Any], m: int) -> np.ndarray:
    """Return [M] bool: slots whose lane command the next step reads.

    ``info`` is the one returned with the observation the next action is
    chosen on (from ``reset`` or the previous ``step``).
    """
    return np.asarray(info.get(INFO_LANE_DECISION, np.zeros(m)), dtype=bool)


def lane_action_masks(
    info: Mapping[str, Any], m: int, scope: str = "road"
) -> np.ndarray:
    """Return [M, 3] bool: the lane commands each slot may be given next.

    ``info`` is the one returned with the observation the next action is
    chosen on; it must hold ``"lane_action_mask"``, the commands the road
    lets each slot run, which ``scope`` narrows (``checked_lane_action_mask``).

    Raises:
        ValueError: if the info has no mask of shape [M, 3].
    """
    if INFO_LANE_ACTION_MASK not in info:
        raise ValueError(
            f"info has no {INFO_LANE_ACTION_MASK!r}: action masking needs the "
            "env's lane action mask"
        )
    return checked_lane_action_mask(info[INFO_LANE_ACTION_MASK], m, scope)


def checked_lane_action_mask(mask: Any, m: int, scope: str = "road") -> np.ndarray:
    """``mask`` as [M, 3] bool with "keep" allowed in every row, scoped.

    Args:
        mask: the env's ``lane_action_mask``.
        m: CAV slots.
        scope: ``"road"``, the mask as it is; ``"keep_only"``, only its rows
            that allow nothing but "keep" (a lane change under way, the
            acceleration lane before the merge zone, a CAV off the road),
            every command allowed in the others
            (``DQNHyperparams.mask_scope``).

    Raises:
        ValueError: on another shape, a row that forbids "keep" or an
            unknown scope.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (m, 3) or not mask[:, LANE_KEEP_INDEX].all():
        raise ValueError(
            f"a lane action mask is [{m}, 3] bool with keep (column 1) allowed "
            f"everywhere; got {mask.tolist()}"
        )
    if scope not in MASK_SCOPES:
        raise ValueError(f"mask scope {scope!r}: allowed {sorted(MASK_SCOPES)}")
    if scope == "keep_only":
        return np.where(mask.sum(axis=1, keepdims=True) > 1, True, mask)
    return mask


def _env_config(env: gym.Env | None) -> Any:
    """The env's config object (``cfg`` or ``config``), or None."""
    if env is None:
        return None
    unwrapped = env.unwrapped
    for name in ("cfg", "config"):
        config = getattr(unwrapped, name, None)
        if config is not None:
            return config
    return None


def _config_value(env: gym.Env | None, key: str) -> Any:
    config = _env_config(env)
    if isinstance(config, Mapping):
        return config.get(key)
    return getattr(config, key, None)


def env_graph_mode(env: gym.Env) -> str | None:
    """The env's ``graph`` config value, or None where it cannot be read."""
    return _config_value(env, "graph")


def env_lane_decision_interval(env: gym.Env | None) -> int:
    """The env's Δ [steps] (``lane_decision_interval``), default 5."""
    value = _config_value(env, "lane_decision_interval")
    return int(value) if value is not None else DEFAULT_LANE_DECISION_INTERVAL


def make_env(config: Mapping[str, Any] | None = None, **kwargs: Any) -> gym.Env:
    """Build the centralised gymnasium env (imports ``mixed_autonomy_env``).

    Args:
        config: env config mapping.
        **kwargs: passed on to ``gymnasium.make`` (e.g. ``render_mode``).
    """
    import mixed_autonomy_env  # noqa: F401  (registers the id)

    return gym.make(ENV_ID, config=dict(config or {}), **kwargs)


class DecisionTracker:
    """Predicts which CAV slots the env reads a lane command from next.

    For ``predict`` calls made without the env's ``info["lane_decision"]``: a
    slot decides on the step it appears and every Δ steps after.

    Args:
        n_cavs: number of CAV slots M.
        interval: Δ [steps].
    """

    def __init__(self, n_cavs: int, interval: int) -> None:
        if interval < 1:
            raise ValueError(f"lane decision interval must be >= 1, got {interval}")
        self.interval = interval
        self._countdown = np.zeros(n_cavs, dtype=np.int64)
        self._present = np.zeros(n_cavs, dtype=bool)

    def reset(self) -> None:
        """Forget the episode: every slot seen next counts as just appeared."""
        self._countdown[:] = 0
        self._present[:] = False

    def expected(self, cav_mask: np.ndarray) -> np.ndarray:
        """[M] bool: slots expected to decide on the step taken from this obs."""
        present = np.asarray(cav_mask, dtype=bool)
        self._countdown[present & ~self._present] = 0
        self._present = present
        return present & (self._countdown == 0)

    def update(self, decided: np.ndarray) -> None:
        """Advance one step with the slots that decided on it."""
        self._countdown = np.where(
            decided, self.interval - 1, np.maximum(self._countdown - 1, 0)
        )


def with_lane_command(
    obs: Mapping[str, np.ndarray],
    lane: np.ndarray,
    slots: np.ndarray,
    column: int | None,
) -> dict[str, np.ndarray]:
    """Copy of ``obs`` with F's a_L feature of ``slots`` set to their new command.

    Args:
        obs: one (unbatched) observation.
        lane: [M] lane indices chosen by the L dimension.
        slots: [M] bool, the slots whose command the env reads this step.
        column: a_L column of ``nodes_F`` (None: F has no a_L, obs unchanged).
    """
    out = dict(obs)
    if column is None or not slots.any():
        return out
    nodes = np.array(obs["nodes_F"], dtype=np.float32, copy=True)
    m = lane.shape[0]
    nodes[:m, column] = np.where(slots, LANE_COMMAND_FEATURE[lane], nodes[:m, column])
    out["nodes_F"] = nodes
    return out
