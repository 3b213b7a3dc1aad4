from __future__ import annotations

import numpy as np
import pytest

from mixed_autonomy_env.config import RampConfig
from mixed_autonomy_env.rendering import (
    CAV_COLORS,
    HEADER_HEIGHT,
    HV_COLOR,
    ROW_GAP,
    TrafficRenderer,
)
from mixed_autonomy_env.road import AUX_LANE
from mixed_autonomy_env.sim.state import TrafficState


@pytest.fixture(autouse=True)
def _headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def _place(state: TrafficState, slot: int, x: float, lane: int, target: int) -> None:
    state.active[slot] = True
    state.x[slot] = x
    state.lane[slot] = lane
    state.target_lane[slot] = target
    state.speed[slot] = 15.0


def _small_traffic(cfg: RampConfig) -> TrafficState:
    """CAV 0 on the on-ramp, CAV 1 changing lanes, two HVs on the main road."""
    state = TrafficState.empty(cfg.max_vehicles, cfg.n_cavs)
    _place(state, 0, 30.0, AUX_LANE, AUX_LANE)
    _place(state, 1, 400.0, 0, 1)
    state.lc_progress[1] = 0.5
    _place(state, cfg.n_cavs, 200.0, 1, 1)
    _place(state, cfg.n_cavs + 1, 650.0, 2, 2)
    return state


def _has_color(frame: np.ndarray, color: tuple[int, int, int]) -> bool:
    """Whether the road (below the header, whose legend shows every colour) has it."""
    road = frame[HEADER_HEIGHT:]
    return bool(np.all(road == np.array(color, dtype=np.uint8), axis=-1).any())


def test_render__rgb_frame_has_the_declared_shape_and_dtype() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array", screen_width=800, rows=2)
    frame = renderer.render(_small_traffic(cfg))
    width, height = renderer.frame_size
    assert frame.shape == (height, width, 3)
    assert frame.dtype == np.uint8
    assert width == 800
    renderer.close()


def test_render__frame_shows_road_markings_and_coloured_vehicles() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array")
    frame = renderer.render(_small_traffic(cfg))
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5
    assert _has_color(frame, (255, 255, 255))  # lane markings
    assert _has_color(frame, CAV_COLORS[0])
    assert _has_color(frame, CAV_COLORS[1])
    assert _has_color(frame, HV_COLOR)
    assert not _has_color(frame, CAV_COLORS[2])  # CAV 2 is not on the road


def test_render__empty_road_has_no_vehicle_colours() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array")
    frame = renderer.render(TrafficState.empty(cfg.max_vehicles, cfg.n_cavs))
    assert not any(_has_color(frame, c) for c in (*CAV_COLORS[: cfg.n_cavs], HV_COLOR))


def test_render__frame_changes_when_a_vehicle_moves() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array")
    state = _small_traffic(cfg)
    before = renderer.render(state)
    again = renderer.render(state)
    np.testing.assert_array_equal(before, again)
    state.x[cfg.n_cavs] += 20.0
    after = renderer.render(state)
    changed = np.any(before != after, axis=-1)
    assert changed.any()
    assert changed.mean() < 0.05  # only around the moved vehicle


def test_render__human_mode_draws_to_a_window_and_returns_none() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "human", screen_width=400, rows=2)
    assert renderer.render(_small_traffic(cfg)) is None
    renderer.close()
    renderer.close()


def test_renderer__unknown_mode_raises() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        TrafficRenderer(RampConfig(), "ansi")


def test_render__header_shows_the_time_and_every_colour_of_the_legend() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array")
    state = TrafficState.empty(cfg.max_vehicles, cfg.n_cavs)
    early, late = renderer.render(state, time=1.0), renderer.render(state, time=42.5)
    header = late[:HEADER_HEIGHT]
    for color in (*CAV_COLORS[: cfg.n_cavs], HV_COLOR):
        assert np.all(header == np.array(color, dtype=np.uint8), axis=-1).any()
    changed = np.any(early != late, axis=-1)
    assert changed[:HEADER_HEIGHT].any() and not changed[HEADER_HEIGHT:].any()


def test_render__a_vehicle_at_a_strip_end_is_drawn_in_one_strip() -> None:
    cfg = RampConfig()
    renderer = TrafficRenderer(cfg, "rgb_array", rows=4)
    span = cfg.road_length / 4
    state = TrafficState.empty(cfg.max_vehicles, cfg.n_cavs)
    _place(state, 1, span - 1.0, 1, 1)  # centre 1 m before strip 0 ends
    frame = renderer.render(state)
    height = (frame.shape[0] - HEADER_HEIGHT - 3 * ROW_GAP) // 4
    strips = [
        frame[HEADER_HEIGHT + k * (height + ROW_GAP) :][:height] for k in range(2)
    ]
    colour = np.array(CAV_COLORS[1], dtype=np.uint8)
    assert np.all(strips[0] == colour, axis=-1).any()
    assert not np.all(strips[1] == colour, axis=-1).any()
