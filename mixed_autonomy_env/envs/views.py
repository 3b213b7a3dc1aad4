"""Pieces both API views share: seeds, per-slot infos and rendering."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from mixed_autonomy_env.envs.core import SlotStep
from mixed_autonomy_env.sim.state import TrafficState

METRICS_KEY = "metrics"
"""Info key of the episode metrics, set on the last step (docs/environment.md
§ "Metrics"). Not ``"episode"``: gymnasium's ``RecordEpisodeStatistics`` and
SB3's ``Monitor`` own that key and write ``{r, l, t}`` there."""


def check_seed(seed: Any) -> int | None:
    """Validate a reset seed, the same way for both views.

    Args:
        seed: ``None`` or a non-negative integer (Python or NumPy).

    Returns:
        ``None`` or the seed as a Python ``int``.

    Raises:
        ValueError: On a negative, float, bool or non-numeric seed, naming it.
    """
    if seed is None:
        return None
    ok = isinstance(seed, numbers.Integral) and not isinstance(seed, bool | np.bool_)
    if not ok or int(seed) < 0:
        raise ValueError(
            f"seed={seed!r} ({type(seed).__name__}): the seed must be None or a "
            "non-negative integer"
        )
    return int(seed)


def slot_info(result: SlotStep, state: TrafficState, i: int) -> dict:
    """The info dict of CAV slot ``i`` (PettingZoo) after a step or reset."""
    info = {
        "lane_decision": bool(result.lane_decision[i]),
        "lane_command_ignored": bool(result.lane_command_ignored[i]),
        "lane_action_mask": result.lane_action_mask[i].copy(),
        "reward_L": float(result.reward_L[i]),
        "reward_F": float(result.reward_F[i]),
        "reward_terms": {k: float(v[i]) for k, v in result.reward_terms.items()},
        "outcome": str(result.outcome[i]),
        "position": float(state.x[i]),
        "lane": int(state.reference_lane[i]),
        "speed": float(state.speed[i]),
    }
    if result.metrics is not None:
        info[METRICS_KEY] = dict(result.metrics)
    return info


def joint_info(result: SlotStep, state: TrafficState, n_cavs: int) -> dict:
    """The info dict of the centralised view: per-slot arrays of length M."""
    m = n_cavs
    info = {
        "lane_decision": result.lane_decision.copy(),
        "lane_command_ignored": result.lane_command_ignored.copy(),
        "lane_action_mask": result.lane_action_mask.copy(),
        "reward_L": result.reward_L.copy(),
        "reward_F": result.reward_F.copy(),
        "reward_terms": {k: v.copy() for k, v in result.reward_terms.items()},
        "outcome": tuple(result.outcome.tolist()),  # str labels per slot
        "done_slots": result.terminated | result.truncated,
        "position": state.x[:m].copy(),
        "lane": state.reference_lane[:m].copy(),
        "speed": state.speed[:m].copy(),
    }
    if result.metrics is not None:
        info[METRICS_KEY] = dict(result.metrics)
    return info


class RenderingMixin:
    """``render_mode`` handling with highway-env's graphics (lazy import)."""

    render_modes = ("human", "rgb_array")

    def _init_rendering(self, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.render_modes:
            raise ValueError(
                f"render_mode={render_mode!r}: allowed None or {self.render_modes}"
            )
        self.render_mode = render_mode
        self._renderer = None

    def render(self) -> np.ndarray | None:
        """An H×W×3 uint8 frame (``"rgb_array"``) or a window update (``"human"``)."""
        if self.render_mode is None:
            raise ValueError("render() needs render_mode='rgb_array' or 'human'")
        if self._renderer is None:
            from mixed_autonomy_env.rendering import TrafficRenderer

            self._renderer = TrafficRenderer(self.cfg, self.render_mode)
        sim = self._episode.sim
        return self._renderer.render(sim.state, time=sim.time)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/deepcopy state without the renderer (pygame surfaces).

        The copy draws with a renderer of its own, built on its first
        ``render()``.
        """
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def _render_if_human(self) -> None:
        if self.render_mode == "human":
            self.render()

    def close(self) -> None:
        """Close the window or the off-screen renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
