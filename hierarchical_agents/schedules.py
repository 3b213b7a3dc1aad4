"""Exploration schedules (§IV-B, eq. "explore") and the replay's β schedule."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ExponentialSchedule:
    r"""Exponential decay from ``start`` to ``end`` over ``duration`` steps.

    .. math:: \epsilon_t = \epsilon_0 \exp\!\big(-\ln(\epsilon_0/\epsilon_T)\,
        t / T\big), \quad \epsilon_t = \epsilon_T \text{ for } t \ge T.

    (The paper prints the exponent's sign the other way round; this form decays
    from ε_0 to ε_T.) Used for ε (EG-GDDQN) and σ (EN-GDPG).

    Attributes:
        start: value at t = 0 (ε_0 or σ_0).
        end: value from t = T on (ε_T or σ_T).
        duration: T [steps of the dimension that owns the schedule].
    """

    start: float
    end: float
    duration: int

    def __post_init__(self) -> None:
        if not 0 < self.end <= self.start:
            raise ValueError(
                f"need 0 < end <= start, got start={self.start}, end={self.end}"
            )
        if self.duration < 1:
            raise ValueError(f"duration must be >= 1, got {self.duration}")

    def __call__(self, t: int) -> float:
        """Value at step ``t`` (t >= 0)."""
        if t >= self.duration:
            return self.end
        rate = math.log(self.start / self.end) / self.duration
        return self.start * math.exp(-rate * max(t, 0))


@dataclass(frozen=True)
class LinearSchedule:
    """Linear change from ``start`` to ``end`` over ``duration`` steps.

    Used for the importance-sampling exponent β of prioritised replay.

    Attributes:
        start: value at t = 0.
        end: value from t = T on.
        duration: T [steps of the dimension that owns the schedule].
    """

    start: float
    end: float
    duration: int

    def __post_init__(self) -> None:
        if self.duration < 1:
            raise ValueError(f"duration must be >= 1, got {self.duration}")

    def __call__(self, t: int) -> float:
        """Value at step ``t`` (t >= 0)."""
        fraction = min(max(t, 0) / self.duration, 1.0)
        return self.start + fraction * (self.end - self.start)
