"""The progress lines a training cell prints: cadence, rates and time left."""

from __future__ import annotations

import math

import pytest

from hierarchical_agents.benchmark.progress import EpisodeProgress, format_seconds


class FakeClock:
    """A clock [s] that the test advances by hand."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now


def make_progress(total: int, every: int, done: int = 0, start: float = 0.0):
    clock, lines = FakeClock(start), []
    progress = EpisodeProgress(
        "PAH-MLGAT seed 0",
        total,
        done=done,
        every=every,
        clock=clock,
        write=lines.append,
    )
    return progress, clock, lines


def run_episodes(progress, clock, n: int, seconds_each: float, success: float) -> None:
    for _ in range(n):
        clock.now += seconds_each
        progress.episode_done(success)


@pytest.mark.parametrize(
    ("seconds", "text"),
    [
        (12.4, "12s"),
        (250.0, "4m10s"),
        (3900.0, "1h05m"),
        (math.inf, "?"),
        (math.nan, "?"),
    ],
)
def test_format_seconds(seconds, text):
    assert format_seconds(seconds) == text


def test_lines_every_n_episodes_and_at_the_last():
    progress, clock, lines = make_progress(total=25, every=10)
    run_episodes(progress, clock, 25, seconds_each=2.0, success=0.5)
    assert [line.split(",")[0] for line in lines] == [
        "PAH-MLGAT seed 0: episode 10/25",
        "PAH-MLGAT seed 0: episode 20/25",
        "PAH-MLGAT seed 0: episode 25/25",
    ]
    assert lines[0] == (
        "PAH-MLGAT seed 0: episode 10/25, training success 50 % over the last 10, "
        "2.0 s/episode, 30s left"
    )
    assert lines[-1].endswith("over the last 5, 2.0 s/episode, 0s left")


def test_rate_and_time_left_come_from_the_last_lines_episodes():
    # Episodes slow from 1 s to 3 s: the second line's rate and estimate follow
    # the slower episodes, not the mean of both windows (2 s).
    progress, clock, lines = make_progress(total=100, every=10)
    run_episodes(progress, clock, 10, seconds_each=1.0, success=0.0)
    run_episodes(progress, clock, 10, seconds_each=3.0, success=1.0)
    assert lines[0].endswith(
        "training success 0 % over the last 10, 1.0 s/episode, 1m30s left"
    )
    assert lines[1].endswith(
        "training success 100 % over the last 10, 3.0 s/episode, 4m00s left"
    )


def test_resumed_cell_counts_from_its_checkpoint():
    # Resumed 1000 s into the run: the time before the resume does not count.
    progress, clock, lines = make_progress(total=50, every=10, done=30, start=1000.0)
    run_episodes(progress, clock, 10, seconds_each=4.0, success=1.0)
    assert lines == [
        "PAH-MLGAT seed 0: episode 40/50, training success 100 % over the last 10, "
        "4.0 s/episode, 40s left"
    ]


def test_unknown_success_rates_are_left_out():
    progress, clock, lines = make_progress(total=20, every=4)
    for success in (1.0, math.nan, 0.0, math.nan):
        clock.now += 1.0
        progress.episode_done(success)
    run_episodes(progress, clock, 4, seconds_each=1.0, success=math.nan)
    assert "training success 50 % over the last 2," in lines[0]
    assert "training success unknown," in lines[1]
