"""Budgets of the benchmark: which algorithms, seeds and episodes to run."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams
from hierarchical_agents.registry import ALGORITHMS

PAPER_EPISODES = 1000
"""Table III's training length, which its exploration schedules are sized for."""

ALL_ALGORITHMS = tuple(ALGORITHMS)
"""Table II's six algorithms, in its order."""

RULE_BASED = "Rule-based"
"""Table IV's reference row, not learned: the ``slow_lane`` plan of
``mixed_autonomy_env.scripted`` (merge, keep lane 0, exit), tested on the same
episodes as the algorithms. It reads the simulator's state, not the graph."""

RULE_BASED_PLAN = "slow_lane"
"""The scripted plan of the rule-based row (the best in the default traffic,
docs/environment.md § "Feasibility")."""

ALL_ROWS = (*ALL_ALGORITHMS, RULE_BASED)
"""What a profile may run: the six algorithms and the rule-based row."""


@dataclass(frozen=True)
class Profile:
    """One benchmark budget.

    Attributes:
        name: Profile name.
        algorithms: Algorithms of Table II to run, and ``RULE_BASED`` for the
            rule-based reference row (tested on each seed's test episodes).
        seeds: Training seeds; one cell per algorithm and seed.
        train_episodes: Training episodes per cell.
        test_episodes: Greedy test episodes per trained model (the paper: 10).
        checkpoint_every: Save a resumable checkpoint every this many episodes.
        scale_exploration: Shrink Table III's exploration lengths (ε and σ
            decay steps) by ``train_episodes / 1000``, so that exploration
            takes the same share of a shorter run as of the paper's; off for
            the paper profile, which uses Table III as it is.
        validate_every: Validate greedily every this many episodes and test
            the best validated model instead of the final one; 0: off.
        validate_episodes: Greedy episodes per validation.
    """

    name: str
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    train_episodes: int
    test_episodes: int = 10
    checkpoint_every: int = 10
    scale_exploration: bool = True
    validate_every: int = 0
    validate_episodes: int = 10

    def with_changes(self, **changes: Any) -> Profile:
        """A copy with some fields replaced (validated like the original)."""
        return replace(self, **changes)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.algorithms) - set(ALL_ROWS))
        if unknown:
            raise ValueError(
                f"unknown algorithm(s) {unknown}; valid names: {list(ALL_ROWS)}"
            )
        if not self.algorithms or not self.seeds:
            raise ValueError("a profile needs at least one algorithm and one seed")
        for name in (
            "train_episodes",
            "test_episodes",
            "checkpoint_every",
            "validate_episodes",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r}: allowed an integer >= 1")
        if not isinstance(self.validate_every, int) or self.validate_every < 0:
            raise ValueError(
                f"validate_every={self.validate_every!r}: allowed an integer >= 0"
            )


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        "smoke",
        ALL_ROWS,
        seeds=(0,),
        train_episodes=10,
        test_episodes=10,
        checkpoint_every=1,
    ),
    "quick": Profile(
        "quick",
        ALL_ROWS,
        seeds=(0, 1, 2),
        train_episodes=100,
        checkpoint_every=10,
    ),
    "paper": Profile(
        "paper",
        ALL_ROWS,
        seeds=(0, 1, 2, 3, 4),
        train_episodes=PAPER_EPISODES,
        checkpoint_every=25,
        scale_exploration=False,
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


def exploration_overrides(algorithm: str, profile: Profile) -> dict[str, Any]:
    """Constructor overrides that scale the exploration schedules to the budget.

    Returns ``{}`` when the profile does not scale exploration.
    """
    if not profile.scale_exploration or algorithm == RULE_BASED:
        return {}
    fraction = min(1.0, profile.train_episodes / PAPER_EPISODES)
    lane_steps = max(1, round(DQNHyperparams().exploration_steps * fraction))
    if algorithm == "D3QN":
        return {"dqn": {"exploration_steps": lane_steps}}
    noise_steps = max(1, round(DDPGHyperparams().noise_steps * fraction))
    return {
        "lane": {"exploration_steps": lane_steps},
        "follow": {"noise_steps": noise_steps},
    }
