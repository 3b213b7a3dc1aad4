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


def _guarded_merge_beside_an_hv(penalty: float) -> tuple[float, float, int]:
    """L reward, its guard term and the refusals of 10 steps of "merge" commands
    by a CAV that has an HV alongside in lane 0 (the guard refuses each)."""
    env = MixedAutonomyRampEnv(
        config={
            "hv_flows": (0.0, 0.0, 0.0),
            "n_cavs": 1,
            "max_vehicles": 4,
            "cav_safe_braking": 5.0,
            "reward": {"guard_refusal_penalty": penalty},
        }
    )
    _, info = env.reset(seed=0)
    sim = env.simulator
    sim.state.x[0] = 100.0
    sim.add_vehicle(0, 100.0, float(sim.state.speed[0]), float(sim.state.speed[0]))
    reward_l = guard = 0.0
    refusals = 0
    for _ in range(10):
        decides = bool(info["lane_decision"][0])
        _, _, _, _, info = env.step({"lane": np.array([0]), "accel": np.zeros(1)})
        refusals += decides and bool(info["lane_command_ignored"][0])
        reward_l += float(info["reward_L"][0])
        guard += float(info["reward_terms"]["L/guard_refusal"][0])
    return reward_l, guard, refusals


def test_guard_refusal_penalty__charges_the_l_reward_once_per_refused_decision():
    free_l, free_guard, free_refusals = _guarded_merge_beside_an_hv(0.0)
    charged_l, charged_guard, refusals = _guarded_merge_beside_an_hv(7.0)
    assert refusals == free_refusals == 2  # decisions at steps 0 and 5
    assert free_guard == 0.0
    # Both windows have closed after 10 steps (the 11th step decides again).
    assert charged_guard == pytest.approx(-7.0 * refusals)
    assert charged_l == pytest.approx(free_l - 7.0 * refusals)
