"""Callback helpers: SB3 callbacks work on these algorithms as they are.

``stable_baselines3.common.callbacks.CheckpointCallback`` (with
``save_replay_buffer=True``), ``CallbackList``, ``StopTrainingOnMaxEpisodes``-style
custom callbacks and plain functions all plug into ``learn(callback=...)``.
SB3's own progress bar callback needs a ``VecEnv``; ``ProgressBarCallback`` here
does the same on a plain gymnasium env. SB3's episode-counting callbacks read a
``VecEnv``'s ``dones``; ``StopTrainingOnEpisodes`` and
``EpisodeCheckpointCallback`` count the algorithms' own finished episodes.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    ConvertCallback,
)
from tqdm.auto import tqdm


def episode_ended(callback: BaseCallback) -> bool:
    """Whether the step just taken ended an episode."""
    return bool(callback.locals.get("terminated") or callback.locals.get("truncated"))


class ProgressBarCallback(BaseCallback):
    """A tqdm progress bar over env steps or episodes, with the last episode's rewards.

    Args:
        total: steps (or episodes) this ``learn`` call runs.
        unit: ``"step"`` or ``"episode"``.
    """

    def __init__(self, total: int, unit: str = "step") -> None:
        super().__init__()
        if unit not in ("step", "episode"):
            raise ValueError(f"unit must be 'step' or 'episode', got {unit!r}")
        self.total = total
        self.unit = unit
        self.pbar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.pbar = tqdm(total=self.total, unit=self.unit, dynamic_ncols=True)

    def _on_step(self) -> bool:
        assert self.pbar is not None
        if self.unit == "step" or episode_ended(self):
            self.pbar.update(1)
        summary = self.locals.get("episode_summary")
        if summary:
            self.pbar.set_postfix(summary, refresh=False)
        return True

    def _on_training_end(self) -> None:
        if self.pbar is not None:
            self.pbar.close()


class StopTrainingOnEpisodes(BaseCallback):
    """Stop ``learn`` once ``max_episodes`` episodes have ended in it.

    Args:
        max_episodes: episodes to train for.
    """

    def __init__(self, max_episodes: int) -> None:
        super().__init__()
        if max_episodes < 1:
            raise ValueError(f"max_episodes must be >= 1, got {max_episodes}")
        self.max_episodes = max_episodes
        self.n_episodes = 0

    def _on_step(self) -> bool:
        self.n_episodes += episode_ended(self)
        return self.n_episodes < self.max_episodes


class EpisodeCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback``, saving every ``every_episodes`` episodes.

    Files are named as SB3 names them (``<prefix>_<steps>_steps.zip``). With
    ``save_replay_buffer=True`` only the latest checkpoint keeps its replay
    buffer (``keep_all_replay_buffers=False``): each one holds up to the whole
    buffer, so keeping all would grow the folder by that much per checkpoint.

    Args:
        every_episodes: episodes between checkpoints (of the model's count).
        keep_all_replay_buffers: keep the buffer file of every checkpoint.
        **kwargs: ``CheckpointCallback`` arguments other than ``save_freq``.
    """

    def __init__(
        self, every_episodes: int, keep_all_replay_buffers: bool = False, **kwargs: Any
    ) -> None:
        super().__init__(save_freq=1, **kwargs)
        if every_episodes < 1:
            raise ValueError(f"every_episodes must be >= 1, got {every_episodes}")
        self.every_episodes = every_episodes
        self.keep_all_replay_buffers = keep_all_replay_buffers
        self._last_replay_buffer: str | None = None

    def _on_step(self) -> bool:
        if not (
            episode_ended(self) and self.model.num_episodes % self.every_episodes == 0
        ):
            return True
        result = super()._on_step()
        if self.save_replay_buffer and not self.keep_all_replay_buffers:
            current = self._checkpoint_path("replay_buffer_", extension="pkl")
            if self._last_replay_buffer not in (None, current):
                os.remove(self._last_replay_buffer)
            self._last_replay_buffer = current
        return result


def make_callback(
    callback: BaseCallback
    | list[BaseCallback]
    | Callable[[dict[str, Any], dict[str, Any]], bool]
    | None,
    progress_bar: int | None,
) -> BaseCallback:
    """Wrap whatever ``learn`` received into one callback (SB3's rules).

    Args:
        callback: a callback, a list of them, an old-style function or None.
        progress_bar: total steps for a progress bar, or None for none.
    """
    if isinstance(callback, list):
        callbacks = list(callback)
    elif isinstance(callback, BaseCallback):
        callbacks = [callback]
    elif callback is None:
        callbacks = []
    else:
        callbacks = [ConvertCallback(callback)]
    if progress_bar is not None:
        callbacks.append(ProgressBarCallback(progress_bar))
    return CallbackList(callbacks)
