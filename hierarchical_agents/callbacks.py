"""Callback helpers: SB3 callbacks work on these algorithms as they are.

``stable_baselines3.common.callbacks.CheckpointCallback`` (with
``save_replay_buffer=True``), ``CallbackList``, ``StopTrainingOnMaxEpisodes``-style
custom callbacks and plain functions all plug into ``learn(callback=...)``.
SB3's own progress bar callback needs a ``VecEnv``; ``ProgressBarCallback`` here
does the same on a plain gymnasium env.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    ConvertCallback,
)
from tqdm.auto import tqdm


class ProgressBarCallback(BaseCallback):
    """A tqdm progress bar over env steps, with the last episode's rewards.

    Args:
        total_timesteps: steps this ``learn`` call runs.
    """

    def __init__(self, total_timesteps: int) -> None:
        super().__init__()
        self.total_timesteps = total_timesteps
        self.pbar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.pbar = tqdm(total=self.total_timesteps, unit="step", dynamic_ncols=True)

    def _on_step(self) -> bool:
        assert self.pbar is not None
        self.pbar.update(1)
        summary = self.locals.get("episode_summary")
        if summary:
            self.pbar.set_postfix(summary, refresh=False)
        return True

    def _on_training_end(self) -> None:
        if self.pbar is not None:
            self.pbar.close()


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
