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
"""

from __future__ import annotations

import numpy as np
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
