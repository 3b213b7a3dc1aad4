"""Feasibility ceiling: what the rule-based drivers achieve in the default traffic.

Runs each plan of ``mixed_autonomy_env.scripted`` through the centralised env
(lane commands read every Δ steps, as a learner's are) on ``--episodes`` seeds
and prints the CAV outcome rates (exit, crash, missed exit, timeout) with a 95 %
confidence interval over episodes::

    python benchmarks/feasibility.py --episodes 50 --plans slow_lane fast_lane
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from tqdm import tqdm

from hierarchical_agents.benchmark.outcomes import OUTCOMES
from hierarchical_agents.evaluation import TEST_SEED_BASE
from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.scripted import PLANS, ScriptedPolicy, drive_episode


def run_plan(plan: str, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """Per-episode outcome rates of one plan, episode k on ``seed + k``."""
    env = MixedAutonomyRampEnv()
    policy = ScriptedPolicy(env, plan)
    rates: dict[str, list[float]] = {name: [] for name in OUTCOMES}
    for k in tqdm(range(episodes), desc=plan, unit="episode", leave=False):
        metrics = drive_episode(policy, seed + k)
        for name in OUTCOMES:
            rates[name].append(metrics[name])
    return {name: np.asarray(values) for name, values in rates.items()}


def ci95(values: np.ndarray) -> float:
    """Half-width of the normal 95 % confidence interval of the mean."""
    return float(1.96 * values.std(ddof=1) / np.sqrt(len(values)))


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--episodes", type=int, default=50, help="episodes per plan")
    p.add_argument("--plans", nargs="+", choices=PLANS, default=list(PLANS))
    p.add_argument("--seed", type=int, default=TEST_SEED_BASE, help="first seed")
    args = p.parse_args()
    print(f"{args.episodes} episodes per plan, seeds {args.seed}..")
    print("| plan | exit | crash | missed exit | timeout | s/episode |")
    print("| --- | --- | --- | --- | --- | --- |")
    for plan in args.plans:
        start = time.perf_counter()
        rates = run_plan(plan, args.episodes, args.seed)
        seconds = (time.perf_counter() - start) / args.episodes
        cells = [
            f"{100 * rates[n].mean():.1f} ± {100 * ci95(rates[n]):.1f} %"
            for n in OUTCOMES
        ]
        print(f"| {plan} | " + " | ".join(cells) + f" | {seconds:.2f} |", flush=True)


if __name__ == "__main__":
    main()
