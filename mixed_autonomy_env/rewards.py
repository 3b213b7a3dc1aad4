"""Hierarchical rewards of the L and F dimensions (eqs. Lreward, Freward).

:func:`lane_reward_terms` and :func:`follow_reward_terms` are pure functions of
one simulation step: each returns a dict of per-CAV arrays [M], one per reward
term, and a dimension's reward is the sum of its terms (:func:`total`).
:class:`RewardTracker` applies them in an episode: it pays the F terms every
step and sums the L terms over a CAV's decision window of Δ steps, paying them
when the window closes (the next step decides, or the CAV's trip ends). Its
``reward_terms`` are keyed ``L/<name>`` and ``F/<name>`` and add up to the
rewards paid.

L terms (names in :data:`L_TERMS`):

- ``safety``: −w_L·Σ_j (C1^(κ_j+1) − 1)/(C1² − 1) over j = 2, 3, 5, 6 (the
  neighbours on the adjacent lanes); 0 with no risk, −w_L per neighbour at κ = 1.
- ``fast_lane`` (f1): in the fast lane within ``fast_lane_zone`` metres after
  the entrance (``cfg.merge_start``), ``fast_lane_reward`` per zone length
  driven, so driving the whole zone in the fast lane earns ``fast_lane_reward``
  whatever the speed.
- ``slow_lane`` (f2): likewise in the slow lane or on the deceleration lane
  within ``slow_lane_zone`` metres before the diverge point.
- ``lane_change`` (f3, comfort): −w3·(lane changes started in the last
  ``lane_change_window`` seconds), see :class:`LaneChangeHistory`.
- ``guard_refusal`` (not in the paper; 0 by default): −``guard_refusal_penalty``
  on the step the lane-change guard refuses the CAV's command.
- ``exit``, ``missed_exit``, ``crash``, ``timeout``: on the step the outcome
  becomes final (``timeout``: still driving at the time limit).

F terms (names in :data:`F_TERMS`):

- ``safety``: −w_F·Σ_j (C2^(κ_j+1) − 1)/(C2² − 1) over j = 1, 4 (front, rear).
- ``speed`` (f4): inside the range of the CAV's lane, ``speed_reward`` times
  (v − v_lo)/(v_hi − v_lo) with v_lo, v_hi the lowest and highest bounds of all
  ranges (so faster legal driving earns more); outside it,
  −``speed_range_penalty`` per m/s outside.
- ``comfort`` (f5): −w5·max(|a| − a_comfort, 0).
- ``energy`` (f6): −w6·E, E the step's tractive energy [MJ].
- ``crash``: on the step the CAV crashes; ``timeout``: at the time limit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mixed_autonomy_env.config import RewardConfig
from mixed_autonomy_env.road import FAST_LANE, SLOW_LANE
from mixed_autonomy_env.sim.state import Outcome

if TYPE_CHECKING:
    from mixed_autonomy_env.config import RampConfig
    from mixed_autonomy_env.sim.simulator import RampSimulator, StepReport
    from mixed_autonomy_env.sim.state import TrafficState

__all__ = [
    "F_TERMS",
    "L_TERMS",
    "LaneChangeHistory",
    "RewardConfig",
    "RewardTracker",
    "follow_reward_terms",
    "lane_reward_terms",
    "safety_penalty",
    "total",
]

L_TERMS = (
    "safety",
    "fast_lane",
    "slow_lane",
    "lane_change",
    "guard_refusal",
    "exit",
    "missed_exit",
    "crash",
    "timeout",
)
"""Names of the L-dimension reward terms (``L/<name>`` in ``reward_terms``)."""
F_TERMS = ("safety", "speed", "comfort", "energy", "crash", "timeout")
"""Names of the F-dimension reward terms (``F/<name>`` in ``reward_terms``)."""

LANE_SAFETY_NEIGHBOURS = (1, 2, 4, 5)
"""κ columns of the L safety term: left/right front and rear (j = 2, 3, 5, 6)."""
FOLLOW_SAFETY_NEIGHBOURS = (0, 3)
"""κ columns of the F safety term: front and rear (j = 1, 4)."""

_JOULES_PER_MJ = 1.0e6


class LaneChangeHistory:
    """Start times of each CAV's latest lane changes, for the comfort term f3.

    Args:
        n_cavs: M, the number of CAV slots.
        capacity: Lane changes remembered per CAV; counts saturate there. A
            lane change takes ``cfg.lane_change_duration`` and a command during
            one is ignored, so a 5 s window holds at most 3 with the defaults.
    """

    def __init__(self, n_cavs: int, capacity: int = 8) -> None:
        self.times = np.full((n_cavs, capacity), -np.inf)

    def reset(self) -> None:
        """Forget every lane change (start of an episode)."""
        self.times.fill(-np.inf)

    def forget(self, cavs: np.ndarray) -> None:
        """Forget the lane changes of the CAVs selected by ``cavs`` [M] bool."""
        self.times[cavs] = -np.inf

    def record(self, started: np.ndarray, time: float) -> None:
        """Note the lane changes started at ``time`` [s] (``started`` [M] bool)."""
        rows = np.flatnonzero(started)
        self.times[rows, 1:] = self.times[rows, :-1]
        self.times[rows, 0] = time

    def count(self, time: float, window: float) -> np.ndarray:
        """[M] lane changes started within the last ``window`` seconds of ``time``."""
        return np.count_nonzero(time - self.times < window, axis=1)


def safety_penalty(kappa: np.ndarray, base: float, weight: float) -> np.ndarray:
    """Σ_j −weight·(base^(κ_j+1) − 1)/(base² − 1) over the last axis.

    Args:
        kappa: κ of the neighbours that count, [..., J] in [−1, 1].
        base: C1 or C2 (> 1).
        weight: Penalty of one neighbour at κ = 1.

    Returns:
        [...] penalties ≤ 0; 0 where every κ = −1 (no risk).
    """
    per_neighbour = (np.power(base, np.asarray(kappa) + 1.0) - 1.0) / (base**2 - 1.0)
    return -weight * per_neighbour.sum(axis=-1)


def lane_reward_terms(
    state: TrafficState,
    kappa: np.ndarray,
    recent_lane_changes: np.ndarray,
    refused: np.ndarray,
    finished: np.ndarray,
    outcome: np.ndarray,
    cfg: RampConfig,
) -> dict[str, np.ndarray]:
    """L-dimension reward terms of one step, per CAV.

    Terms that read the state (safety, f1, f2, f3) are paid to the CAVs on
    the road after the step; the guard's refusal penalty to the CAVs whose
    command it refused; the terminal terms to the CAVs that ``finished``.

    Args:
        state: The traffic state after the step.
        kappa: κ after the step, [N, 6] or [M, 6] (rows 0..M-1 are used).
        recent_lane_changes: [M] lane changes started in the last
            ``cfg.reward.lane_change_window`` seconds (:class:`LaneChangeHistory`).
        refused: [M] the lane-change guard refused this step's command
            (``StepReport.lane_change_refused``).
        finished: [M] the outcome became final this step.
        outcome: [M] :class:`~mixed_autonomy_env.sim.state.Outcome` codes.
        cfg: Scenario configuration (``cfg.reward`` holds the constants).

    Returns:
        One [M] float64 array per name in :data:`L_TERMS`.
    """
    r, m = cfg.reward, cfg.n_cavs
    on = state.active[:m]
    x, lane = state.x[:m], state.reference_lane[:m]
    driven = state.speed[:m] * cfg.dt
    after_entry = x - cfg.merge_start
    before_exit = cfg.diverge_end - x
    fast = (lane == FAST_LANE) & (after_entry >= 0.0) & (after_entry < r.fast_lane_zone)
    slow = (lane <= SLOW_LANE) & (before_exit > 0.0) & (before_exit <= r.slow_lane_zone)
    ended = np.asarray(finished, dtype=bool)
    return {
        "safety": on
        * safety_penalty(kappa[:m, LANE_SAFETY_NEIGHBOURS], r.c1, r.lane_safety_weight),
        "fast_lane": (on & fast) * (r.fast_lane_reward * driven / r.fast_lane_zone),
        "slow_lane": (on & slow) * (r.slow_lane_reward * driven / r.slow_lane_zone),
        "lane_change": on * (-r.lane_change_penalty * recent_lane_changes),
        "guard_refusal": np.asarray(refused, dtype=bool) * -r.guard_refusal_penalty,
        "exit": (ended & (outcome == Outcome.EXITED)) * r.exit_bonus,
        "missed_exit": (ended & (outcome == Outcome.MISSED_EXIT))
        * -r.missed_exit_penalty,
        "crash": (ended & (outcome == Outcome.CRASHED)) * -r.lane_crash_penalty,
        "timeout": (ended & (outcome == Outcome.TIMEOUT)) * -r.lane_timeout_penalty,
    }


def follow_reward_terms(
    state: TrafficState,
    kappa: np.ndarray,
    accel: np.ndarray,
    energy: np.ndarray,
    finished: np.ndarray,
    outcome: np.ndarray,
    cfg: RampConfig,
) -> dict[str, np.ndarray]:
    """F-dimension reward terms of one step, per CAV.

    Safety and speed are paid to the CAVs on the road after the step; comfort
    and energy to every CAV that drove during it (also on its last step); the
    crash penalty to the CAVs that crashed.

    Args:
        state: The traffic state after the step.
        kappa: κ after the step, [N, 6] or [M, 6] (rows 0..M-1 are used).
        accel: [M] acceleration realised in the step [m/s^2].
        energy: [M] tractive energy of the step [J] (0 when off the road).
        finished: [M] the outcome became final this step.
        outcome: [M] :class:`~mixed_autonomy_env.sim.state.Outcome` codes.
        cfg: Scenario configuration (``cfg.reward`` holds the constants).

    Returns:
        One [M] float64 array per name in :data:`F_TERMS`.
    """
    r, m = cfg.reward, cfg.n_cavs
    on = state.active[:m]
    ended = np.asarray(finished, dtype=bool)
    drove = on | ended
    v = state.speed[:m]
    ranges = np.asarray(r.lane_speed_ranges)
    low, high = ranges[np.maximum(state.reference_lane[:m], SLOW_LANE)].T
    floor, top = ranges[:, 0].min(), ranges[:, 1].max()
    outside = np.maximum(low - v, 0.0) + np.maximum(v - high, 0.0)
    speed = np.where(
        outside > 0.0,
        -r.speed_range_penalty * outside,
        r.speed_reward * (v - floor) / (top - floor),
    )
    harsh = np.maximum(np.abs(accel) - r.comfort_accel, 0.0)
    return {
        "safety": on
        * safety_penalty(
            kappa[:m, FOLLOW_SAFETY_NEIGHBOURS], r.c2, r.follow_safety_weight
        ),
        "speed": on * speed,
        "comfort": drove * (-r.comfort_penalty * harsh),
        "energy": drove * (-r.energy_penalty / _JOULES_PER_MJ * energy),
        "crash": (ended & (outcome == Outcome.CRASHED)) * -r.follow_crash_penalty,
        "timeout": (ended & (outcome == Outcome.TIMEOUT)) * -r.follow_timeout_penalty,
    }


def total(terms: dict[str, np.ndarray]) -> np.ndarray:
    """Reward of a dimension: the sum of its terms, [M]."""
    return np.sum(list(terms.values()), axis=0)


class RewardTracker:
    """Both dimensions' rewards over an episode, with the L decision windows.

    Slots that appeared in a step did not act in it and get no reward for it.

    Args:
        cfg: Scenario configuration (``cfg.reward`` holds the constants).
    """

    def __init__(self, cfg: RampConfig) -> None:
        self.cfg = cfg
        self.history = LaneChangeHistory(cfg.n_cavs)
        self._window = np.zeros((len(L_TERMS), cfg.n_cavs))  # L terms so far

    def reset(self) -> None:
        """Start an episode."""
        self.history.reset()
        self._window.fill(0.0)

    def appeared(self, appeared: np.ndarray, sim: RampSimulator) -> None:
        """Open the first decision window of the CAVs that just appeared.

        Args:
            appeared: [M] bool, the CAVs that entered the road.
            sim: The simulator (unused; the hook mirrors the metrics').
        """
        self.history.forget(appeared)
        self._window[:, appeared] = 0.0

    def step(
        self,
        sim: RampSimulator,
        report: StepReport,
        kappa: np.ndarray,
        closes: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Rewards of one simulation step.

        Args:
            sim: The simulator after the step (``state``, ``time``).
            report: The step's report.
            kappa: [N, 6] κ after the step.
            closes: [M] bool, the CAVs whose L window ends with this step.

        Returns:
            ``(reward_L, reward_F, terms)``: the L reward paid now [M], the F
            reward of the step [M] and every term by ``L/`` or ``F/`` name.
        """
        cfg = self.cfg
        appeared = np.asarray(report.appeared, dtype=bool)
        self.appeared(appeared, sim)
        acted = ~appeared
        self.history.record(report.lane_change_started, sim.time)
        recent = self.history.count(sim.time, cfg.reward.lane_change_window)
        lane = lane_reward_terms(
            sim.state,
            kappa,
            recent,
            report.lane_change_refused,
            report.finished,
            report.outcome,
            cfg,
        )
        follow = follow_reward_terms(
            sim.state,
            kappa,
            report.accel,
            report.energy,
            report.finished,
            report.outcome,
            cfg,
        )
        self._window += np.stack([lane[name] for name in L_TERMS]) * acted
        closes = np.asarray(closes, dtype=bool)
        paid = np.where(closes, self._window, 0.0)
        self._window[:, closes] = 0.0
        follow = {name: value * acted for name, value in follow.items()}
        terms = {f"L/{name}": paid[k] for k, name in enumerate(L_TERMS)}
        terms.update({f"F/{name}": value for name, value in follow.items()})
        return paid.sum(axis=0), total(follow), terms
