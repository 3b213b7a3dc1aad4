"""Log lines that report a training cell's progress while it runs.

A cell of the paper profile trains for an hour or more inside a worker
process, where a tqdm bar would fight the top-level bar that counts cells. So a
cell prints a plain line every few episodes instead: episodes done, the
training success rate over the last lines' episodes, time per episode and an
estimate of the time left.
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
        self._start = clock()
        self._started_at = done
        self._successes: list[float] = []

    def episode_done(self, success_rate: float) -> None:
        """Count one finished episode (its CAVs' exit share, NaN if unknown)."""
        self.done += 1
        if math.isfinite(success_rate):
            self._successes.append(success_rate)
        if self.done % self.every and self.done != self.total:
            return
        per_episode = (self.clock() - self._start) / (self.done - self._started_at)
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
