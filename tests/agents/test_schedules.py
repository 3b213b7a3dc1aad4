from __future__ import annotations

import numpy as np
import pytest

from hierarchical_agents import ExponentialSchedule
from hierarchical_agents.schedules import LinearSchedule


@pytest.mark.parametrize(
    ("start", "end", "T"), [(0.6, 0.02, 140_000), (0.5, 0.05, 700_000)]
)
def test_schedule__start_end_and_monotone(start, end, T) -> None:
    s = ExponentialSchedule(start, end, T)
    assert s(0) == pytest.approx(start)
    assert s(T) == pytest.approx(end)
    assert s(10 * T) == end
    values = np.array([s(t) for t in np.linspace(0, T, 101).astype(int)])
    assert np.all(np.diff(values) < 0)
    assert s(T // 2) == pytest.approx(np.sqrt(start * end))


@pytest.mark.parametrize(
    ("start", "end", "T"), [(0.1, 0.5, 10), (0.5, 0.0, 10), (0.5, 0.1, 0)]
)
def test_schedule__bad_arguments_raise(start, end, T) -> None:
    with pytest.raises(ValueError):
        ExponentialSchedule(start, end, T)


def test_linear_schedule__rises_to_its_end_and_stays() -> None:
    beta = LinearSchedule(0.4, 1.0, 100)
    assert beta(0) == pytest.approx(0.4)
    assert beta(50) == pytest.approx(0.7)
    assert beta(100) == beta(10_000) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="duration"):
        LinearSchedule(0.4, 1.0, 0)
