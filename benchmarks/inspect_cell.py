r"""Where a trained cell's CAVs fail: lane traces, stops and L's Q-values.

Replays the first ``--episodes`` greedy test episodes of one benchmark cell
(its seeds, env and tested model, or the rule-based row's driver; see
``hierarchical_agents.benchmark.diagnostics``) and prints, as markdown:

1. the outcome counts and each trip's lanes along the road (``x:lane`` where
   the CAV entered each lane; lane -1 is the auxiliary lane, the acceleration
   lane near the start and the deceleration lane near the end), where it was
   last seen and its last lane command with how long before the end it came
   and the CAV's κ toward the front and rear neighbour of the lane the
   command points to (1: a gap of at most half the safe distance, or a
   vehicle alongside), the failed trips only unless ``--all-trips``; then how
   many crashes
   happened in the step of a lane decision, by command;
2. where stopped CAVs first came to rest, and how many lane changes the
   trips started, how many of them at rest;
3. for a hierarchical learner, L's mean Q-values per lane and position bin
   between ``--x-from`` and ``--x-to``, how often each command is the greedy
   one, how often the greedy command is one the road ignores there (the env
   runs "keep"), how often a lane mask would turn that decision into a
   change (the best allowed command is not "keep"), how often the model
   takes a change among the decisions where the road allows it, how far
   an ignored command moves F's acceleration through its a_L feature, and how
   often the neighbours decide the command (it differs from the one the model
   gives with its L graph cut to self-loops)::

    python benchmarks/inspect_cell.py results/quick/cells/PAH-MLGAT/seed_3 \\
        --episodes 4 --x-from 400 --x-to 900
"""

from __future__ import annotations

import argparse
import math
from collections import Counter

import torch

from hierarchical_agents.benchmark.diagnostics import (
    LANE_COMMANDS,
    STOPPED_SPEED,
    Replay,
    q_values_by_position,
    replay_cell,
)


def print_trips(record: Replay, all_trips: bool) -> None:
    """Outcome counts, then one line per (failed) trip."""
    counts = Counter(t.outcome or "unfinished" for t in record.trips)
    print(
        f"{len(record.trips)} trips: "
        + ", ".join(f"{n} {o}" for o, n in counts.items())
    )
    print(
        "\n| episode | uid | outcome | lanes (x [m]:lane) | last seen (x [m]:lane) "
        "| last lane command (s before the end; κ front / rear toward its lane) |\n"
        "| --- | --- | --- | --- | --- | --- |"
    )
    for t in record.trips:
        if all_trips or t.outcome != "exited":
            lanes = " ".join(f"{x:.0f}:{lane}" for x, lane in t.lanes)
            command = "none"
            if t.last_command is not None:
                front, rear = t.command_kappa
                command = (
                    f"{t.last_command} ({t.command_age:.1f}; {front:.2f} / {rear:.2f})"
                )
            print(
                f"| {t.episode} | {t.uid} | {t.outcome} | {lanes} "
                f"| {t.end_x:.0f}:{t.end_lane} | {command} |"
            )
    crashes = Counter(
        t.last_command
        for t in record.trips
        if t.outcome == "crashed" and t.command_age == 0.0
    )
    n_crashed = counts["crashed"]
    if n_crashed:
        on_step = ", ".join(f"{n} {c}" for c, n in sorted(crashes.items()))
        print(
            f"\n{sum(crashes.values())} of {n_crashed} crashes in the step of a lane "
            f"decision: {on_step or 'none'}"
        )


def print_stops(record: Replay) -> None:
    """Where the CAVs that came to rest first stopped."""
    stopped = [t for t in record.trips if t.stop_x is not None]
    print(f"\n{len(stopped)} trips came to rest\n")
    if stopped:
        print(
            "| episode | uid | outcome | stopped at x [m] |\n| --- | --- | --- | --- |"
        )
        for t in stopped:
            print(f"| {t.episode} | {t.uid} | {t.outcome} | {t.stop_x:.1f} |")


def print_lane_changes(record: Replay) -> None:
    """How many lane changes the trips started, and how many of them at rest."""
    speeds = [v for t in record.trips for _, v in t.lane_change_starts]
    at_rest = [
        t
        for t in record.trips
        if any(v < STOPPED_SPEED for _, v in t.lane_change_starts)
    ]
    n_rest = sum(v < STOPPED_SPEED for v in speeds)
    per_trip = len(speeds) / len(record.trips) if record.trips else math.nan
    print(
        f"\n{len(speeds)} lane changes started ({_number(per_trip)} per trip), "
        f"{n_rest} of them at rest (below {STOPPED_SPEED} m/s) in {len(at_rest)} trips"
    )


def print_q_values(
    record: Replay, bin_width: float, x_from: float, x_to: float
) -> None:
    """L's mean Q-values per lane and position bin."""
    if not record.decisions:
        print("\nno L Q-values: the model is not a hierarchical (PAH) learner")
        return
    rows = [
        r
        for r in q_values_by_position(record.decisions, bin_width)
        if x_from <= r["x_from"] and r["x_to"] <= x_to
    ]
    q_heads = " | ".join(f"Q {c}" for c in LANE_COMMANDS)
    shares = " / ".join(LANE_COMMANDS)
    print(
        f"\n| lane | x [m] | n | {q_heads} | right − keep | greedy {shares} "
        "| greedy ignored | masked: a change | left / right taken where allowed "
        "| F's mean abs(Δa) on ignored [m/s²] | decided by the edges |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "| --- |"
    )
    for r in rows:
        q = " | ".join(f"{r[f'q_{c}']:.2f}" for c in LANE_COMMANDS)
        share = " / ".join(f"{r[f'share_{c}']:.2f}" for c in LANE_COMMANDS)
        print(
            f"| {r['lane']} | {r['x_from']:.0f}–{r['x_to']:.0f} | {r['n']} | {q} "
            f"| {r['right_minus_keep']:+.2f} | {share} | {r['share_ignored']:.2f} "
            f"| {r['share_masked_change']:.2f} "
            f"| {_number(r['taken_left'])} / {_number(r['taken_right'])} "
            f"| {_number(r['accel_shift_ignored'])} "
            f"| {r['share_decided_by_edges']:.2f} |"
        )


def _number(value: float) -> str:
    """Two decimals, or "–" for NaN (nothing to average)."""
    return "–" if math.isnan(value) else f"{value:.2f}"


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("cell", help="a cell's folder: <out>/cells/<algorithm>/seed_<s>")
    p.add_argument("--episodes", type=int, default=4, help="test episodes to replay")
    p.add_argument("--all-trips", action="store_true", help="list exited trips too")
    p.add_argument("--bin", type=float, default=50.0, help="position bin [m]")
    p.add_argument("--x-from", type=float, default=0.0, help="first bin's start [m]")
    p.add_argument(
        "--x-to", type=float, default=float("inf"), help="last bin's end [m]"
    )
    args = p.parse_args()
    torch.set_num_threads(1)
    record = replay_cell(args.cell, args.episodes)
    print_trips(record, args.all_trips)
    print_stops(record)
    print_lane_changes(record)
    print_q_values(record, args.bin, args.x_from, args.x_to)


if __name__ == "__main__":
    main()
