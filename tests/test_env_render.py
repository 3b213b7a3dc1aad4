"""Rendering through both env APIs: frames, errors and closing."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import mixed_autonomy_env
from mixed_autonomy_env import MixedAutonomyRampEnv, MixedAutonomyRampParallelEnv

KEEP_LANE = 1
STEPS_BETWEEN_FRAMES = 10  # 1 s of traffic: every vehicle moves visibly

Env = MixedAutonomyRampEnv | MixedAutonomyRampParallelEnv


@pytest.fixture(autouse=True)
def _headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def _gym_env(render_mode: str | None) -> MixedAutonomyRampEnv:
    env = MixedAutonomyRampEnv(render_mode=render_mode)
    env.reset(seed=0)
    return env


def _parallel_env(render_mode: str | None) -> MixedAutonomyRampParallelEnv:
    env = mixed_autonomy_env.parallel_env(render_mode=render_mode)
    env.reset(seed=0)
    return env


def _step(env: Env) -> None:
    """One step with every CAV keeping its lane at zero acceleration."""
    if isinstance(env, MixedAutonomyRampEnv):
        m = env.cfg.n_cavs
        env.step({"lane": np.full(m, KEEP_LANE), "accel": np.zeros(m)})
    else:
        env.step(
            {agent: {"lane": KEEP_LANE, "accel": np.zeros(1)} for agent in env.agents}
        )


MAKERS: dict[str, Callable[[str | None], Env]] = {
    "gymnasium": _gym_env,
    "pettingzoo": _parallel_env,
}


@pytest.mark.parametrize("api", MAKERS)
def test_render__rgb_array_frame_is_a_non_blank_uint8_image(api: str) -> None:
    env = MAKERS[api]("rgb_array")
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3
    assert frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5
    env.close()


@pytest.mark.parametrize("api", MAKERS)
def test_render__frame_changes_between_steps(api: str) -> None:
    env = MAKERS[api]("rgb_array")
    before = env.render()
    for _ in range(STEPS_BETWEEN_FRAMES):
        _step(env)
    after = env.render()
    assert after.shape == before.shape
    assert np.any(before != after)
    env.close()


@pytest.mark.parametrize("api", MAKERS)
def test_render__without_a_render_mode_raises(api: str) -> None:
    env = MAKERS[api](None)
    with pytest.raises(ValueError, match="render_mode"):
        env.render()
    env.close()


@pytest.mark.parametrize("api", MAKERS)
def test_close__is_idempotent_and_rendering_reopens(api: str) -> None:
    env = MAKERS[api]("rgb_array")
    env.render()
    env.close()
    env.close()
    assert env.render().dtype == np.uint8
    env.close()
