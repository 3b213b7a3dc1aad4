"""Training stability per seed: the last window's success against the best one.

A run that learns the task and then loses it ends below its best stretch of
training. This table puts, for each training run, the success rate of its last
window of episodes next to its best window (sliding, all full windows of the
run), so a late decline is read off rather than guessed from the curves. The
window is a tenth of the run (100 episodes at the paper's 1000), so one table
serves every profile. Training success is the exploring policy's, not the
greedy test's.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

SUCCESS = "episode/success_rate"
"""The training log's column of the per-episode CAV exit share."""


def window_length(n_episodes: int) -> int:
    """Episodes per window: a tenth of the run, at least one."""
    return max(1, n_episodes // 10)


def seed_stability(rows: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Last and best sliding-window training success of one run.

    Args:
        rows: The run's training-episode rows, in order.

    Returns:
        ``episodes``, ``window`` [episodes], ``last`` and ``best`` (window means
        of the exit share [fraction]) and ``drop`` (``best − last``
        [fraction], ≥ 0).

    Raises:
        ValueError: If the run has no training episode.
    """
    if not rows:
        raise ValueError("a training run without episodes has no stability")
    success = np.array([float(r[SUCCESS]) for r in rows])
    window = window_length(len(success))
    means = np.convolve(success, np.ones(window) / window, mode="valid")
    last, best = float(means[-1]), float(means.max())
    return {
        "episodes": len(success),
        "window": window,
        "last": last,
        "best": best,
        "drop": best - last,
    }


def stability_rows(
    logs: Mapping[str, Mapping[int, Sequence[Mapping[str, float]]]],
) -> list[dict]:
    """One row per algorithm and seed with a training log.

    Args:
        logs: ``{algorithm: {seed: training-episode rows}}``; runs without
            episodes (the rule-based row) are left out.

    Returns:
        Rows with ``algorithm``, ``seed`` and :func:`seed_stability`'s keys.
    """
    return [
        {"algorithm": algorithm, "seed": seed, **seed_stability(by_seed[seed])}
        for algorithm, by_seed in logs.items()
        for seed in sorted(by_seed)
        if by_seed[seed]
    ]


def to_markdown(rows: Sequence[Mapping]) -> str:
    """The stability table as Markdown (shares in %, the drop in points)."""
    head = [
        "Algorithm",
        "seed",
        "episodes",
        "window",
        "training success, last window",
        "best window",
        "drop [points]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        cells = [
            row["algorithm"],
            str(row["seed"]),
            str(row["episodes"]),
            str(row["window"]),
            f"{100 * row['last']:.1f} %",
            f"{100 * row['best']:.1f} %",
            f"{100 * row['drop']:.1f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(
        "\nExit share of the exploring policy in training, averaged over windows "
        "of a tenth of the run that slide over its episodes; drop = best − last."
    )
    return "\n".join(lines) + "\n"


def to_csv(rows: Sequence[Mapping]) -> str:
    """The stability table as CSV [fractions], one line per algorithm and seed."""
    keys = ("episodes", "window", "last", "best", "drop")
    buffer = io.StringIO()
    buffer.write(",".join(["algorithm", "seed", *keys]) + "\n")
    for row in rows:
        values = [f"{row[k]:.6g}" for k in keys]
        buffer.write(",".join([row["algorithm"], str(row["seed"]), *values]) + "\n")
    return buffer.getvalue()
