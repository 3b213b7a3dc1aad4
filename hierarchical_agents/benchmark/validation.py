"""Model selection during training: greedy validation episodes, best model kept.

SB3's ``EvalCallback`` does this for a ``VecEnv`` and SB3's ``predict``; the
algorithms here act on the env's Dict observation with the lane-decision flags
of ``info``, so the benchmark validates with :func:`~hierarchical_agents.
evaluation.evaluate` instead. What it keeps follows ``EvalCallback``: the
model with the best validation score is saved as ``best_model.zip``.

The score is the share of CAVs that exit over the validation episodes (ties go
to the later model, which trained longer). The episodes are the same at every
validation (fixed seeds), so two validations compare models, not traffic.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym

from hierarchical_agents.benchmark.outcomes import seed_means
from hierarchical_agents.evaluation import evaluate

VALIDATION_FILE = "validation.csv"
BEST_MODEL_FILE = "best_model.zip"


class Validation:
    """Validates a training model and keeps the best one.

    Args:
        env: The validation env (not the training env).
        n_episodes: Greedy episodes per validation.
        seed: Seed of the first episode (episode k adds k).
        rows: Earlier validations (a resumed cell), oldest first.
    """

    def __init__(
        self,
        env: gym.Env,
        n_episodes: int,
        seed: int,
        rows: list[dict[str, float]] | None = None,
    ) -> None:
        self.env = env
        self.n_episodes = n_episodes
        self.seed = seed
        self.rows = list(rows or [])

    @property
    def best(self) -> dict[str, float] | None:
        """The row of the best validation so far (None before the first)."""
        best = None
        for row in self.rows:
            if best is None or row["success_rate"] >= best["success_rate"]:
                best = row
        return best

    def __call__(self, model: Any, save_best: Callable[[], None]) -> dict[str, float]:
        """Validate ``model``; call ``save_best`` when it is the best so far.

        Returns:
            The new row: ``episode``, ``steps`` and the mean outcome shares
            over the episodes (:func:`~hierarchical_agents.benchmark.outcomes.
            seed_means`).
        """
        results = evaluate(model, self.env, n_episodes=self.n_episodes, seed=self.seed)
        row = {
            "episode": float(model.num_episodes),
            "steps": float(model.num_timesteps),
            **seed_means(results),
        }
        self.rows = [r for r in self.rows if r["episode"] != row["episode"]]
        self.rows.append(row)
        if self.best is row:
            save_best()
        return row
