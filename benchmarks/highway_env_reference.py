"""The on/off-ramp scenario built from highway-env's own classes, as a yardstick.

:class:`HighwayEnvReference` drives the road network of
:func:`mixed_autonomy_env.road.build_road_network` with highway-env's object
simulator: one :class:`highway_env.vehicle.behavior.IDMVehicle` (IDM + MOBIL,
bicycle kinematics) per vehicle, stepped with ``road.act(); road.step(dt)``
exactly as :class:`highway_env.envs.common.abstract.AbstractEnv` does on every
simulation frame. It exists to time :class:`~mixed_autonomy_env.sim.RampSimulator`
against (``benchmarks/perf_env.py``); it is not part of the environment.

Traffic, for ``n`` vehicles in all:

- ``n_ramp = max(1, n // 10)`` vehicles on the on-ramp and acceleration lane
  (like the default scenario's 5 CAVs among 50 vehicles); the rest on the three
  main lanes, split in proportion to each lane's density ``flow / speed``
  (``cfg.hv_flows``, ``cfg.hv_lane_speeds``), spread evenly along the road with
  random jitter, at their lane's speed (desired speed with ``cfg.hv_speed_jitter``).
- A main-lane vehicle that passes the downstream end is replaced by a new one
  at the upstream end of the same lane, behind that lane's rearmost vehicle at
  the IDM desired gap, so the count stays constant.
- Ramp vehicles drive the on-ramp and the acceleration lane and are recycled to
  the ramp start before its end: highway-env's MOBIL only considers lanes whose
  ids are adjacent (``RoadNetwork.side_lanes``), and the auxiliary lane is the
  last id of its road segment, next to the fast lane's id, so it cannot merge
  in this network. The ramp vehicles still cost what any vehicle costs: their
  own IDM/MOBIL decisions and every other vehicle's neighbour and collision
  scans over them.

:class:`HighwayEnvGraphObserver` adds what a user of highway-env who wants a
graph observation for several controlled vehicles would build after each step,
so that the whole environment step of MixedAutonomyRamp (simulation, graphs,
rewards) can be timed against highway-env's simulation *plus* an observation of
the same size: see its docstring.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.envs.common.observation import KinematicObservation
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from mixed_autonomy_env.config import N_MAIN_LANES, RampConfig
from mixed_autonomy_env.road import (
    FAST_LANE,
    MERGE_START,
    RAMP_START,
    build_road_network,
    lateral_position,
)

RAMP_SHARE = 10
"""One vehicle in this many starts on the on-ramp."""
OBSERVED_FEATURES = ("presence", "x", "y", "vx", "vy")
"""Columns of highway-env's :class:`KinematicObservation` used per node."""


class RampVehicle(IDMVehicle):
    """An IDM vehicle that loops over the on-ramp and acceleration lane."""


class HighwayEnvReference:
    """IDM/MOBIL traffic of highway-env on the ramp road, with a constant count.

    Args:
        cfg: Scenario geometry, flows, speeds and time step.
        n_vehicles: Vehicles on the road at all times.
        seed: Seed of the placement jitter and of the road's generator.

    Attributes:
        road: The highway-env road holding the vehicles.
        recycled: Vehicles moved back to the upstream end so far.
    """

    def __init__(self, cfg: RampConfig, n_vehicles: int, seed: int = 0) -> None:
        if n_vehicles < 2:
            raise ValueError(f"n_vehicles={n_vehicles}: at least 2 are needed")
        self.cfg = cfg
        self.rng = np.random.default_rng(seed)
        self.road = Road(network=build_road_network(cfg), np_random=self.rng)
        self.recycled = 0
        self._speeds = np.asarray(cfg.hv_lane_speeds, dtype=float)
        self._on_ramp = self.road.network.get_lane((RAMP_START, MERGE_START, 0))
        self._ramp_end = cfg.merge_end - cfg.vehicle_length  # [m] recycle point
        self._populate(n_vehicles)

    @property
    def n_vehicles(self) -> int:
        """Vehicles on the road now."""
        return len(self.road.vehicles)

    @property
    def n_crashed(self) -> int:
        """Vehicles highway-env has marked as crashed."""
        return sum(v.crashed for v in self.road.vehicles)

    def step(self) -> None:
        """Advance every vehicle by ``cfg.dt``, then refill the upstream end."""
        self.road.act()
        self.road.step(self.cfg.dt)
        self._recycle()

    # ----------------------------------------------------------- placement
    def _populate(self, n: int) -> None:
        """Spread ``n`` vehicles over the main lanes and the on-ramp."""
        cfg = self.cfg
        n_ramp = max(1, n // RAMP_SHARE)
        density = np.asarray(cfg.hv_flows, dtype=float) / self._speeds  # [veh/m]
        share = density / density.sum()
        counts = np.floor(share * (n - n_ramp)).astype(int)
        counts[np.argsort(-share)[: n - n_ramp - counts.sum()]] += 1
        for lane in range(N_MAIN_LANES):
            spacing = cfg.road_length / max(counts[lane], 1)
            for k in range(counts[lane]):
                self._add_main(lane, (k + self.rng.uniform(0.1, 0.6)) * spacing)
        spacing = self._ramp_end / n_ramp
        for k in range(n_ramp):
            self._add_ramp((k + self.rng.uniform(0.1, 0.6)) * spacing)

    def _add_main(self, lane: int, x: float, index: int | None = None) -> None:
        """Put an IDM vehicle at ``x`` [m] on main ``lane``.

        Args:
            lane: Main lane (0 slow .. 2 fast).
            x: Longitudinal position [m].
            index: Replace ``road.vehicles[index]`` instead of appending.
        """
        speed = float(self._speeds[lane])
        jitter = self.cfg.hv_speed_jitter
        position = [x, float(lateral_position(lane, self.cfg.lane_width))]
        vehicle = IDMVehicle(
            self.road,
            position,
            speed=speed,
            target_speed=speed + float(self.rng.uniform(-jitter, jitter)),
        )
        self._put(vehicle, index)

    def _add_ramp(self, x: float, index: int | None = None) -> None:
        """Put a ramp vehicle at ``x`` [m] on the on-ramp or acceleration lane."""
        lane = self._on_ramp
        if x < self.cfg.merge_start:
            s = lane.local_coordinates(np.array([x, 0.0]))[0]
            position, heading = lane.position(s, 0.0), lane.heading_at(s)
        else:
            position, heading = np.array([x, lane.end[1]]), 0.0
        speed = self.cfg.cav_initial_speed
        vehicle = RampVehicle(
            self.road, position, heading=heading, speed=speed, target_speed=speed
        )
        self._put(vehicle, index)

    def _put(self, vehicle: IDMVehicle, index: int | None) -> None:
        if index is None:
            self.road.vehicles.append(vehicle)
        else:
            self.road.vehicles[index] = vehicle

    def _recycle(self) -> None:
        """Move vehicles that reached their end back to the upstream end."""
        vehicles = self.road.vehicles
        x = np.array([v.position[0] for v in vehicles])
        ramp = np.array([isinstance(v, RampVehicle) for v in vehicles])
        lane = FAST_LANE - np.array([v.lane_index[2] for v in vehicles])
        done = np.where(ramp, x >= self._ramp_end, x >= self.cfg.road_length)
        for i in np.flatnonzero(done):
            if ramp[i]:
                rear = x[ramp & ~done].min(initial=np.inf)
                x[i] = min(0.0, rear - self._gap(self.cfg.cav_initial_speed))
                self._add_ramp(x[i], i)
            else:
                same = ~ramp & ~done & (lane == lane[i])
                rear = x[same].min(initial=np.inf)
                x[i] = min(0.0, rear - self._gap(self._speeds[lane[i]]))
                self._add_main(int(lane[i]), x[i], i)
            done[i] = False
            self.recycled += 1

    @staticmethod
    def _gap(speed: float) -> float:
        """IDM desired centre-to-centre gap at ``speed`` [m/s], in [m]."""
        return IDMVehicle.DISTANCE_WANTED + speed * IDMVehicle.TIME_WANTED


@dataclass
class _ObservedEnv:
    """The attributes of an ``AbstractEnv`` that ``KinematicObservation`` reads."""

    road: Road
    PERCEPTION_DISTANCE: float  # [m]  # noqa: N815 - highway-env's attribute name
    np_random: np.random.Generator
    vehicle: IDMVehicle | None = None


class HighwayEnvGraphObserver:
    """Graph observations of a :class:`HighwayEnvReference` road, highway-env style.

    What it builds after each step, for each of ``n_controlled`` observers (the
    ramp vehicles first, standing in for the CAVs; then the first main-lane
    vehicles), exactly as highway-env's ``MultiAgentObservation`` builds one
    observation per controlled vehicle:

    - Nodes: a :class:`~highway_env.envs.common.observation.KinematicObservation`
      with features ``presence, x, y, vx, vy``, ``vehicles_count = N`` (every
      vehicle on the road, like the N-node graph of MixedAutonomyRamp),
      ``see_behind=True``, relative coordinates, normalised and clipped, over a
      perception distance of the whole road: [N, 5], the observer first and
      the others sorted by distance.
    - Edges: the observer's row of two N×N adjacencies built with NumPy from
      those nodes, as a GNN-on-highway-env user would: same-lane vehicles
      (``|Δy| < w/2``) weigh ``exp(−Δd/λ_d − λ_v/Δv)`` where ``Δd < Y`` or
      ``Δv ≥ ΔV`` (F), adjacent-lane ones ``max(0, 1 − Δd/X)`` (L), with the
      thresholds of :class:`~mixed_autonomy_env.config.GraphConfig`, plus
      self-loops.
    - Safety: the observer's leader and follower in its own lane and in each
      side lane, from highway-env's ``road.neighbour_vehicles`` (the six
      neighbours κ_1..κ_6 are taken from), and their bumper gaps.
    - Reward: a speed term and a crash term per observer, like highway-env's
      per-vehicle ``_rewards``.

    Args:
        reference: The highway-env road to observe.
        n_controlled: Observers (controlled vehicles).

    Attributes:
        observations: Per observer, ``nodes`` [N, 5], ``adj_L`` and ``adj_F``
            [N, N] float32, ``gaps`` [6] [m] and ``reward`` [1], after the last
            :meth:`observe`.
    """

    def __init__(self, reference: HighwayEnvReference, n_controlled: int) -> None:
        cfg = reference.cfg
        self.reference = reference
        self.graph = cfg.graph_params
        self.lane_width = cfg.lane_width
        vehicles = reference.road.vehicles
        if not 1 <= n_controlled <= len(vehicles):
            raise ValueError(f"n_controlled={n_controlled}: allowed 1..{len(vehicles)}")
        self.n_nodes = len(vehicles)
        self._span = np.array([cfg.road_length, 3 * cfg.lane_width, cfg.speed_limit])
        env = _ObservedEnv(reference.road, cfg.road_length, reference.rng)
        self._kinematics = []
        for _ in range(n_controlled):
            observation = KinematicObservation(
                env,
                features=list(OBSERVED_FEATURES),
                vehicles_count=self.n_nodes,
                features_range={
                    "x": [-cfg.road_length, cfg.road_length],
                    "y": [-self._span[1], self._span[1]],
                    "vx": [-cfg.speed_limit, cfg.speed_limit],
                    "vy": [-cfg.speed_limit, cfg.speed_limit],
                },
                see_behind=True,
            )
            self._kinematics.append(observation)
        self.observations: list[dict[str, np.ndarray]] = []

    def _observers(self) -> list[IDMVehicle]:
        """The controlled vehicles now: ramp vehicles first (slots get reused)."""
        vehicles = self.reference.road.vehicles
        ramp = [v for v in vehicles if isinstance(v, RampVehicle)]
        main = [v for v in vehicles if not isinstance(v, RampVehicle)]
        return (ramp + main)[: len(self._kinematics)]

    def observe(self) -> list[dict[str, np.ndarray]]:
        """Build every observer's observation of the current road."""
        road, g = self.reference.road, self.graph
        self.observations = []
        for observation, vehicle in zip(
            self._kinematics, self._observers(), strict=True
        ):
            observation.observer_vehicle = vehicle
            nodes = observation.observe().astype(np.float32)
            dx, dy, dvx = (np.abs(nodes[:, 1:4]) * self._span).T  # [m], [m], [m/s]
            present = nodes[:, 0] > 0
            same = present & (dy < self.lane_width / 2)
            beside = present & (np.abs(dy - self.lane_width) < self.lane_width / 2)
            dv = np.maximum(dvx, g.min_speed_diff)
            inside = (dx < g.fl_distance) | (dv >= g.speed_diff_threshold)
            n = self.n_nodes
            adj_l = np.zeros((n, n), dtype=np.float32)
            adj_f = np.zeros((n, n), dtype=np.float32)
            adj_l[0] = np.maximum(0.0, 1.0 - dx / g.lc_distance) * beside
            adj_f[0] = np.exp(-dx / g.lambda_d - g.lambda_v / dv) * (same & inside)
            adj_l.flat[:: n + 1] = present
            adj_f.flat[:: n + 1] = present
            self.observations.append(
                {
                    "nodes": nodes,
                    "adj_L": adj_l,
                    "adj_F": adj_f,
                    "gaps": self._gaps(road, vehicle),
                    "reward": np.array(
                        [vehicle.speed / self._span[2] - float(vehicle.crashed)]
                    ),
                }
            )
        return self.observations

    @staticmethod
    def _gaps(road: Road, vehicle: IDMVehicle) -> np.ndarray:
        """Bumper gaps [m] to the leader and follower in the own and side lanes.

        Columns: own front, own rear, then front and rear of each side lane
        (``inf`` where there is no such lane or vehicle).
        """
        lanes = [vehicle.lane_index, *road.network.side_lanes(vehicle.lane_index)]
        gaps = np.full(6, np.inf)
        for k, lane in enumerate(lanes):
            for j, other in enumerate(road.neighbour_vehicles(vehicle, lane)):
                if other is not None:
                    gaps[2 * k + j] = vehicle.lane_distance_to(
                        other, road.network.get_lane(lane)
                    )
        return np.abs(gaps) - vehicle.LENGTH
