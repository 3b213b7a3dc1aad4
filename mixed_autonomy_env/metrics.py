"""Per-episode test metrics of Table IV (docs/environment.md § Metrics).

:class:`EpisodeMetrics` is told when CAVs appear and fed once per simulation
step; :meth:`EpisodeMetrics.summary` gives, over the CAVs that appeared:

- ``success_rate``: exited CAVs / M.
- ``n_braking``: emergency brakings per CAV, counted at their onsets (a step
  whose realised acceleration is ≤ −3 m/s² after one above it).
- ``travel_time``: from appearance to leaving the road [s]; a CAV still driving
  at the time limit counts ``episode_seconds`` − appearance.
- ``energy``: tractive energy per CAV trip [MJ].
- ``n_lane_changes``: lane changes started per CAV trip, the merge and the
  exit changes included (not in the paper; the comfort term f3 charges each).
- ``reward_L``: L reward per decision: the L rewards paid over the CAV's
  trip divided by its decision windows, ceil(steps / Δ).
- ``reward_F``: F reward per step.
- ``crash_rate``, ``missed_exit_rate``, ``timeout_rate``: the other outcomes / M.
- ``not_entered_rate``: CAVs that never appeared / M (their on-ramp entry
  stayed blocked until the time limit, e.g. by a CAV stopped at the ramp's
  start), so that the five shares sum to 1 at the episode's end.
- ``n_appeared``: CAVs that appeared.
- ``n_exited``: CAVs that exited, and ``n_braking_exited``,
  ``travel_time_exited``, ``energy_exited``, ``n_lane_changes_exited``: the
  four trip metrics over those CAVs only (NaN when none exited). A crashed
  CAV's trip is short and cheap, a stalled one's long; over all CAVs the trip
  metrics mix them with the trips that did the task.

A step counts for a CAV when it was on the road at the start of the step
(so not the step in which it appears, but the one in which it leaves).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mixed_autonomy_env.sim.state import Outcome

if TYPE_CHECKING:
    from mixed_autonomy_env.config import RampConfig
    from mixed_autonomy_env.sim.simulator import RampSimulator, StepReport

EMERGENCY_BRAKING = -3.0  # [m/s^2] realised acceleration counted as hard braking
OUTCOME_RATES = {
    "success_rate": Outcome.EXITED,
    "crash_rate": Outcome.CRASHED,
    "missed_exit_rate": Outcome.MISSED_EXIT,
    "timeout_rate": Outcome.TIMEOUT,
    "not_entered_rate": Outcome.PENDING,
}
"""Each outcome share of :meth:`EpisodeMetrics.summary` and the outcome it
counts; at an episode's end every CAV has one of them, so they sum to 1."""
_JOULES_PER_MJ = 1.0e6


class EpisodeMetrics:
    """Accumulator of the per-CAV quantities of one episode.

    Args:
        cfg: Scenario configuration (M, Δ, time limit).
        braking_threshold: Acceleration at or below which a CAV brakes hard
            [m/s^2].
    """

    def __init__(
        self, cfg: RampConfig, braking_threshold: float = EMERGENCY_BRAKING
    ) -> None:
        self.n_cavs = cfg.n_cavs
        self.episode_seconds = cfg.episode_seconds
        self.decision_interval = cfg.lane_decision_interval
        self.braking_threshold = braking_threshold
        self.reset()

    def reset(self) -> None:
        """Clear every sum (start of an episode)."""
        m = self.n_cavs
        self.appear_time = np.full(m, np.nan)  # [s]
        self.outcome_time = np.full(m, np.nan)  # [s]
        self.outcome = np.full(m, int(Outcome.PENDING), dtype=np.int64)
        self.energy = np.zeros(m)  # [J]
        self.n_braking = np.zeros(m, dtype=np.int64)
        self.n_lane_changes = np.zeros(m, dtype=np.int64)
        self.braking = np.zeros(m, dtype=bool)
        self.reward_l = np.zeros(m)
        self.reward_f = np.zeros(m)
        self.n_steps = np.zeros(m, dtype=np.int64)

    def appeared(self, appeared: np.ndarray, sim: RampSimulator) -> None:
        """Note the CAVs that entered the road (``sim.appear_time`` [s]).

        :meth:`step` calls it for the CAVs that appear in a step; call it for
        those on the road after a reset and in steps that are not fed in.
        """
        appeared = np.asarray(appeared, dtype=bool)
        self.appear_time[appeared] = sim.appear_time[appeared]
        self.outcome[appeared] = int(Outcome.DRIVING)

    def step(
        self,
        sim: RampSimulator,
        report: StepReport,
        reward_l: np.ndarray,
        reward_f: np.ndarray,
    ) -> None:
        """Add one simulation step.

        Args:
            sim: The simulator after the step (``outcome_time`` [s]).
            report: The step's report (``energy``, ``accel``,
                ``lane_change_started``, ``finished``, ``appeared``,
                ``outcome``).
            reward_l: [M] L reward paid with this step.
            reward_f: [M] F reward of the step.
        """
        finished = np.asarray(report.finished, dtype=bool)
        outcome = np.asarray(report.outcome)
        appeared = np.asarray(report.appeared, dtype=bool)
        self.appeared(appeared, sim)
        drove = ((outcome == Outcome.DRIVING) | finished) & ~appeared
        hard = drove & (np.asarray(report.accel) <= self.braking_threshold)
        self.n_braking += hard & ~self.braking
        self.braking = hard
        self.n_lane_changes += drove & np.asarray(report.lane_change_started, bool)
        self.energy += np.where(drove, report.energy, 0.0)
        self.reward_l += np.where(drove, reward_l, 0.0)
        self.reward_f += np.where(drove, reward_f, 0.0)
        self.n_steps += drove
        self.outcome_time[finished] = sim.outcome_time[finished]
        self.outcome[finished] = outcome[finished]

    def summary(self) -> dict[str, float]:
        """Metrics of the episode so far (call at its end).

        Returns:
            The metrics of the module docstring; averages are NaN when no CAV
            appeared, and a travel time is NaN while its CAV is still driving.
        """
        outcome = self.outcome
        appeared = outcome != Outcome.PENDING
        rates = {
            key: float(np.count_nonzero(outcome == code)) / self.n_cavs
            for key, code in OUTCOME_RATES.items()
        }
        left = np.where(
            outcome == Outcome.TIMEOUT, self.episode_seconds, self.outcome_time
        )
        windows = -(-self.n_steps // self.decision_interval)  # ceil division
        exited = outcome == Outcome.EXITED
        trip_time = left - self.appear_time
        return {
            "success_rate": rates["success_rate"],
            "n_braking": _mean(self.n_braking, appeared),
            "travel_time": _mean(trip_time, appeared),
            "energy": _mean(self.energy / _JOULES_PER_MJ, appeared),
            "n_lane_changes": _mean(self.n_lane_changes, appeared),
            "reward_L": _mean(self.reward_l / np.maximum(windows, 1), appeared),
            "reward_F": _mean(self.reward_f / np.maximum(self.n_steps, 1), appeared),
            "crash_rate": rates["crash_rate"],
            "missed_exit_rate": rates["missed_exit_rate"],
            "timeout_rate": rates["timeout_rate"],
            "not_entered_rate": rates["not_entered_rate"],
            "n_appeared": int(np.count_nonzero(appeared)),
            "n_exited": int(np.count_nonzero(exited)),
            "n_braking_exited": _mean(self.n_braking, exited),
            "travel_time_exited": _mean(trip_time, exited),
            "energy_exited": _mean(self.energy / _JOULES_PER_MJ, exited),
            "n_lane_changes_exited": _mean(self.n_lane_changes, exited),
        }


def _mean(values: np.ndarray, where: np.ndarray) -> float:
    """Mean of ``values`` over ``where``, NaN if empty."""
    return float(np.mean(values[where])) if np.any(where) else float("nan")
