"""The on/off-ramp traffic simulator: pure state plus ``step``, no RL API.

One step of ``cfg.dt`` seconds, in order:

1. CAV lane commands start lane changes (invalid ones are reported, not run).
2. HVs due for a MOBIL decision start lane changes (conflicts resolved).
3. Accelerations: HVs by IDM (the stricter of both lanes while changing),
   CAVs by their clipped command; speeds and positions integrate.
4. Lane changes progress; finished ones settle in the target lane.
5. HVs past the downstream end leave; CAV outcomes are decided
   (overlap -> crashed, end of the acceleration lane -> crashed, diverge point
   -> exited or missed_exit, time limit -> timeout) and finished CAVs leave.
6. Poisson inflow inserts HVs at the upstream end (deferred while the entry is
   blocked or the road is full); due CAVs appear on the on-ramp.

Everything random draws from the one :class:`numpy.random.Generator` made in
:meth:`RampSimulator.reset`, so a seed and a command sequence fix the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mixed_autonomy_env.config import N_MAIN_LANES, RampConfig
from mixed_autonomy_env.road import AUX_LANE, FAST_LANE, SLOW_LANE
from mixed_autonomy_env.sim.energy import PowerModel
from mixed_autonomy_env.sim.idm import (
    DriverParams,
    follower_acceleration,
    mobil_gain,
    mobil_pairs,
)
from mixed_autonomy_env.sim.lanes import LaneOccupancy
from mixed_autonomy_env.sim.state import Outcome, TrafficState

LANE_LEFT, LANE_KEEP, LANE_RIGHT = -1, 0, 1
"""The paper's lane commands a_L: left (toward the fast lane), keep, right."""

MOBIL_PERIOD = 0.5  # [s] grid of the HVs' lane-change decisions


@dataclass(frozen=True)
class StepReport:
    """What happened to the CAVs in one step (arrays of length M).

    Attributes:
        energy: Tractive energy spent in the step [J] (0 when off the road).
        accel: Acceleration realised in the step [m/s^2].
        lane_command_ignored: A non-keep command was not executed.
        lane_change_refused: A non-keep command the road allowed was refused
            by the lane-change guard (``cfg.cav_safe_braking``); a subset of
            ``lane_command_ignored``, all False without the guard.
        lane_change_started: A lane change began this step.
        appeared: The CAV entered the road this step.
        finished: Its outcome became final this step.
        outcome: :class:`Outcome` codes after the step.
        hv_collisions: HV-HV body overlaps found this step (always a bug;
            ``RampSimulator.hv_collisions`` sums them over the episode).
    """

    energy: np.ndarray
    accel: np.ndarray
    lane_command_ignored: np.ndarray
    lane_change_refused: np.ndarray
    lane_change_started: np.ndarray
    appeared: np.ndarray
    finished: np.ndarray
    outcome: np.ndarray
    hv_collisions: int


class RampSimulator:
    """Vectorised IDM/MOBIL traffic with M commanded CAVs on the ramp highway.

    Args:
        cfg: Scenario configuration.
        driver: HV driver constants (highway-env's IDMVehicle by default).
        power: Power model of the CAV energy.
    """

    def __init__(
        self,
        cfg: RampConfig | None = None,
        driver: DriverParams | None = None,
        power: PowerModel | None = None,
    ) -> None:
        self.cfg = cfg or RampConfig()
        self.driver = driver or DriverParams()
        self.power = power or PowerModel()
        self.n_cavs = self.cfg.n_cavs
        self._lane_speeds = np.asarray(self.cfg.hv_lane_speeds, dtype=float)
        self._arrival_rates = np.asarray(self.cfg.hv_flows, dtype=float) / 3600.0
        self._mobil_stride = max(1, round(MOBIL_PERIOD / self.cfg.dt))
        self.rng = np.random.default_rng()
        self.reset()

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: pre-fill the road and schedule the CAVs.

        Args:
            seed: Seed of the episode's random generator (fresh entropy if None).
        """
        cfg = self.cfg
        self.rng = np.random.default_rng(seed)
        self.state = TrafficState.empty(cfg.max_vehicles, cfg.n_cavs)
        self.step_count = 0
        self._next_uid = 0
        m = self.n_cavs
        self.outcome = np.full(m, int(Outcome.PENDING), dtype=np.int64)
        self.spawn_time = np.concatenate(
            [[0.0], np.sort(self.rng.uniform(0.0, cfg.cav_spawn_window, m - 1))]
        )
        self.appear_time = np.full(m, np.nan)
        self.outcome_time = np.full(m, np.nan)
        self.pending_insertions = np.zeros(N_MAIN_LANES, dtype=np.int64)
        self.arrivals = np.zeros(N_MAIN_LANES, dtype=np.int64)
        self.inserted = np.zeros(N_MAIN_LANES, dtype=np.int64)
        self.deferred_insertions = 0
        self.hv_collisions = 0
        self._trajectory: list[np.ndarray] = []
        self._draw_arrivals()
        self._prefill()
        self._pending = bool(self.pending_insertions.any())
        self._spawn_cavs()
        self.occupancy = LaneOccupancy.of(self.state)
        self._record()

    def _draw_arrivals(self) -> None:
        """Draw each lane's Poisson arrival times of the episode in advance.

        Exponential headways per lane up to the time limit; the inflow then
        only compares the next time with the clock (a Poisson draw per step
        costs more than the rest of the inflow).
        """
        horizon = self.cfg.episode_seconds
        times = []
        for rate in self._arrival_rates:
            t, lane_times = 0.0, []
            if rate > 0:
                n = int(rate * horizon + 10 * np.sqrt(rate * horizon + 1)) + 10
                while t <= horizon:
                    headways = self.rng.exponential(1.0 / rate, n)
                    lane_times.append(t + np.cumsum(headways))
                    t = lane_times[-1][-1]
            times.append(np.concatenate(lane_times) if lane_times else np.zeros(0))
        width = max(len(t) for t in times) + 1
        self._arrival_times = np.full((N_MAIN_LANES, width), np.inf)
        for lane, t in enumerate(times):
            self._arrival_times[lane, : len(t)] = t
        self._next_arrival = np.zeros(N_MAIN_LANES, dtype=np.int64)
        self._next_due = float(self._arrival_times[:, 0].min())

    def _prefill(self) -> None:
        """Place HVs on each main lane at the inflow's density, safely spaced."""
        cfg = self.cfg
        for lane in range(N_MAIN_LANES):
            v = self._lane_speeds[lane]
            spacing = float(self.driver.desired_gap(v, 0.0))  # centre to centre
            density = self._arrival_rates[lane] / v  # [veh/m]
            n = int(self.rng.poisson(density * cfg.road_length))
            n = min(n, int(cfg.road_length // spacing))
            slack = cfg.road_length - n * spacing
            xs = np.sort(self.rng.uniform(0.0, slack, n)) + spacing * np.arange(n)
            for x in xs + spacing / 2:
                if not self._insert_hv(lane, float(x), v):
                    self.pending_insertions[lane] += 1
                    self.deferred_insertions += 1

    def add_vehicle(
        self, lane: int, x: float, speed: float, desired_speed: float | None = None
    ) -> int:
        """Place an HV by hand (for hand-built traffic states and tests).

        Args:
            lane: Main lane 0, 1 or 2.
            x: Longitudinal position [m].
            speed: Initial speed [m/s].
            desired_speed: IDM desired speed [m/s]; the lane's speed by default.
                The HV keeps the difference to its lane's speed as its jitter.

        Returns:
            The slot it occupies.

        Raises:
            ValueError: On a lane that is not a main lane, a position off the
                road, a negative speed, or a full road.
        """
        cfg = self.cfg
        if lane not in range(N_MAIN_LANES):
            raise ValueError(f"lane={lane!r}: HVs drive on main lanes 0, 1, 2")
        if not 0.0 <= x < cfg.road_length:
            raise ValueError(f"x={x!r}: allowed [0, {cfg.road_length})")
        if not 0.0 <= speed <= cfg.speed_limit:
            raise ValueError(f"speed={speed!r}: allowed [0, {cfg.speed_limit}]")
        i = self._free_hv_slot()
        if i < 0:
            raise ValueError(f"the road already holds max_vehicles={cfg.max_vehicles}")
        self._insert_hv(lane, x, speed)
        if desired_speed is not None:
            s = self.state
            s.speed_offset[i] = desired_speed - self._lane_speeds[lane]
            s.desired_speed[i] = desired_speed
        self.occupancy = LaneOccupancy.of(self.state)
        return i

    def _free_hv_slot(self) -> int:
        """Index of a free HV slot, or -1 when the road holds max_vehicles."""
        free = np.flatnonzero(~self.state.active[self.n_cavs :])
        return int(free[0]) + self.n_cavs if len(free) else -1

    def _insert_hv(self, lane: int, x: float, speed: float) -> bool:
        """Put an HV in a free slot; False if the road is full."""
        i = self._free_hv_slot()
        if i < 0:
            return False
        s = self.state
        offset = self.rng.uniform(-self.cfg.hv_speed_jitter, self.cfg.hv_speed_jitter)
        self._place(i, x, lane, speed)
        s.speed_offset[i] = offset
        s.desired_speed[i] = self._lane_speeds[lane] + offset
        s.lc_timer[i] = self.rng.uniform(0.0, self.driver.lane_change_delay)
        return True

    def _place(self, i: int, x: float, lane: int, speed: float) -> None:
        """Activate slot ``i`` as a new vehicle at rest in ``lane``."""
        s = self.state
        s.active[i] = True
        s.uid[i] = self._next_uid
        self._next_uid += 1
        s.x[i] = x
        s.lane[i] = s.target_lane[i] = lane
        s.lc_progress[i] = 0.0
        s.speed[i] = speed
        s.accel[i] = 0.0
        s.n_lane_changes[i] = 0

    # ------------------------------------------------------------------- step
    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self.step_count * self.cfg.dt

    @property
    def time_over(self) -> bool:
        """Whether the episode's time limit has been reached."""
        return self.step_count >= self.cfg.n_steps

    @property
    def done(self) -> bool:
        """Every CAV has a final outcome (or the time limit is reached)."""
        return bool((self.outcome >= int(Outcome.EXITED)).all()) or self.time_over

    def step(self, accel: np.ndarray, lane_command: np.ndarray) -> StepReport:
        """Advance the traffic by one step of ``cfg.dt``.

        Args:
            accel: Commanded acceleration per CAV slot [m/s^2], shape [M];
                clipped to [cav_accel_min, cav_accel_max]. Ignored for CAVs
                that are not on the road.
            lane_command: Lane command per CAV slot in {-1 left, 0 keep,
                +1 right}, shape [M].

        Returns:
            The step's :class:`StepReport`.

        Raises:
            ValueError: On a wrong shape, a non-finite acceleration or a lane
                command outside {-1, 0, 1}; or after the episode is over.
        """
        accel, lane_command = self._check_commands(accel, lane_command)
        if self.done:
            raise ValueError("the episode is over: call reset() first")
        cfg, s, m = self.cfg, self.state, self.n_cavs
        was_active = s.active[:m].copy()
        speed_before = s.speed[:m].copy()

        # self.occupancy indexes the current state; rebuild it only after a
        # CAV changed lanes, the one thing that alters it before the move.
        ignored, refused, started = self._start_cav_lane_changes(lane_command)
        occ = LaneOccupancy.of(s) if started.any() else self.occupancy
        acc = self._drive_hvs(occ)
        acc[:m] = np.minimum(np.maximum(accel, cfg.cav_accel_min), cfg.cav_accel_max)
        self._integrate(acc)

        cav_accel = np.where(was_active, s.accel[:m], 0.0)
        energy = np.where(
            was_active, self.power.energy(speed_before, cav_accel, cfg.dt), 0.0
        )
        self.step_count += 1
        previous = self.outcome.copy()
        collisions, occ = self._resolve_outcomes()
        self.hv_collisions += collisions
        changed = self._inflow(occ)
        appeared = self._spawn_cavs(occ)
        if changed or appeared.any():
            occ = LaneOccupancy.of(s)
        self.occupancy = occ
        self._record()
        finished = (self.outcome != previous) & (self.outcome >= int(Outcome.EXITED))
        return StepReport(
            energy=energy,
            accel=cav_accel,
            lane_command_ignored=ignored,
            lane_change_refused=refused,
            lane_change_started=started,
            appeared=appeared,
            finished=finished,
            outcome=self.outcome.copy(),
            hv_collisions=collisions,
        )

    def _check_commands(
        self, accel: np.ndarray, lane_command: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        m = self.n_cavs
        accel = np.asarray(accel, dtype=float)
        lane_command = np.asarray(lane_command)
        if accel.shape != (m,) or lane_command.shape != (m,):
            raise ValueError(
                f"expected accel and lane_command of shape ({m},), got "
                f"{accel.shape} and {lane_command.shape}"
            )
        if not np.isfinite(accel).all():
            raise ValueError(f"accel must be finite, got {accel}")
        if not ((lane_command >= LANE_LEFT) & (lane_command <= LANE_RIGHT)).all() or (
            lane_command.dtype.kind not in "iub"
            and not (lane_command == np.round(lane_command)).all()
        ):
            raise ValueError(
                f"lane_command values must be in {{-1, 0, 1}}, got {lane_command}"
            )
        return accel, lane_command.astype(np.int64)

    # ------------------------------------------------------------ lane changes
    def lane_commands_allowed(self) -> np.ndarray:
        """Which lane commands the road lets each CAV slot run now.

        The road's rules only, not the lane-change guard (which depends on the
        gaps at the step): a change may not leave lane 2 to the left or the
        road to the right, the acceleration lane merges only within the merge
        zone, lane 0 leads onto the deceleration lane only within the diverge
        zone (and back off it unless ``cfg.deceleration_lane_locked``), and no
        command runs while a change is under way. "keep" is always allowed.

        Returns:
            [M, 3] bool, columns left, keep, right (the env's lane actions
            0, 1, 2, i.e. the commands -1, 0, +1); rows of CAVs that are not
            on the road allow "keep" only.
        """
        cfg, s, m = self.cfg, self.state, self.n_cavs
        lane, x = s.lane[:m], s.x[:m]
        in_merge = (x >= cfg.merge_start) & (x < cfg.merge_end)
        in_diverge = (x >= cfg.diverge_start) & (x < cfg.diverge_end)
        back_off_exit = in_diverge & (not cfg.deceleration_lane_locked)
        free = s.active[:m] & ~s.changing[:m]
        allowed = np.zeros((m, 3), dtype=bool)
        allowed[:, 1] = True  # keep
        for column, command in ((0, LANE_LEFT), (2, LANE_RIGHT)):
            target = lane - command  # left (-1) -> toward lane 2
            main_to_main = (
                (lane >= SLOW_LANE) & (target >= SLOW_LANE) & (target <= FAST_LANE)
            )
            onto_exit = (lane == SLOW_LANE) & (target == AUX_LANE) & in_diverge
            merge_in = (
                (lane == AUX_LANE) & (target == SLOW_LANE) & (in_merge | back_off_exit)
            )
            allowed[:, column] = free & (main_to_main | onto_exit | merge_in)
        return allowed

    def _start_cav_lane_changes(
        self, command: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start the CAV lane changes that are possible; report the others.

        Returns:
            ``(ignored, refused, started)``, [M] bool each: commands not run,
            those of them the guard refused, and the changes begun.
        """
        cfg, s, m = self.cfg, self.state, self.n_cavs
        wants = s.active[:m] & (command != LANE_KEEP)
        if not wants.any():
            return wants, wants.copy(), wants.copy()
        allowed = self.lane_commands_allowed()[np.arange(m), command - LANE_LEFT]
        ok = wants & allowed
        target = s.lane[:m] - command  # left (-1) -> toward lane 2
        refused = np.zeros(m, dtype=bool)
        if cfg.cav_safe_braking is not None and ok.any():
            refused = ok & ~self._collision_free(target, cfg.cav_safe_braking)
            ok &= ~refused
        idx = np.flatnonzero(ok)
        self._begin_change(idx, target[idx])
        return wants & ~ok, refused, ok

    def _collision_free(self, target: np.ndarray, safe_braking: float) -> np.ndarray:
        """Whether each CAV slot can move into ``target`` without a collision.

        A kinematic test on the current state (``self.occupancy``): toward the
        new leader and from the new follower, the bumper-to-bumper gap left
        after one step at the current closing speed must be positive, and
        braking of at most ``safe_braking`` must cancel that closing speed
        within it. Each CAV is tested on its own: two CAVs that start into
        the same lane at the same step do not see each other's change.

        Args:
            target: Target lane per CAV slot, shape [M].
            safe_braking: Strongest braking a change may demand [m/s^2], > 0.

        Returns:
            [M] bool, True where the change is safe.
        """
        s, m, cfg = self.state, self.n_cavs, self.cfg
        ego = np.arange(m)
        front, rear = self.occupancy.neighbours(s.x[:m], target, exclude=ego)
        safe = np.ones(m, dtype=bool)
        for other, sign in ((front, 1.0), (rear, -1.0)):  # +: the other is ahead
            j = np.maximum(other, 0)
            gap = sign * (s.x[j] - s.x[:m]) - cfg.vehicle_length
            closing = np.maximum(sign * (s.speed[:m] - s.speed[j]), 0.0)
            left = gap - closing * cfg.dt
            needed = closing**2 / (2.0 * np.maximum(left, 1e-9))
            safe &= (other < 0) | ((left > 0.0) & (needed <= safe_braking))
        return safe

    def _begin_change(self, idx: np.ndarray, target: np.ndarray) -> None:
        s = self.state
        s.target_lane[idx] = target
        s.lc_progress[idx] = 0.0
        s.n_lane_changes[idx] += 1

    def _drive_hvs(self, occ: LaneOccupancy) -> np.ndarray:
        """IDM accelerations of all vehicles and the HVs' MOBIL decisions.

        Both need the same kind of look-up, so they share one neighbour query
        and one batched IDM evaluation. An HV that starts a lane change here
        follows the leaders of both lanes from the next step on (0.1 s later).
        MOBIL runs on a grid of :data:`MOBIL_PERIOD` seconds: an HV whose
        decision timer (highway-env's ``LANE_CHANGE_DELAY``) has run out
        decides at the next grid step, which keeps the per-step cost low.

        Returns:
            IDM acceleration per slot [m/s^2] (CAV entries are overwritten).
        """
        cfg, s, p, m = self.cfg, self.state, self.driver, self.n_cavs
        s.lc_timer[m:] += cfg.dt
        target_speed = np.minimum(s.desired_speed, cfg.speed_limit)
        idx = np.flatnonzero(s.active)
        changing = idx[s.changing[idx]]  # they also follow their target lane
        if self.step_count % self._mobil_stride == 0:
            due = s.active & ~s.is_cav & ~s.changing
            due &= s.lc_timer >= p.lane_change_delay
            s.lc_timer[due] = 0.0
            ego = np.flatnonzero(due & (s.speed >= 1.0))
        else:
            ego = idx[:0]
        n, c, k = len(idx), len(changing), len(ego)
        x_idle, x_chg = s.x[idx], s.x[changing]
        if k == 0:  # four steps in five: IDM only
            front, _ = occ.neighbours(
                np.concatenate([x_idle, x_chg]),
                np.concatenate([s.lane[idx], s.target_lane[changing]]),
                exclude=np.concatenate([idx, changing]),
            )
            a = follower_acceleration(
                p, s.x, s.speed, target_speed, np.concatenate([idx, changing]), front
            )
        else:
            lane_e = s.lane[ego]
            cand = np.concatenate([lane_e + 1, lane_e - 1])  # fast side, slow side
            x_e = s.x[ego]
            front, rear = occ.neighbours(
                np.concatenate([x_idle, x_chg, x_e, x_e, x_e]),
                np.concatenate(
                    [
                        s.lane[idx],
                        s.target_lane[changing],
                        np.minimum(np.maximum(cand, SLOW_LANE), FAST_LANE),
                        lane_e,
                    ]
                ),
                exclude=np.concatenate([idx, changing, ego, ego, ego]),
            )
            own = n + c  # the IDM queries; MOBIL's follow
            ego2 = np.concatenate([ego, ego])
            pair_f, pair_l = mobil_pairs(
                ego2,
                np.concatenate([front[own + 2 * k :]] * 2),
                np.concatenate([rear[own + 2 * k :]] * 2),
                front[own : own + 2 * k],
                rear[own : own + 2 * k],
            )
            a = follower_acceleration(
                p,
                s.x,
                s.speed,
                target_speed,
                np.concatenate([idx, changing, pair_f]),
                np.concatenate([front[:own], pair_l]),
            )
            self._start_hv_lane_changes(ego, cand, a[own:])
        acc = np.zeros(len(s.x))
        acc[idx] = a[:n]
        if c:
            acc[changing] = np.minimum(acc[changing], a[n : n + c])
        return np.minimum(np.maximum(acc, -p.acc_max), p.acc_max)

    def _start_hv_lane_changes(
        self, ego: np.ndarray, cand: np.ndarray, pair_accelerations: np.ndarray
    ) -> None:
        """Start the lane changes MOBIL recommends (the larger gain wins).

        Args:
            ego: HV slots due for a decision, shape [K].
            cand: Candidate lanes, toward the fast lane then the slow, [2K].
            pair_accelerations: IDM accelerations of their MOBIL pairs [12K].
        """
        p, k = self.driver, len(ego)
        gain, safe = mobil_gain(p, pair_accelerations)
        ok = (cand >= SLOW_LANE) & (cand <= FAST_LANE) & safe
        ok &= gain >= p.lane_change_min_acc_gain
        gain = np.where(ok, gain, -np.inf).reshape(2, k)
        choice = np.argmax(gain, axis=0)
        cols = np.arange(k)
        movers = np.isfinite(gain[choice, cols])
        if not movers.any():
            return
        ego, target = ego[movers], cand.reshape(2, k)[choice, cols][movers]
        keep = self._without_conflicts(ego, target)
        self._begin_change(ego[keep], target[keep])

    def _without_conflicts(self, ego: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Mask of the movers to keep.

        MOBIL checks each mover against the current traffic only, so of two
        movers into one lane that are too close, the rear one waits.
        """
        s = self.state
        order = np.lexsort((s.x[ego], target))
        e, t = ego[order], target[order]
        rear, front = e[:-1], e[1:]
        gap_needed = self.driver.desired_gap(
            s.speed[rear], s.speed[rear] - s.speed[front]
        )
        clash = (t[:-1] == t[1:]) & (s.x[front] - s.x[rear] < gap_needed)
        keep_sorted = np.ones(len(e), dtype=bool)
        keep_sorted[:-1] &= ~clash
        keep = np.empty_like(keep_sorted)
        keep[order] = keep_sorted
        return keep

    # --------------------------------------------------------------- dynamics
    def _integrate(self, acc: np.ndarray) -> None:
        """Trapezoidal position update with speeds kept in [0, speed_limit]."""
        s, dt = self.state, self.cfg.dt
        a = s.active
        v_new = np.minimum(np.maximum(s.speed + acc * dt, 0.0), self.cfg.speed_limit)
        s.x = np.where(a, s.x + 0.5 * (s.speed + v_new) * dt, s.x)
        s.accel = np.where(a, (v_new - s.speed) / dt, 0.0)
        s.speed = np.where(a, v_new, s.speed)
        moving = a & s.changing
        s.lc_progress = np.where(
            moving, s.lc_progress + dt / self.cfg.lane_change_duration, 0.0
        )
        done = moving & (s.lc_progress >= 1.0)
        if not done.any():
            return
        s.lane[done] = s.target_lane[done]
        s.lc_progress[done] = 0.0
        hv_done = done & ~s.is_cav
        lanes = s.lane[hv_done]
        s.desired_speed[hv_done] = self._lane_speeds[lanes] + s.speed_offset[hv_done]

    # --------------------------------------------------------------- outcomes
    def _resolve_outcomes(self) -> tuple[int, LaneOccupancy]:
        """Remove vehicles that left and settle CAV outcomes.

        Returns:
            The number of HV-HV overlaps, and the occupancy of the vehicles
            left on the road.
        """
        cfg, s, m = self.cfg, self.state, self.n_cavs
        gone = s.active & ~s.is_cav & (s.x >= cfg.road_length)
        if gone.any():
            s.active[gone] = False
            s.uid[gone] = -1

        occ = LaneOccupancy.of(s)
        rear, front = occ.overlapping_pairs(s.x, cfg.vehicle_length)
        n_hv_hv = int(np.count_nonzero(~s.is_cav[rear] & ~s.is_cav[front]))
        x, lane, target = s.x[:m], s.lane[:m], s.target_lane[:m]
        # Cheap screen first: most steps settle nobody.
        crashed = np.zeros(m, dtype=bool)
        crashed[rear[rear < m]] = True
        crashed[front[front < m]] = True
        unmerged_end = (target == AUX_LANE) & (lane == AUX_LANE) & (x >= cfg.merge_end)
        at_diverge = x >= cfg.diverge_end
        settle = s.active[:m] & (
            crashed | at_diverge | (unmerged_end & (x < cfg.diverge_start))
        )
        if self.time_over:
            settle |= s.active[:m]
        if not settle.any():
            return n_hv_hv, occ
        new = np.full(m, int(Outcome.TIMEOUT))
        new[at_diverge] = np.where(
            target[at_diverge] == AUX_LANE,
            int(Outcome.EXITED),
            int(Outcome.MISSED_EXIT),
        )
        new[crashed | (unmerged_end & (x < cfg.diverge_start))] = int(Outcome.CRASHED)
        self.outcome[settle] = new[settle]
        self.outcome_time[settle] = self.time
        # A CAV that times out stays where it is: the episode is over, and its
        # final observation must show it (a learner bootstraps a truncation
        # from it). Every other outcome takes the CAV off the road.
        leave = settle & (new != int(Outcome.TIMEOUT))
        s.active[:m][leave] = False
        s.uid[:m][leave] = -1
        occ = LaneOccupancy.of(s)
        return n_hv_hv, occ

    # ------------------------------------------------------------ insertions
    def _inflow(self, occ: LaneOccupancy) -> bool:
        """Insert the lanes' arrivals at the upstream end when it is safe.

        Arrivals follow the Poisson processes drawn at reset.

        Vehicles that cannot enter yet (entry blocked or road full) wait in
        ``pending_insertions``; ``deferred_insertions`` counts them.

        Returns:
            Whether any HV entered.
        """
        if self.time < self._next_due and not self._pending:
            return False  # the common case: nobody arrives, nobody waits
        lanes = np.arange(N_MAIN_LANES)
        due = self._arrival_times[lanes, self._next_arrival]
        arrivals = np.zeros(N_MAIN_LANES, dtype=np.int64)
        while (due <= self.time).any():  # rarely more than one pass
            come = due <= self.time
            arrivals += come
            self._next_arrival += come
            due = self._arrival_times[lanes, self._next_arrival]
        self._next_due = float(due.min())
        self.arrivals += arrivals
        self.pending_insertions += arrivals
        entered = False
        for lane in np.flatnonzero(self.pending_insertions):
            v = self._lane_speeds[lane]
            if self._entry_clear(occ, int(lane), v) and self._insert_hv(
                int(lane), 0.0, v
            ):
                self.pending_insertions[lane] -= 1
                self.inserted[lane] += 1
                entered = True
        waiting = np.minimum(arrivals, self.pending_insertions)
        self.deferred_insertions += int(waiting.sum())
        self._pending = bool(self.pending_insertions.any())
        return entered

    def _entry_clear(self, occ: LaneOccupancy, lane: int, speed: float) -> bool:
        """Whether a vehicle entering ``lane`` at x = 0 keeps the IDM gap."""
        last = occ.last_in_lane(lane)
        if last < 0:
            return True
        s = self.state
        gap = self.driver.desired_gap(speed, speed - s.speed[last])
        return bool(s.x[last] >= max(gap, self.cfg.vehicle_length))

    def _spawn_cavs(self, occ: LaneOccupancy | None = None) -> np.ndarray:
        """CAVs whose time has come appear on the on-ramp, once it is clear.

        Args:
            occ: Occupancy of the main lanes and the on-ramp (built if None).

        Returns:
            Which CAVs appeared.
        """
        cfg, m = self.cfg, self.n_cavs
        appeared = np.zeros(m, dtype=bool)
        due = (self.outcome == int(Outcome.PENDING)) & (
            self.spawn_time <= self.time + 1e-9
        )
        # At the time limit the CAVs on the road have just been settled; one
        # appearing now would end the episode without an outcome.
        if self.time_over or not due.any():
            return appeared
        occ = occ or LaneOccupancy.of(self.state)
        for i in np.flatnonzero(due):
            if not self._entry_clear(occ, AUX_LANE, cfg.cav_initial_speed):
                break  # keep the appearance order
            self._place(int(i), 0.0, AUX_LANE, cfg.cav_initial_speed)
            self.outcome[i] = int(Outcome.DRIVING)
            self.appear_time[i] = self.time
            appeared[i] = True
            occ = LaneOccupancy.of(self.state)
        return appeared

    # ----------------------------------------------------------- trajectories
    def _record(self) -> None:
        if not self.cfg.record_trajectories:
            return
        s = self.state
        idx = np.flatnonzero(s.active)
        rows = np.column_stack(
            [
                np.full(len(idx), self.time),
                s.uid[idx],
                s.is_cav[idx],
                idx,
                s.x[idx],
                s.lane_position[idx],
                s.speed[idx],
            ]
        )
        self._trajectory.append(rows)

    def trajectories(self) -> dict[str, np.ndarray]:
        """Every vehicle's history since reset (needs ``record_trajectories``).

        Returns:
            Columns ``t`` [s], ``uid``, ``is_cav``, ``slot``, ``x`` [m],
            ``lane`` (continuous lane number) and ``v`` [m/s], one row per
            vehicle and step; and ``cav_outcome`` [M], each CAV slot's
            :class:`Outcome` code so far.

        Raises:
            ValueError: If the config does not record trajectories.
        """
        if not self.cfg.record_trajectories:
            raise ValueError("trajectories need config record_trajectories=True")
        rows = (
            np.concatenate(self._trajectory) if self._trajectory else np.zeros((0, 7))
        )
        names = ("t", "uid", "is_cav", "slot", "x", "lane", "v")
        out = {k: rows[:, j] for j, k in enumerate(names)}
        for k in ("uid", "slot"):
            out[k] = out[k].astype(np.int64)
        out["is_cav"] = out["is_cav"].astype(bool)
        out["cav_outcome"] = self.outcome.copy()
        return out
