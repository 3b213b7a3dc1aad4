"""Frozen, validated configuration of the MixedAutonomyRamp scenario.

:class:`RampConfig` is the single source of defaults (paper Table I).
Nested parts: :class:`GraphConfig` (graph thresholds) and
:class:`RewardConfig` (every reward constant). :func:`make_config`
converts a plain mapping strictly: an unknown key or an out-of-range value raises
:class:`ValueError` naming the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar

import numpy as np

GRAPH_MODES = ("multilevel", "basic")
N_MAIN_LANES = 3  # the paper's three-lane highway; lane 0 slow ... lane 2 fast

# All config dataclasses live in this module, which imports nothing else of the
# package: every other module may import it without an import cycle.


@dataclass(frozen=True)
class GraphConfig:
    """Edge thresholds and weight constants of the L and F graphs.

    Multilevel mode: an L edge weighs ``max(0, 1 − Δd/X)``; an F edge weighs
    ``exp(−Δd/λ_d − λ_v/Δv)`` where ``Δd < Y`` or ``Δv ≥ ΔV``, else 0, with
    ``Δv = max(|v_i − v_j|, min_speed_diff)``. Basic mode: binary edges within
    ``basic_distance``. Δd is the longitudinal centre distance.

    Attributes:
        lc_distance: X, the L-graph distance threshold [m].
        fl_distance: Y, the F-graph distance threshold [m].
        lambda_d: λ_d, distance scale of the F weight [m].
        lambda_v: λ_v, speed scale of the F weight [m/s].
        speed_diff_threshold: ΔV, the F-graph speed-difference threshold [m/s].
        min_speed_diff: Floor of Δv in the F weight, keeps λ_v/Δv finite [m/s].
        basic_distance: Threshold area of the basic (binary) graph [m].
    """

    lc_distance: float = 50.0
    fl_distance: float = 50.0
    lambda_d: float = 20.0
    lambda_v: float = 1.0
    speed_diff_threshold: float = 5.0
    min_speed_diff: float = 0.1
    basic_distance: float = 50.0

    def __post_init__(self) -> None:
        _to_python_scalars(self)
        for f in fields(self):
            _check_float(self, f.name, 0.0, math.inf, strict=True)


@dataclass(frozen=True)
class RewardConfig:
    """Every reward constant of both dimensions.

    "Per step" means per simulation step of ``cfg.dt`` seconds; the L terms are
    summed over the Δ steps of a decision.

    Attributes:
        c1: C1, base of the L safety term (> 1) [].
        lane_safety_weight: w_L, L safety penalty per adjacent-lane neighbour
            at κ = 1 [per step].
        fast_lane_reward: f1 paid for driving the whole fast-lane zone in the
            fast lane [per zone].
        fast_lane_zone: Length of the fast-lane zone after the entrance
            (``cfg.merge_start``) [m].
        slow_lane_reward: f2 paid for driving the whole slow-lane zone in the
            slow lane or on the deceleration lane [per zone].
        slow_lane_zone: Length of the slow-lane zone before the diverge point
            (``cfg.diverge_end``) [m].
        lane_change_penalty: w3 of f3, per lane change started within the
            window [per step].
        lane_change_window: Window of f3 [s].
        exit_bonus: L reward when the CAV exits [once].
        missed_exit_penalty: L penalty when it misses the exit [once].
        lane_crash_penalty: L penalty when it crashes [once].
        lane_timeout_penalty: L penalty when it is still driving at the time
            limit [once]; the paper has none (0).
        guard_refusal_penalty: L penalty per lane command the lane-change
            guard refuses (``RampConfig.cav_safe_braking``) [per refusal]; 0
            (the paper has no guard) leaves a refused command free, so the L
            learner need not judge the gap itself. Needs the guard on.
        c2: C2, base of the F safety term (> 1) [].
        follow_safety_weight: w_F, F safety penalty per same-lane neighbour at
            κ = 1 [per step].
        lane_speed_ranges: Legal (low, high) speed per main lane 0, 1, 2 [m/s];
            the auxiliary lane uses lane 0's.
        speed_reward: f4 inside the range at the highest legal speed [per step].
        speed_range_penalty: f4 penalty per m/s outside the range
            [per (m/s) per step].
        comfort_accel: |a| above which f5 penalises [m/s^2].
        comfort_penalty: w5 of f5 [per (m/s^2) per step].
        energy_penalty: w6 of f6 [per MJ].
        follow_crash_penalty: F penalty when the CAV crashes [once].
        follow_timeout_penalty: F penalty when it is still driving at the time
            limit [once]; the paper has none (0).
    """

    c1: float = 3.0
    lane_safety_weight: float = 0.02
    fast_lane_reward: float = 50.0
    fast_lane_zone: float = 450.0
    slow_lane_reward: float = 15.0
    slow_lane_zone: float = 300.0
    lane_change_penalty: float = 0.01
    lane_change_window: float = 5.0
    exit_bonus: float = 25.0
    missed_exit_penalty: float = 25.0
    lane_crash_penalty: float = 50.0
    lane_timeout_penalty: float = 0.0
    guard_refusal_penalty: float = 0.0
    c2: float = 3.0
    follow_safety_weight: float = 0.25
    lane_speed_ranges: tuple[tuple[float, float], ...] = (
        (10.0, 20.0),
        (15.0, 27.0),
        (20.0, 35.0),
    )
    speed_reward: float = 1.0
    speed_range_penalty: float = 0.03
    comfort_accel: float = 2.0
    comfort_penalty: float = 0.1
    energy_penalty: float = 10.0
    follow_crash_penalty: float = 50.0
    follow_timeout_penalty: float = 0.0

    def __post_init__(self) -> None:
        _to_python_scalars(self)
        positive = {"fast_lane_zone", "slow_lane_zone", "lane_change_window"}
        for f in fields(self):
            if f.name in ("c1", "c2"):
                _check_float(self, f.name, 1.0, math.inf, strict=True)
            elif f.name in positive:
                _check_float(self, f.name, 0.0, math.inf, strict=True)
            elif f.name != "lane_speed_ranges":
                _check_float(self, f.name, 0.0, math.inf)
        object.__setattr__(
            self, "lane_speed_ranges", _check_ranges(self.lane_speed_ranges)
        )


def _check_ranges(ranges: object) -> tuple[tuple[float, float], ...]:
    """Validate ``lane_speed_ranges`` and return it as a tuple of float pairs."""
    allowed = "3 pairs (low, high), one per main lane, with 0 ≤ low < high"
    try:
        pairs = tuple((float(lo), float(hi)) for lo, hi in ranges)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as err:
        raise ValueError(f"lane_speed_ranges={ranges!r}: allowed {allowed}") from err
    ok = len(pairs) == 3 and all(
        math.isfinite(hi) and 0.0 <= lo < hi for lo, hi in pairs
    )
    if not ok:
        raise ValueError(f"lane_speed_ranges={ranges!r}: allowed {allowed}")
    return pairs


CONFIG_FIELDS_ADDED_LATER: dict[str, Any] = {
    "route_deadlines_ahead_only": False,
    "route_feature_scale": 250.0,
    "deceleration_lane_locked": False,
}
"""``RampConfig`` fields added after benchmark folders began to record the
resolved config, each with the value the env before it behaved as: a
recorded config that lacks one was run at that value."""


@dataclass(frozen=True)
class RampConfig:
    """Scenario, vehicles, timing and sub-configs of the on/off-ramp highway.

    Positions are longitudinal coordinates along the main road [m], measured
    from its upstream end. The on-ramp and off-ramp both sit right of lane 0.

    Attributes:
        n_cavs: Number of CAVs M per episode (agents ``cav_0`` ...).
        max_vehicles: Most vehicles present at once, N: the graph size.
        hv_flows: HV Poisson inflow per main lane 0, 1, 2 [veh/h].
        hv_lane_speeds: HV initial and desired speed per main lane [m/s].
        hv_speed_jitter: Half-width of the uniform per-HV jitter added to the
            desired speed [m/s].
        road_length: Length of the main road [m].
        merge_start: Where the acceleration lane starts beside lane 0 [m];
            CAVs appear at 0 on the on-ramp and may merge from here on.
        merge_end: End of the acceleration lane [m]; an unmerged CAV crashes.
        diverge_start: Start of the deceleration lane to the off-ramp [m].
        diverge_end: The diverge point [m]: a CAV on the deceleration lane has
            exited here, one on the main road has missed its exit.
        lane_width: Lane width [m] (highway-env's default).
        vehicle_length: Body length of every vehicle [m].
        speed_limit: Longitudinal speed limit for everyone [m/s].
        cav_initial_speed: Speed of a CAV when it appears [m/s].
        cav_accel_min: a_dec, the strongest commanded deceleration [m/s^2].
        cav_accel_max: a_acc, the strongest commanded acceleration [m/s^2].
        cav_spawn_window: CAVs 1.. appear uniformly within this time [s];
            CAV 0 appears at t = 0.
        lane_change_duration: Time a lane change takes [s].
        cav_safe_braking: ``None`` (the paper): a CAV lane command starts a
            change whenever the road allows it. A number b: it starts only if
            no vehicle in the target lane is within reach, i.e. toward the new
            leader and from the new follower the gap left after one step at
            the current closing speed is positive and braking of at most b
            [m/s^2] cancels that closing speed within it; a refused command is
            reported as ``lane_command_ignored``.
        deceleration_lane_locked: False (the paper): a CAV on the deceleration
            lane may change back to lane 0 before the diverge end. True: it
            cannot, as if a solid line ran along the lane; such a command is
            reported as ``lane_command_ignored``. Not in the paper.
        dt: Simulation (F-dimension) time step [s].
        lane_decision_interval: Δ, steps between lane decisions of a CAV.
        episode_seconds: Time limit of an episode [s].
        graph: Observation graph mode, ``"multilevel"`` or ``"basic"``.
        route_features: Add each CAV's distances to the acceleration-lane end
            and to the diverge point to the node features (on by default; not
            in the paper, whose state is ``route_features=False``).
        route_deadlines_ahead_only: A route feature whose deadline is behind
            the CAV (the acceleration-lane end, once past it) reads 1, "none
            ahead", like a deadline farther than its scale (the default);
            False keeps the negative distance, clipped to −1, which on the
            deceleration lane reads as a CAV beyond the acceleration lane's
            end (the v0.3 features).
        route_feature_scale: Distance that a route feature of 1 stands for;
            a deadline farther ahead reads 1 [m] (500 by default, so that
            d_diverge falls along the stretch where a CAV leaves the fast
            lane; the v0.3 features used 250).
        record_trajectories: Keep every vehicle's (t, x, lane, v) history.
        graph_params: Graph thresholds and weight constants.
        reward: Every reward constant.
    """

    n_cavs: int = 5
    max_vehicles: int = 50
    hv_flows: tuple[float, float, float] = (360.0, 720.0, 720.0)
    hv_lane_speeds: tuple[float, float, float] = (12.0, 18.0, 22.0)
    hv_speed_jitter: float = 1.0
    road_length: float = 1000.0
    merge_start: float = 60.0
    merge_end: float = 260.0
    diverge_start: float = 750.0
    diverge_end: float = 900.0
    lane_width: float = 4.0
    vehicle_length: float = 5.0
    speed_limit: float = 35.0
    cav_initial_speed: float = 15.0
    cav_accel_min: float = -5.0
    cav_accel_max: float = 3.0
    cav_spawn_window: float = 50.0
    lane_change_duration: float = 2.5
    cav_safe_braking: float | None = None
    deceleration_lane_locked: bool = False
    dt: float = 0.1
    lane_decision_interval: int = 5
    episode_seconds: float = 150.0
    graph: str = "multilevel"
    route_features: bool = True
    route_deadlines_ahead_only: bool = True
    route_feature_scale: float = 500.0
    record_trajectories: bool = False
    graph_params: GraphConfig = field(default_factory=GraphConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        _to_python_scalars(self)
        _check_float(self, "speed_limit", 1.0, 100.0)
        _check_float(self, "dt", 0.0, 1.0, strict=True)
        _check_float(self, "episode_seconds", self.dt, 1e5)
        _check_int(self, "n_cavs", 1, None)
        _check_int(self, "max_vehicles", self.n_cavs, None, "≥ n_cavs")
        _check_triple(self, "hv_flows", 0.0, 20000.0)
        _check_triple(self, "hv_lane_speeds", 1.0, self.speed_limit)
        _check_float(self, "hv_speed_jitter", 0.0, min(self.hv_lane_speeds) / 2)
        _check_float(self, "road_length", 100.0, 1e5)
        _check_float(self, "merge_start", 0.0, self.road_length)
        _check_float(self, "merge_end", self.merge_start, self.road_length, strict=True)
        _check_float(self, "diverge_start", self.merge_end, self.road_length)
        _check_float(
            self, "diverge_end", self.diverge_start, self.road_length, strict=True
        )
        _check_float(self, "lane_width", 2.0, 6.0)
        _check_float(self, "vehicle_length", 1.0, 20.0)
        _check_float(self, "cav_initial_speed", 0.0, self.speed_limit)
        _check_float(self, "cav_accel_min", -20.0, 0.0, strict=True)
        _check_float(self, "cav_accel_max", 0.0, 20.0, strict=True)
        _check_float(self, "cav_spawn_window", 0.0, self.episode_seconds)
        _check_float(
            self, "lane_change_duration", self.dt, 10.0, note="between dt and 10"
        )
        if self.cav_safe_braking is not None:
            _check_float(self, "cav_safe_braking", 0.0, 20.0, strict=True)
        _check_int(self, "lane_decision_interval", 1, None)
        _check_float(self, "route_feature_scale", 1.0, 1e5)
        if self.graph not in GRAPH_MODES:
            raise ValueError(f"graph={self.graph!r}: allowed values are {GRAPH_MODES}")
        for name in (
            "deceleration_lane_locked",
            "route_features",
            "route_deadlines_ahead_only",
            "record_trajectories",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}={getattr(self, name)!r}: must be a bool")
        for name, cls in (("graph_params", GraphConfig), ("reward", RewardConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__} or a mapping")
        if self.reward.guard_refusal_penalty and self.cav_safe_braking is None:
            raise ValueError(
                f"reward.guard_refusal_penalty={self.reward.guard_refusal_penalty} "
                "charges the lane commands the lane-change guard refuses, and the "
                "guard is off: set cav_safe_braking too"
            )

    @property
    def n_steps(self) -> int:
        """Steps of a full episode (truncation) []."""
        return int(round(self.episode_seconds / self.dt))


C = TypeVar("C")


def from_mapping(cls: type[C], values: Mapping[str, Any]) -> C:
    """Build the frozen dataclass ``cls`` from a mapping, strictly.

    Nested dataclass fields accept a mapping too. Lists become tuples.

    Raises:
        ValueError: On an unknown key (the message lists the valid ones) or a
            value the dataclass rejects.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(
            f"unknown {cls.__name__} key(s) {unknown}; valid keys: {sorted(fields)}"
        )
    kwargs = {}
    for key, value in values.items():
        default = fields[key].default_factory  # type: ignore[misc]
        nested = default if dataclasses.is_dataclass(default) else None
        if nested is not None and isinstance(value, Mapping):
            value = from_mapping(nested, value)
        elif isinstance(value, list | np.ndarray):
            value = tuple(value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except TypeError as err:  # e.g. a string where a number belongs
        raise ValueError(f"bad {cls.__name__} value: {err}") from err


def make_config(config: RampConfig | Mapping[str, Any] | None) -> RampConfig:
    """Return a :class:`RampConfig` from ``None``, a config or a mapping."""
    if config is None:
        return RampConfig()
    if isinstance(config, RampConfig):
        return config
    if isinstance(config, Mapping):
        return from_mapping(RampConfig, config)
    raise ValueError(
        f"config must be a RampConfig, a mapping or None, not {type(config).__name__}"
    )


def _python_scalar(value: Any) -> Any:
    """``value`` with NumPy scalars (also inside tuples) as Python scalars.

    ``np.int64(3)`` becomes ``3``, ``np.float32(0.5)`` ``0.5``, ``np.bool_``
    a ``bool``; a 0-d array is treated as its scalar and an array of higher
    rank as a (nested) tuple, as a list is. Everything else is
    returned unchanged, for the checks to accept or reject.
    """
    if isinstance(value, np.ndarray):
        if value.ndim > 0:
            return tuple(_python_scalar(v) for v in value)
        value = value[()]
    if isinstance(value, np.generic) and value.dtype.kind in "biuf":
        return value.item()
    if isinstance(value, tuple):
        return tuple(_python_scalar(v) for v in value)
    return value


def _to_python_scalars(cfg: Any) -> None:
    """Replace NumPy scalar field values of the frozen ``cfg`` by Python ones.

    So ``n_cavs=np.int64(3)`` is accepted wherever ``n_cavs=3`` is, and the
    stored config holds plain Python values (equal, hashable, printable).
    """
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        converted = _python_scalar(value)
        if converted is not value:
            object.__setattr__(cfg, f.name, converted)


def _range_text(low: float | None, high: float | None, strict: bool) -> str:
    left = "(" if strict else "["
    return f"{left}{low}, {high if high is not None else 'inf'}]"


def _check_float(
    cfg: Any,
    name: str,
    low: float,
    high: float,
    *,
    strict: bool = False,
    note: str | None = None,
) -> None:
    """Raise unless ``low <= value <= high`` (``low < value`` if ``strict``)."""
    value = getattr(cfg, name)
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and value <= high
    ok = ok and (value > low if strict else value >= low)
    if not ok:
        allowed = note or _range_text(low, high, strict)
        raise ValueError(f"{name}={value!r} is out of range: allowed {allowed}")


def _check_int(
    cfg: Any, name: str, low: int, high: int | None, note: str | None = None
) -> None:
    """Raise unless the field is an int within ``[low, high]``."""
    value = getattr(cfg, name)
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
    ok = ok and (high is None or value <= high)
    if not ok:
        allowed = note or f"an integer in {_range_text(low, high, False)}"
        raise ValueError(f"{name}={value!r} is out of range: allowed {allowed}")


def _check_triple(cfg: Any, name: str, low: float, high: float) -> None:
    """Raise unless the field holds one value in ``[low, high]`` per main lane."""
    value = getattr(cfg, name)
    ok = isinstance(value, tuple) and len(value) == N_MAIN_LANES
    ok = ok and all(
        isinstance(v, int | float) and math.isfinite(v) and low <= v <= high
        for v in value
    )
    if not ok:
        raise ValueError(
            f"{name}={value!r}: allowed {N_MAIN_LANES} numbers (lanes 0, 1, 2), "
            f"each in [{low}, {high}]"
        )
