"""Episode logic shared by the PettingZoo and gymnasium views.

:class:`RampEpisode` turns the simulator into the AMG-MDP of the paper: it reads
lane commands on each CAV's decision steps only, builds the dual graph
observation, computes both dimensions' rewards (L accumulated over the Δ steps
of a decision, F every step), keeps the episode metrics and, while no CAV is on
the road but some are still to come, runs the traffic on until the next one
appears. Both API classes are thin views over it.

Timing of the per-slot flags returned with an observation (by ``reset`` and
``step``): ``lane_decision[i]`` says that the *next* action's lane command of
slot ``i`` will be read; ``reward_L[i]`` is non-zero only in returns that close
a decision window (the next observation is the next decision point) or end the
CAV's trip, and pays the L terms summed over the Δ steps since its decision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.metrics import EpisodeMetrics
from mixed_autonomy_env.observation import build_observation, safety_coefficients
from mixed_autonomy_env.rewards import RewardTracker
from mixed_autonomy_env.sim import LANE_KEEP, Outcome, RampSimulator, StepReport

LANE_ACTION_TO_COMMAND = np.array([-1, 0, 1])
"""Discrete lane action 0, 1, 2 -> the paper's a_L: left, keep, right."""

_OUTCOME_LABELS = np.array([o.label for o in Outcome])


@dataclass(frozen=True)
class SlotStep:
    """Per-CAV-slot results of one env step (arrays of length M).

    Attributes:
        observation: The graph observation after the step (no ego/cav_mask).
        on_road: The CAV is on the road after the step.
        reward_L: L reward paid with this return.
        reward_F: F reward of the step.
        reward_terms: Each reward term by name, ``L/...`` and ``F/...``.
        terminated: The CAV's outcome became final this step (not a timeout).
        truncated: The CAV was still driving at the time limit.
        lane_decision: The next action's lane command will be read.
        lane_command_ignored: This step's lane command was read but not run.
        lane_action_mask: [M, 3] bool, the lane actions (left, keep, right)
            the road lets the next action run (``RampSimulator.
            lane_commands_allowed``; the lane-change guard not included).
        acted: The slot's commands of this step were applied (it was on the
            road when the step began).
        outcome: Outcome label of each slot (``"pending"``, ``"driving"``,
            ``"exited"``, ...).
        episode_over: No CAV is on the road and none is still to come, or the
            time limit is reached.
        metrics: The episode metrics (docs/environment.md § Metrics), on the
            last step only.
    """

    observation: dict[str, np.ndarray]
    on_road: np.ndarray
    reward_L: np.ndarray
    reward_F: np.ndarray
    reward_terms: dict[str, np.ndarray]
    terminated: np.ndarray
    truncated: np.ndarray
    lane_decision: np.ndarray
    lane_command_ignored: np.ndarray
    lane_action_mask: np.ndarray
    acted: np.ndarray
    outcome: np.ndarray
    episode_over: bool
    metrics: dict[str, float] | None


class RampEpisode:
    """Simulator, graphs, rewards and metrics of one scenario.

    Args:
        cfg: The scenario configuration.
    """

    def __init__(self, cfg: RampConfig) -> None:
        self.cfg = cfg
        self.sim = RampSimulator(cfg)
        self.n_cavs = cfg.n_cavs
        self._lane_command = np.zeros(self.n_cavs, dtype=np.int64)
        self._rewards = RewardTracker(cfg)
        self._metrics = EpisodeMetrics(cfg)

    def reset(self, seed: int | None) -> SlotStep:
        """Start an episode; the first CAV is on the road on return."""
        self.sim.reset(seed)
        self._lane_command[:] = LANE_KEEP
        self._rewards.reset()
        self._metrics.reset()
        m = self.n_cavs
        zeros = np.zeros(m)
        no = np.zeros(m, dtype=bool)
        appeared = self.sim.state.active[:m].copy()
        self._rewards.appeared(appeared, self.sim)
        self._metrics.appeared(appeared, self.sim)
        return self._result(zeros, zeros, {}, no, no, no, no, over=False)

    @property
    def on_road(self) -> np.ndarray:
        """Which CAV slots are on the road now."""
        return self.sim.state.active[: self.n_cavs].copy()

    def decision_due(self) -> np.ndarray:
        """Slots whose next lane command is read (every Δ steps on the road)."""
        since = self.sim.step_count - self._appear_step()
        return self.on_road & (since % self.cfg.lane_decision_interval == 0)

    def _appear_step(self) -> np.ndarray:
        appear = np.nan_to_num(self.sim.appear_time, nan=0.0)
        return np.round(appear / self.cfg.dt).astype(np.int64)

    def step(self, lane_action: np.ndarray, accel: np.ndarray) -> SlotStep:
        """Apply one step of commands and advance the traffic.

        Args:
            lane_action: Discrete lane action 0 (left), 1 (keep), 2 (right)
                per CAV slot, validated by the caller.
            accel: Acceleration per CAV slot [m/s^2], validated by the caller.

        Returns:
            The per-slot results.
        """
        sim = self.sim
        acted = self.on_road
        decide = self.decision_due()
        command = np.where(decide, LANE_ACTION_TO_COMMAND[lane_action], LANE_KEEP)
        self._lane_command = np.where(decide, command, self._lane_command)
        report = sim.step(accel, command)
        kappa = safety_coefficients(sim.state, sim.occupancy, self.cfg)
        reward_L, reward_F, terms = self._rewards.step(
            sim, report, kappa, closes=self._window_closes(report)
        )
        self._metrics.step(sim, report, reward_L, reward_F)
        truncated = report.finished & (report.outcome == int(Outcome.TIMEOUT))
        terminated = report.finished & ~truncated
        ignored = report.lane_command_ignored & decide
        if self._run_on_while_no_cav_is_on_the_road():
            kappa = None  # the state moved on: the graphs need a fresh κ
        over = sim.done or not (self.on_road.any() or self._pending().any())
        return self._result(
            reward_L,
            reward_F,
            terms,
            terminated,
            truncated,
            ignored,
            acted,
            over,
            kappa,
        )

    def _window_closes(self, report: StepReport) -> np.ndarray:
        """Slots whose L window ends with this step: the next one decides."""
        return report.finished | self.decision_due()

    def _pending(self) -> np.ndarray:
        return self.sim.outcome == int(Outcome.PENDING)

    def _run_on_while_no_cav_is_on_the_road(self) -> bool:
        """Step the traffic with no CAV commands until the next CAV appears.

        Returns:
            Whether any step was run.
        """
        sim, m = self.sim, self.n_cavs
        keep = np.zeros(m, dtype=np.int64)
        ran = False
        while not sim.done and not self.on_road.any() and self._pending().any():
            report = sim.step(np.zeros(m), keep)
            self._rewards.appeared(report.appeared, sim)
            self._metrics.appeared(report.appeared, sim)
            ran = True
        return ran

    def _result(
        self,
        reward_L: np.ndarray,
        reward_F: np.ndarray,
        terms: dict[str, np.ndarray],
        terminated: np.ndarray,
        truncated: np.ndarray,
        ignored: np.ndarray,
        acted: np.ndarray,
        over: bool,
        kappa: np.ndarray | None = None,
    ) -> SlotStep:
        sim = self.sim
        obs = build_observation(
            sim.state, sim.occupancy, self._lane_command, self.cfg, kappa=kappa
        )
        return SlotStep(
            observation=obs,
            on_road=self.on_road,
            reward_L=reward_L,
            reward_F=reward_F,
            reward_terms=terms,
            terminated=terminated,
            truncated=truncated,
            lane_decision=self.decision_due(),
            lane_command_ignored=ignored,
            lane_action_mask=sim.lane_commands_allowed(),
            acted=acted,
            outcome=_OUTCOME_LABELS[sim.outcome],
            episode_over=over,
            metrics=self._metrics.summary() if over else None,
        )
