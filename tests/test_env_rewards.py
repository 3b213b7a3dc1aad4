"""The default rewards rank sensible driving above crawling, and both above crashing."""

from __future__ import annotations

import numpy as np
import pytest

from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.scripted import ScriptedDriver

CRAWL = {"cruise_speeds": (12.0, 18.0, 22.0), "ramp_speed": 12.0}


def _episode_rewards(plan: str, seed: int, **driver_kwargs) -> tuple[float, float]:
    """Mean per-CAV episode totals (L, F) of a scripted plan in default traffic."""
    env = MixedAutonomyRampEnv()
    env.reset(seed=seed)
    driver = ScriptedDriver(plan, **driver_kwargs)
    total_l = total_f = 0.0
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(driver.env_action(env.simulator))
        terms = info["reward_terms"]
        assert np.allclose(
            info["reward_L"], sum(v for k, v in terms.items() if k.startswith("L/"))
        )
        total_l += info["reward_L"].sum()
        total_f += info["reward_F"].sum()
        done = terminated or truncated
    return total_l / env.cfg.n_cavs, total_f / env.cfg.n_cavs


@pytest.fixture(scope="module")
def totals() -> dict[str, np.ndarray]:
    seeds = range(3)
    return {
        "sensible": np.mean([_episode_rewards("fast_lane", s) for s in seeds], 0),
        "crawl": np.mean([_episode_rewards("slow_lane", s, **CRAWL) for s in seeds], 0),
        "crash": np.mean([_episode_rewards("never_merge", s) for s in seeds], 0),
    }


def test_sensible_driving__beats_crawling_in_lane_0_in_both_dimensions(totals):
    sensible, crawl = totals["sensible"], totals["crawl"]
    assert (sensible > crawl + 5.0).all(), (sensible, crawl)


def test_crashing__scores_far_below_both(totals):
    for behaviour in ("sensible", "crawl"):
        assert (totals[behaviour] > totals["crash"] + 30.0).all(), totals
