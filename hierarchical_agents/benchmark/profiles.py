"""Budgets of the benchmark: which algorithms, seeds and episodes to run."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from hierarchical_agents.registry import ALGORITHMS

ALL_ALGORITHMS = tuple(ALGORITHMS)
"""Table II's six algorithms, in its order."""


@dataclass(frozen=True)
class Profile:
    """One benchmark budget.

    Attributes:
        name: Profile name.
        algorithms: Algorithms of Table II to run.
        seeds: Training seeds; one cell per algorithm and seed.
        train_episodes: Training episodes per cell.
        test_episodes: Greedy test episodes per trained model (the paper: 10).
        checkpoint_every: Save a resumable checkpoint every this many episodes.
        overrides: Constructor overrides applied to every algorithm (e.g.
            smaller warm-up phases for short budgets), by algorithm class:
            ``{"PAH": {...}, "D3QN": {...}}``.
    """

    name: str
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    train_episodes: int
    test_episodes: int = 10
    checkpoint_every: int = 10
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)

    def with_changes(self, **changes: Any) -> Profile:
        """A copy with some fields replaced (validated like the original)."""
        return replace(self, **changes)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.algorithms) - set(ALL_ALGORITHMS))
        if unknown:
            raise ValueError(
                f"unknown algorithm(s) {unknown}; valid names: {list(ALL_ALGORITHMS)}"
            )
        if not self.algorithms or not self.seeds:
            raise ValueError("a profile needs at least one algorithm and one seed")
        for name in ("train_episodes", "test_episodes", "checkpoint_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r}: allowed an integer >= 1")


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        "smoke",
        ALL_ALGORITHMS,
        seeds=(0,),
        train_episodes=2,
        test_episodes=10,
        checkpoint_every=1,
    ),
    "quick": Profile(
        "quick",
        ALL_ALGORITHMS,
        seeds=(0, 1, 2),
        train_episodes=60,
        checkpoint_every=10,
    ),
    "paper": Profile(
        "paper",
        ALL_ALGORITHMS,
        seeds=(0, 1, 2, 3, 4),
        train_episodes=1000,
        checkpoint_every=25,
    ),
}
"""``smoke``: every algorithm once, minutes; ``quick``: 3 seeds, hours;
``paper``: Table III's budget (1000 episodes, 5 seeds)."""


def get_profile(name: str) -> Profile:
    """The profile called ``name``.

    Raises:
        ValueError: For an unknown name (the message lists the valid ones).
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; valid: {list(PROFILES)}")
    return PROFILES[name]
