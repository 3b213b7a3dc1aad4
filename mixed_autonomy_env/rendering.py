"""Frames of the on/off-ramp highway drawn with highway-env's own graphics.

:class:`TrafficRenderer` maps a :class:`~mixed_autonomy_env.sim.state.TrafficState`
onto highway-env objects and lets highway-env draw them: the lanes of
:func:`~mixed_autonomy_env.road.build_road_network` through
:class:`~highway_env.road.graphics.RoadGraphics`, and one
:class:`~highway_env.vehicle.kinematics.Vehicle` per vehicle slot through
:class:`~highway_env.vehicle.graphics.VehicleGraphics`.

View: the whole road is shown at once, wrapped into ``rows`` strips stacked top
to bottom (like lines of text: the first strip holds the upstream end with the
on-ramp, the last one the off-ramp), so that a 1 km road stays legible in a
frame of ordinary proportions. Each strip is a highway-env
:class:`~highway_env.road.graphics.WorldSurface` looking at its own stretch of
road; the lane markings are drawn once and reused for every frame.

Colours: CAV slot ``k`` has ``CAV_COLORS[k % len(CAV_COLORS)]`` for the whole
episode; HVs are light grey (:data:`HV_COLOR`) on highway-env's grey asphalt.
A band of :data:`HEADER_HEIGHT` pixels above the strips shows the simulation
time and a colour legend (CAV slots, HV). A vehicle changing lanes is drawn at
its fractional lane position with the heading of its lateral motion. Each
vehicle is drawn in one strip only, the one holding its centre, so a vehicle
at a strip's end is not drawn twice.

Modes: ``"rgb_array"`` draws off screen (no display is opened, so it runs
headless) and returns an H×W×3 ``uint8`` frame; ``"human"`` opens a pygame
window and paces it at the simulation rate ``1 / dt``.
"""

from __future__ import annotations

import numpy as np
import pygame
from highway_env.road.graphics import RoadGraphics, WorldSurface
from highway_env.road.lane import AbstractLane
from highway_env.road.road import Road
from highway_env.vehicle.graphics import VehicleGraphics
from highway_env.vehicle.kinematics import Vehicle

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.road import (
    AUX_LANE,
    DIVERGE_END,
    FAST_LANE,
    MERGE_START,
    OFF_RAMP_END,
    RAMP_OFFSET,
    RAMP_START,
    build_road_network,
    lateral_position,
)
from mixed_autonomy_env.sim.state import TrafficState

RENDER_MODES = ("human", "rgb_array")

Color = tuple[int, int, int]

CAV_COLORS: tuple[Color, ...] = (
    VehicleGraphics.GREEN,
    VehicleGraphics.BLUE,
    (255, 150, 0),  # orange
    VehicleGraphics.PURPLE,
    VehicleGraphics.YELLOW,
    (0, 200, 180),  # teal
    (255, 120, 200),  # pink
    (140, 90, 255),  # violet
)
"""Colour of each CAV slot, cycled when there are more slots than colours."""

HV_COLOR: Color = (200, 200, 200)
"""Colour of every HV (light grey, so it stands out on the grey asphalt)."""

ROW_GAP_COLOR: Color = (30, 30, 30)
"""Colour of the band that separates two strips of the wrapped view."""

ROW_GAP = 6  # [px] height of the band between two strips
HEADER_HEIGHT = 20  # [px] band above the strips: time stamp and colour legend
HEADER_TEXT_COLOR: Color = (235, 235, 235)
ROAD_MARGIN = 2.0  # [m] asphalt shown beyond the outermost lane edges


class TrafficRenderer:
    """Draws traffic states of one scenario with highway-env's graphics.

    Args:
        cfg: The scenario; its road geometry is built once.
        render_mode: ``"rgb_array"`` or ``"human"``.
        screen_width: Width of the frame [px].
        rows: Number of strips the road is wrapped into; 1 draws it as one
            long strip.

    Attributes:
        frame_size: ``(width, height)`` of a frame [px], the header included.
        scaling: Zoom of the view [px/m].
    """

    def __init__(
        self,
        cfg: RampConfig,
        render_mode: str = "rgb_array",
        *,
        screen_width: int = 1200,
        rows: int = 4,
    ) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode={render_mode!r}: allowed values are {RENDER_MODES}"
            )
        if screen_width < 100 or rows < 1:
            raise ValueError("screen_width must be >= 100 [px] and rows >= 1")
        self.cfg = cfg
        self.render_mode = render_mode
        self.road = Road(network=build_road_network(cfg))
        network = self.road.network
        self._on_ramp = network.get_lane((RAMP_START, MERGE_START, 0))
        self._off_ramp = network.get_lane((DIVERGE_END, OFF_RAMP_END, 0))

        w = cfg.lane_width
        y_top = float(lateral_position(FAST_LANE, w)) - w / 2 - ROAD_MARGIN
        y_bottom = (
            float(lateral_position(AUX_LANE, w)) + RAMP_OFFSET + w / 2 + ROAD_MARGIN
        )
        self._row_span = cfg.road_length / rows  # [m] of road per strip
        self.scaling = screen_width / self._row_span
        row_height = int(np.ceil((y_bottom - y_top) * self.scaling))
        self.frame_size = (
            screen_width,
            HEADER_HEIGHT + rows * row_height + (rows - 1) * ROW_GAP,
        )
        self._row_height = row_height

        self._surface = WorldSurface(
            (screen_width, row_height), 0, pygame.Surface((screen_width, row_height))
        )
        self._surface.scaling = self.scaling
        self._origins = [np.array([k * self._row_span, y_top]) for k in range(rows)]
        self._backgrounds = [self._draw_background(o) for o in self._origins]
        self._frame = pygame.Surface(self.frame_size)
        pygame.font.init()
        self._font = pygame.font.Font(None, 18)  # pygame's bundled default font
        self._legend = self._draw_legend()

        self._vehicles = [
            Vehicle(self.road, [0.0, 0.0]) for _ in range(cfg.max_vehicles)
        ]
        for slot, vehicle in enumerate(self._vehicles):
            vehicle.LENGTH = cfg.vehicle_length
            vehicle.color = (
                CAV_COLORS[slot % len(CAV_COLORS)] if slot < cfg.n_cavs else HV_COLOR
            )

        self._screen: pygame.Surface | None = None
        self._clock: pygame.time.Clock | None = None
        if render_mode == "human":
            pygame.display.init()
            pygame.display.set_caption("MixedAutonomyRamp")
            self._screen = pygame.display.set_mode(self.frame_size)
            self._clock = pygame.time.Clock()

    def _draw_background(self, origin: np.ndarray) -> pygame.Surface:
        """Draw the asphalt and lane markings seen from ``origin`` [m] once."""
        self._surface.origin = origin
        RoadGraphics.display(self.road, self._surface)
        return self._surface.copy()

    def _draw_legend(self) -> pygame.Surface:
        """The header's colour legend (drawn once): CAV slots, then HVs."""
        items = [
            (CAV_COLORS[k % len(CAV_COLORS)], f"CAV {k}")
            for k in range(self.cfg.n_cavs)
        ] + [(HV_COLOR, "HV")]
        labels = [self._font.render(t, True, HEADER_TEXT_COLOR) for _, t in items]
        width = sum(16 + label.get_width() + 10 for label in labels)
        legend = pygame.Surface((width, HEADER_HEIGHT))
        legend.fill(ROW_GAP_COLOR)
        x = 0
        for (color, _), label in zip(items, labels, strict=True):
            pygame.draw.rect(legend, color, (x, HEADER_HEIGHT // 2 - 4, 12, 8))
            legend.blit(label, (x + 16, (HEADER_HEIGHT - label.get_height()) // 2))
            x += 16 + label.get_width() + 10
        return legend

    def _place_vehicles(self, state: TrafficState) -> list[Vehicle]:
        """Move the slot vehicles to the state's poses; return the active ones.

        CAVs come last so that they are drawn on top.
        """
        cfg = self.cfg
        slots = np.flatnonzero(state.active)
        slots = np.concatenate(
            [slots[~state.is_cav[slots]], slots[state.is_cav[slots]]]
        )
        x = state.x[slots]
        y = lateral_position(state.lane_position[slots], cfg.lane_width)
        lateral_speed = (
            (state.lane[slots] - state.target_lane[slots])
            * cfg.lane_width
            / cfg.lane_change_duration
        )  # [m/s], highway-env's y grows to the right
        heading = np.arctan2(lateral_speed, np.maximum(state.speed[slots], 1.0))
        on_aux = (state.lane[slots] == AUX_LANE) & ~state.changing[slots]
        for i in np.flatnonzero(on_aux & (x < cfg.merge_start)):
            y[i], heading[i] = self._ramp_pose(self._on_ramp, x[i])
        for i in np.flatnonzero(on_aux & (x >= cfg.diverge_end)):
            y[i], heading[i] = self._ramp_pose(self._off_ramp, x[i])

        placed = []
        for k, slot in enumerate(slots):
            vehicle = self._vehicles[slot]
            vehicle.position = np.array([x[k], y[k]])
            vehicle.heading = float(heading[k])
            vehicle.speed = float(state.speed[slot])
            placed.append(vehicle)
        return placed

    @staticmethod
    def _ramp_pose(lane: AbstractLane, x: float) -> tuple[float, float]:
        """Lateral position [m] and heading [rad] on a ramp lane at ``x`` [m]."""
        s, _ = lane.local_coordinates(np.array([x, 0.0]))
        return float(lane.position(s, 0.0)[1]), float(lane.heading_at(s))

    def render(
        self, state: TrafficState, time: float | None = None
    ) -> np.ndarray | None:
        """Draw ``state``.

        Args:
            state: The traffic to draw; its slot count must be
                ``cfg.max_vehicles``.
            time: Simulation time shown in the header [s]; None shows none.

        Returns:
            In ``"rgb_array"`` mode the frame, shape [H, W, 3], ``uint8``;
            in ``"human"`` mode ``None`` (the frame goes to the window).
        """
        vehicles = self._place_vehicles(state)
        strip = np.array(
            [int(v.position[0] // self._row_span) for v in vehicles], dtype=np.int64
        )
        strip = np.clip(strip, 0, len(self._origins) - 1)
        offscreen = self.render_mode != "human"
        self._frame.fill(ROW_GAP_COLOR)
        self._draw_header(time)
        for k, (origin, background) in enumerate(
            zip(self._origins, self._backgrounds, strict=True)
        ):
            self._surface.origin = origin
            self._surface.blit(background, (0, 0))
            self.road.vehicles = [
                v for v, s in zip(vehicles, strip, strict=True) if s == k
            ]
            RoadGraphics.display_traffic(self.road, self._surface, offscreen=offscreen)
            top = HEADER_HEIGHT + k * (self._row_height + ROW_GAP)
            self._frame.blit(self._surface, (0, top))

        if self._screen is not None:
            pygame.event.pump()
            self._screen.blit(self._frame, (0, 0))
            pygame.display.flip()
            self._clock.tick(1.0 / self.cfg.dt)
            return None
        return np.ascontiguousarray(
            np.moveaxis(pygame.surfarray.array3d(self._frame), 0, 1)
        )

    def _draw_header(self, time: float | None) -> None:
        x = 6
        if time is not None:
            stamp = self._font.render(f"t = {time:6.1f} s", True, HEADER_TEXT_COLOR)
            self._frame.blit(stamp, (x, (HEADER_HEIGHT - stamp.get_height()) // 2))
            x += stamp.get_width() + 20
        self._frame.blit(self._legend, (x, 0))

    def close(self) -> None:
        """Close the window, if one is open; safe to call more than once."""
        if self._screen is not None:
            pygame.display.quit()
            self._screen = None
            self._clock = None
