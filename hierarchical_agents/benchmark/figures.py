"""The paper's figures from a benchmark's outputs (PNG, matplotlib).

- training rewards of both dimensions per episode (mean ± std over seeds);
- training success rate, travel time and energy per episode;
- 3D spatiotemporal trajectories (lane × position × time) and lane-based planar
  trajectories (position × time per lane) of the median-reward test episode of
  PAH-MLGAT, PAH-GAT and PAH-DNN, HVs in grey.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TRAJECTORY_ALGORITHMS = ("PAH-MLGAT", "PAH-GAT", "PAH-DNN")
"""Algorithms of the trajectory figures (the paper's Fig. 10)."""
CAV_COLOURS = {"PAH-MLGAT": "tab:blue", "PAH-GAT": "tab:orange", "PAH-DNN": "tab:green"}
TRAINING_PANELS = (
    ("ep_reward_L", "L reward per episode"),
    ("ep_reward_F", "F reward per episode"),
    ("episode/success_rate", "success rate"),
    ("episode/travel_time", "travel time [s]"),
    ("episode/energy", "energy [MJ per CAV]"),
)


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(values) < window:
        return values
    kernel = np.ones(window) / window
    padded = np.concatenate([np.full(window - 1, values[0]), values])
    return np.convolve(padded, kernel, mode="valid")


def training_curves(
    logs: Mapping[str, Sequence[Sequence[Mapping[str, float]]]], path: Path
) -> Path:
    """Per-episode training curves, mean ± std over seeds, one panel a metric.

    Args:
        logs: Per algorithm, one list of training-episode rows per seed.
        path: PNG file to write.
    """
    fig, axes = plt.subplots(
        1, len(TRAINING_PANELS), figsize=(4.2 * len(TRAINING_PANELS), 3.4)
    )
    for algorithm, seeds in logs.items():
        runs = [s for s in seeds if s]
        if not runs:
            continue
        length = min(len(r) for r in runs)
        window = max(1, length // 20)
        for ax, (key, title) in zip(axes, TRAINING_PANELS, strict=True):
            curves = np.array(
                [
                    _smooth(
                        np.array([row.get(key, np.nan) for row in r[:length]]), window
                    )
                    for r in runs
                ]
            )
            mean, std = np.nanmean(curves, axis=0), np.nanstd(curves, axis=0)
            episodes = np.arange(1, length + 1)
            (line,) = ax.plot(episodes, mean, label=algorithm)
            ax.fill_between(
                episodes, mean - std, mean + std, alpha=0.2, color=line.get_color()
            )
            ax.set_title(title)
            ax.set_xlabel("episode")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _vehicles(traj: Mapping[str, np.ndarray]):
    """Yield (is_cav, slot, t, x, lane) per vehicle of a trajectory record."""
    order = np.lexsort((traj["t"], traj["uid"]))
    uid = traj["uid"][order]
    starts = np.flatnonzero(np.r_[True, uid[1:] != uid[:-1]])
    for a, b in zip(starts, np.r_[starts[1:], len(uid)], strict=True):
        rows = order[a:b]
        yield (
            bool(traj["is_cav"][rows[0]]),
            int(traj["slot"][rows[0]]),
            traj["t"][rows],
            traj["x"][rows],
            traj["lane"][rows],
        )


def trajectories_3d(
    trajectories: Mapping[str, Mapping[str, np.ndarray]], path: Path
) -> Path:
    """3D lane × position × time trajectories, one panel per algorithm."""
    names = [a for a in TRAJECTORY_ALGORITHMS if a in trajectories]
    fig = plt.figure(figsize=(5.5 * max(len(names), 1), 5))
    for k, algorithm in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1, projection="3d")
        for is_cav, slot, t, x, lane in _vehicles(trajectories[algorithm]):
            if is_cav:
                ax.plot(lane, x, t, color=CAV_COLOURS.get(algorithm, "tab:red"), lw=1.8)
                ax.text(lane[-1], x[-1], t[-1], f"CAV {slot}", fontsize=6)
            else:
                ax.plot(lane, x, t, color="0.7", lw=0.4)
        ax.set_xlabel("lane")
        ax.set_ylabel("position [m]")
        ax.set_zlabel("time [s]")
        ax.set_xticks([-1, 0, 1, 2])
        ax.set_title(f"{algorithm}: median-reward test episode")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def trajectories_by_lane(
    trajectories: Mapping[str, Mapping[str, np.ndarray]], path: Path
) -> Path:
    """Planar position × time trajectories per lane (0–2), one row per algorithm."""
    names = [a for a in TRAJECTORY_ALGORITHMS if a in trajectories]
    fig, axes = plt.subplots(
        max(len(names), 1), 3, figsize=(13, 3.2 * max(len(names), 1)), squeeze=False
    )
    for row, algorithm in enumerate(names):
        for is_cav, _slot, t, x, lane in _vehicles(trajectories[algorithm]):
            nearest = np.rint(lane)
            for k in range(3):
                in_lane = np.where(nearest == k, x, np.nan)
                if np.all(np.isnan(in_lane)):
                    continue
                style = (
                    {"color": CAV_COLOURS.get(algorithm, "tab:red"), "lw": 1.6}
                    if is_cav
                    else {"color": "0.75", "lw": 0.4}
                )
                axes[row, k].plot(t, in_lane, **style)
        for k in range(3):
            axes[row, k].set_title(f"{algorithm}: lane {k}")
            axes[row, k].set_xlabel("time [s]")
            axes[row, k].set_ylabel("position [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
