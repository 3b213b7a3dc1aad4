"""Rule-based CAV drivers: reference behaviours for tests, docs and baselines.

A :class:`ScriptedDriver` reads the simulator's state and returns the commands
of every CAV slot. Its longitudinal control is IDM toward a per-lane cruise
speed behind the leaders of its current and target lanes; it changes lanes
only into a gap that MOBIL's safety criterion accepts. :meth:`ScriptedDriver.act`
returns the lane command as the paper's a_L (−1 left, 0 keep, +1 right);
:meth:`ScriptedDriver.env_action` returns the centralised env's action.
:class:`ScriptedPolicy` gives a driver the ``predict`` of a trained model, so
the benchmark tests it like one (the rule-based row of Table IV). It reads the
simulator's state, not the observation: a privileged, not a learned, driver.
:func:`drive_episode` runs one episode of it and returns the episode metrics.

Plans:
    ``"fast_lane"``: merge, move to the fast lane, come back to the slow lane
    before the exit and take the off-ramp (the task the paper sets).
    ``"slow_lane"``: merge and stay in lane 0 at low speed, then exit.
    ``"middle_lane"``: merge, move to the middle lane and stay (misses the exit).
    ``"never_merge"``: stay on the acceleration lane (crashes at its end).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mixed_autonomy_env.road import AUX_LANE, FAST_LANE, MIDDLE_LANE, SLOW_LANE
from mixed_autonomy_env.sim.idm import DriverParams, follower_acceleration
from mixed_autonomy_env.sim.simulator import (
    LANE_KEEP,
    LANE_LEFT,
    LANE_RIGHT,
    RampSimulator,
)

PLANS = ("fast_lane", "slow_lane", "middle_lane", "never_merge")


class ScriptedDriver:
    """Commands for all CAV slots of a :class:`RampSimulator`.

    Args:
        plan: One of :data:`PLANS`.
        cruise_speeds: Cruise speed on lanes 0, 1, 2 [m/s].
        ramp_speed: Cruise speed on the auxiliary lane [m/s].
        return_margin: Distance before the deceleration lane at which the
            ``"fast_lane"`` plan heads back to the slow lane [m].
        safe_braking: Strongest braking a lane change may impose on the new
            follower, or need from the CAV itself [m/s^2].
        gap_accel: Acceleration magnitude used to open a gap when blocked
            [m/s^2].
        boost: Extra speed aimed for when pulling ahead of a follower [m/s].
    """

    def __init__(
        self,
        plan: str = "fast_lane",
        cruise_speeds: tuple[float, float, float] = (15.0, 21.0, 27.0),
        ramp_speed: float = 15.0,
        return_margin: float = 350.0,
        safe_braking: float = 2.0,
        gap_accel: float = 1.5,
        boost: float = 6.0,
    ) -> None:
        if plan not in PLANS:
            raise ValueError(f"plan={plan!r}: allowed plans are {PLANS}")
        self.plan = plan
        self.cruise_speeds = np.asarray(cruise_speeds, dtype=float)
        self.ramp_speed = ramp_speed
        self.return_margin = return_margin
        self.safe_braking = safe_braking
        self.gap_accel = gap_accel
        self.boost = boost
        self.driver = DriverParams()

    def wanted_lane(self, sim: RampSimulator, x: np.ndarray) -> np.ndarray:
        """Lane each CAV at position ``x`` [m] aims for under the plan."""
        cfg = sim.cfg
        in_diverge = x >= cfg.diverge_start
        if self.plan == "never_merge":
            return np.full(len(x), AUX_LANE)
        if self.plan == "middle_lane":
            return np.full(len(x), MIDDLE_LANE)
        if self.plan == "slow_lane":
            return np.where(in_diverge, AUX_LANE, SLOW_LANE)
        heading_back = x >= cfg.diverge_start - self.return_margin
        return np.where(
            in_diverge, AUX_LANE, np.where(heading_back, SLOW_LANE, FAST_LANE)
        )

    def act(self, sim: RampSimulator) -> tuple[np.ndarray, np.ndarray]:
        """Commands of every CAV slot for the simulator's current state.

        Returns:
            ``(accel, lane_command)``, shape [M] each: accelerations [m/s^2] and
            lane commands in the *simulator's* encoding (-1 left, 0 keep, +1
            right), not the env's action encoding; :meth:`env_action` gives
            the env's.
        """
        s, m, cfg = sim.state, sim.n_cavs, sim.cfg
        x, lane = s.x[:m], s.lane[:m]
        want = self.wanted_lane(sim, x)
        step = np.sign(want - lane)
        merging_window = (lane != AUX_LANE) | (x >= cfg.merge_start)
        can_try = s.active[:m] & ~s.changing[:m] & (step != 0) & merging_window
        front_ok, rear_ok = self._gap_is_safe(sim, lane + step)
        command = np.where(can_try & front_ok & rear_ok, -step, LANE_KEEP)
        command = np.clip(command, LANE_LEFT, LANE_RIGHT).astype(np.int64)
        # Blocked on a mandatory change (merging, heading for the exit): drop
        # behind the vehicle beside, or pull ahead of the one behind, to open
        # the gap. A change to the fast lane just waits for one.
        accel = self._accelerate(sim)
        mandatory = (lane == AUX_LANE) | (want < lane)
        blocked = can_try & mandatory & ~(front_ok & rear_ok)
        accel = np.where(blocked & ~front_ok, np.minimum(accel, -self.gap_accel), accel)
        pull_ahead = blocked & front_ok & ~rear_ok
        if pull_ahead.any():  # the boosted IDM pass is needed only then
            boosted = self._accelerate(sim, boost=True)
            faster = np.minimum(np.maximum(accel, self.gap_accel), boosted)
            accel = np.where(pull_ahead, faster, accel)
        return accel, command

    def env_action(self, sim: RampSimulator) -> dict[str, np.ndarray]:
        """:meth:`act` as the centralised env's action.

        Returns:
            ``{"lane": [M] int64 in {0 left, 1 keep, 2 right}, "accel": [M]
            m/s^2}``.
        """
        accel, command = self.act(sim)
        return {"lane": command + 1, "accel": accel}

    def _cruise_speed(self, lane: np.ndarray) -> np.ndarray:
        main = self.cruise_speeds[np.clip(lane, SLOW_LANE, FAST_LANE)]
        return np.where(lane == AUX_LANE, self.ramp_speed, main)

    def _gap_is_safe(
        self, sim: RampSimulator, lane: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """MOBIL's safety test for each CAV moving into ``lane``.

        Returns:
            ``(front_ok, rear_ok)``: the CAV need not brake harder than
            ``safe_braking`` behind the new leader, nor impose that on the new
            follower.
        """
        s, m = sim.state, sim.n_cavs
        ego = np.arange(m)
        front, rear = sim.occupancy.neighbours(s.x[:m], lane, exclude=ego)
        target_speed = self._target_speeds(sim)
        acc = follower_acceleration
        rear_a = acc(self.driver, s.x, s.speed, target_speed, rear, ego)
        own_a = acc(self.driver, s.x, s.speed, target_speed, ego, front)
        return own_a >= -self.safe_braking, rear_a >= -self.safe_braking

    def _target_speeds(self, sim: RampSimulator, boost: bool = False) -> np.ndarray:
        s, m = sim.state, sim.n_cavs
        target = np.minimum(s.desired_speed, sim.cfg.speed_limit)
        target[:m] = self._cruise_speed(s.lane[:m]) + (self.boost if boost else 0.0)
        return target

    def _accelerate(self, sim: RampSimulator, boost: bool = False) -> np.ndarray:
        """IDM toward the cruise speed behind the leaders of both lanes.

        Args:
            sim: The simulator.
            boost: Aim ``boost`` m/s above the cruise speed (to pass a gap).
        """
        s, m, cfg = sim.state, sim.n_cavs, sim.cfg
        ego = np.arange(m)
        target_speed = self._target_speeds(sim, boost)
        occ = sim.occupancy
        front_now, _ = occ.neighbours(s.x[:m], s.lane[:m], exclude=ego)
        front_next, _ = occ.neighbours(s.x[:m], s.target_lane[:m], exclude=ego)
        acc = follower_acceleration
        a = np.minimum(
            acc(self.driver, s.x, s.speed, target_speed, ego, front_now),
            acc(self.driver, s.x, s.speed, target_speed, ego, front_next),
        )
        return np.clip(a, cfg.cav_accel_min, cfg.cav_accel_max)


class ScriptedPolicy:
    """A :class:`ScriptedDriver` behind the ``predict`` of a trained model.

    Args:
        env: The centralised env it drives (``MixedAutonomyRampEnv``, possibly
            wrapped); the driver reads its simulator.
        plan: One of :data:`PLANS`.
        **driver_kwargs: Other :class:`ScriptedDriver` arguments.
    """

    def __init__(self, env: Any, plan: str = "slow_lane", **driver_kwargs: Any):
        self.env = env
        self.driver = ScriptedDriver(plan, **driver_kwargs)
        self.n_cavs = env.unwrapped.cfg.n_cavs

    def predict(
        self,
        observation: Any,
        state: Any = None,
        deterministic: bool = True,
        lane_decision: Any = None,
        action_masks: Any = None,
    ) -> tuple[dict[str, np.ndarray], Any]:
        """The driver's action for the env's current state (SB3 signature).

        The observation, ``lane_decision`` and ``action_masks`` are not read:
        the driver sees the simulator.
        """
        return self.driver.env_action(self.env.unwrapped.simulator), state


def drive_episode(policy: ScriptedPolicy, seed: int) -> dict[str, float]:
    """One episode of ``policy`` on its env, reset with ``seed``.

    Returns:
        The episode metrics of the last step's info (``success_rate``,
        ``crash_rate``, ...; docs/environment.md § "Metrics").
    """
    obs, _ = policy.env.reset(seed=seed)
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = policy.env.step(action)
        done = terminated or truncated
    return dict(info["metrics"])
