"""Log lines that report a training cell's progress while it runs.

A cell of the paper profile trains for an hour or more inside a worker
process, where a tqdm bar would fight the top-level bar that counts cells. So a
cell prints a plain line every few episodes instead: episodes done, the
training success rate and the time per episode over the episodes since the
previous line, and an estimate of the time left at that rate. The rate of the
last line's episodes, not the run's mean, makes the estimate: an episode costs
more as the run goes on (episodes lengthen as the CAVs learn to drive the whole
road, and a shared host may slow down), so the mean since the start
underestimates what is left.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

LINES_PER_CELL = 20
"""A cell prints about this many progress lines over its budget."""


def format_seconds(seconds: float) -> str:
    """``1h05m``, ``4m10s`` or ``12s``."""
    if not math.isfinite(seconds):
        return "?"
    seconds = round(seconds)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours}h{minutes:02d}m"
    if minutes:
        return f"{minutes}m{secs:02d}s"
    return f"{secs}s"


class EpisodeProgress:
    """Prints a progress line every ``every`` training episodes.

    Args:
        name: What trains, e.g. ``"PAH-MLGAT seed 0"``.
        total: Episodes in the budget.
        done: Episodes already done (a resumed cell).
        every: Episodes between lines; default ``total / LINES_PER_CELL``.
        clock: Time source [s] (tests pass a fake one).
        write: Where lines go (default ``print`` with flush).
    """

    def __init__(
        self,
        name: str,
        total: int,
        done: int = 0,
        every: int | None = None,
        clock: Callable[[], float] = time.perf_counter,
        write: Callable[[str], None] | None = None,
    ) -> None:
        self.name = name
        self.total = total
        self.done = done
        self.every = every or max(1, total // LINES_PER_CELL)
        self.clock = clock
        self.write = write or (lambda line: print(line, flush=True))
        self._last_time = clock()
        self._last_done = done
        self._successes: list[float] = []

    def episode_done(self, success_rate: float) -> None:
        """Count one finished episode (its CAVs' exit share, NaN if unknown)."""
        self.done += 1
        if math.isfinite(success_rate):
            self._successes.append(success_rate)
        if self.done % self.every and self.done != self.total:
            return
        now = self.clock()
        per_episode = (now - self._last_time) / (self.done - self._last_done)
        self._last_time, self._last_done = now, self.done
        left = per_episode * max(0, self.total - self.done)
        n = len(self._successes)
        success = (
            f"training success {100 * sum(self._successes) / n:.0f} % over the last {n}"
            if n
            else "training success unknown"
        )
        self.write(
            f"{self.name}: episode {self.done}/{self.total}, {success}, "
            f"{per_episode:.1f} s/episode, {format_seconds(left)} left"
        )
        self._successes.clear()
