"""The paper's figures from a benchmark's outputs (PNG, matplotlib).

- training curves per episode: L and F rewards, success rate, travel time and
  energy; a rolling mean per seed, then the mean over seeds with a ± std band;
- 3D spatiotemporal trajectories (lane × position × time) and lane-based planar
  trajectories (position × time per lane, the auxiliary lane −1 included) of
  the median-reward test episode of PAH-MLGAT, PAH-GAT and PAH-DNN; HVs in
  grey, each CAV's outcome marked where its trajectory ends;
- the test success per algorithm beside the paper's Table IV (not a figure of
  the paper): the mean over seeds, each seed's value and the paper's.

A figure with nothing to draw is not written: the functions return None and
say why in :data:`NOT_DRAWN`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from mixed_autonomy_env.config import RampConfig  # noqa: E402
from mixed_autonomy_env.sim.state import Outcome  # noqa: E402

from .outcomes import seed_count  # noqa: E402
from .paper import PAPER_SEEDS, PAPER_TABLE_IV  # noqa: E402
from .profiles import PAPER_EPISODES  # noqa: E402

TRAJECTORY_ALGORITHMS = ("PAH-MLGAT", "PAH-GAT", "PAH-DNN")
"""Algorithms of the trajectory figures (the paper's Fig. 10)."""
CAV_COLOURS = {"PAH-MLGAT": "tab:blue", "PAH-GAT": "tab:orange", "PAH-DNN": "tab:green"}
TRAINING_PANELS = (
    ("ep_reward_L", "L reward per episode"),
    ("ep_reward_F", "F reward per episode"),
    ("episode/success_rate", "success rate"),
    ("episode/travel_time", "travel time [s], every CAV"),
    ("episode/energy", "energy [MJ per CAV], every CAV"),
)
OUTCOME_MARKERS = {
    int(Outcome.EXITED): ("^", "tab:green", "exit"),
    int(Outcome.CRASHED): ("X", "tab:red", "crash"),
    int(Outcome.MISSED_EXIT): ("s", "tab:orange", "missed exit"),
    int(Outcome.TIMEOUT): ("o", "tab:purple", "timeout"),
}
"""Marker, colour and label of each final CAV outcome at its trajectory's end."""
LANES = (-1, 0, 1, 2)
LANE_TITLES = {
    -1: "lane −1: on-ramp, acceleration and deceleration lanes",
    0: "lane 0 (slow)",
    1: "lane 1",
    2: "lane 2 (fast)",
}
NOT_DRAWN = "no finished cell of " + ", ".join(TRAJECTORY_ALGORITHMS)
"""Why the trajectory figures are missing when they are."""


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

    Returns:
        ``path``, or None (nothing written) when no algorithm has a training
        episode (e.g. only the rule-based row ran).
    """
    logs = {a: [s for s in seeds if s] for a, seeds in logs.items()}
    logs = {a: seeds for a, seeds in logs.items() if seeds}
    if not logs:
        return None
    fig, axes = plt.subplots(
        1, len(TRAINING_PANELS), figsize=(4.2 * len(TRAINING_PANELS), 3.9)
    )
    windows = set()
    for algorithm, seeds in logs.items():
        runs = [s for s in seeds if s]
        if not runs:
            continue
        length = min(len(r) for r in runs)
        window = max(1, length // 20)
        windows.add(window)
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
            label = f"{algorithm} ({seed_count(len(runs))})"
            (line,) = ax.plot(episodes, mean, label=label)
            ax.fill_between(
                episodes, mean - std, mean + std, alpha=0.2, color=line.get_color()
            )
            ax.set_title(title)
            ax.set_xlabel("episode")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 7))
    window_text = "/".join(str(w) for w in sorted(windows))
    fig.suptitle(
        f"Training: rolling mean over {window_text} episodes per seed; line = "
        "mean over seeds, band = ± std over seeds",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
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


def _outcome_legend(algorithms: Sequence[str]) -> list[Line2D]:
    handles = [
        Line2D([], [], color=CAV_COLOURS.get(a, "tab:red"), lw=1.8, label=f"{a} CAV")
        for a in algorithms
    ]
    handles.append(Line2D([], [], color="0.6", lw=0.8, label="HV"))
    for marker, colour, label in OUTCOME_MARKERS.values():
        handles.append(
            Line2D([], [], ls="", marker=marker, color=colour, ms=7, label=label)
        )
    return handles


def _outcome_of(traj: Mapping[str, np.ndarray], slot: int) -> int:
    outcome = traj.get("cav_outcome")
    return int(outcome[slot]) if outcome is not None else int(Outcome.DRIVING)


def trajectories_3d(
    trajectories: Mapping[str, Mapping[str, np.ndarray]], path: Path
) -> Path | None:
    """3D lane × position × time trajectories, one panel per algorithm.

    Returns:
        ``path``, or None (nothing written, see :data:`NOT_DRAWN`) when no
        algorithm of :data:`TRAJECTORY_ALGORITHMS` has a trajectory.
    """
    names = [a for a in TRAJECTORY_ALGORITHMS if a in trajectories]
    if not names:
        return None
    fig = plt.figure(figsize=(5.5 * len(names), 6.0))
    for k, algorithm in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1, projection="3d")
        traj = trajectories[algorithm]
        for is_cav, slot, t, x, lane in _vehicles(traj):
            if not is_cav:
                ax.plot(lane, x, t, color="0.7", lw=0.4)
                continue
            ax.plot(lane, x, t, color=CAV_COLOURS.get(algorithm, "tab:red"), lw=1.8)
            marker = OUTCOME_MARKERS.get(_outcome_of(traj, slot))
            if marker is not None:
                ax.scatter(
                    lane[-1], x[-1], t[-1], marker=marker[0], color=marker[1], s=40
                )
        ax.set_xlabel("lane")
        ax.set_ylabel("position [m]")
        ax.set_zlabel("time [s]")
        ax.set_xticks(list(LANES))
        ax.set_title(f"{algorithm}: median-reward test episode", fontsize=10)
    fig.legend(handles=_outcome_legend(names), loc="lower center", ncol=8)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def trajectories_by_lane(
    trajectories: Mapping[str, Mapping[str, np.ndarray]],
    path: Path,
    cfg: RampConfig | None = None,
) -> Path | None:
    """Planar position × time trajectories per lane (−1 … 2), a row per algorithm.

    The lane −1 panel holds the on-ramp, the acceleration lane and the
    deceleration lane; dashed lines mark the end of the acceleration lane and
    the start and end of the deceleration lane (``cfg``, default the default
    scenario's geometry).

    Returns:
        ``path``, or None (nothing written, see :data:`NOT_DRAWN`) when no
        algorithm of :data:`TRAJECTORY_ALGORITHMS` has a trajectory.
    """
    names = [a for a in TRAJECTORY_ALGORITHMS if a in trajectories]
    if not names:
        return None
    cfg = cfg or RampConfig()
    fig, axes = plt.subplots(
        len(names),
        len(LANES),
        figsize=(17, 3.4 * len(names) + 0.8),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    for row, algorithm in enumerate(names):
        traj = trajectories[algorithm]
        for is_cav, slot, t, x, lane in _vehicles(traj):
            nearest = np.rint(lane)
            style = (
                {"color": CAV_COLOURS.get(algorithm, "tab:red"), "lw": 1.6}
                if is_cav
                else {"color": "0.75", "lw": 0.4}
            )
            for k, lane_id in enumerate(LANES):
                in_lane = np.where(nearest == lane_id, x, np.nan)
                if np.all(np.isnan(in_lane)):
                    continue
                axes[row, k].plot(t, in_lane, **style)
            marker = OUTCOME_MARKERS.get(_outcome_of(traj, slot)) if is_cav else None
            if marker is not None:
                k = LANES.index(int(np.clip(nearest[-1], LANES[0], LANES[-1])))
                axes[row, k].plot(
                    t[-1], x[-1], ls="", marker=marker[0], color=marker[1], ms=7
                )
        for k, lane_id in enumerate(LANES):
            ax = axes[row, k]
            ax.set_title(f"{algorithm}: {LANE_TITLES[lane_id]}", fontsize=9)
            ax.set_xlabel("time [s]")
            ax.set_ylabel("position [m]")
            for y, label in (
                (cfg.merge_end, "acceleration lane ends"),
                (cfg.diverge_start, "deceleration lane starts"),
                (cfg.diverge_end, "diverge"),
            ):
                ax.axhline(y, color="0.4", ls="--", lw=0.6)
                if k == 0:
                    ax.annotate(
                        label,
                        (0.01, y),
                        xycoords=("axes fraction", "data"),
                        fontsize=7,
                        color="0.3",
                        va="bottom",
                    )
    fig.legend(handles=_outcome_legend(names), loc="lower center", ncol=8)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def success_beside_paper(
    seed_success: Mapping[str, Sequence[float]],
    train_episodes: Mapping[str, int],
    path: Path,
) -> Path | None:
    """Test success per algorithm: the run's seeds and mean, the paper's value.

    Args:
        seed_success: Per algorithm (rows in this order), the exit share
            [fraction] of each seed's test episodes (the outcome rows'
            ``success_per_seed``).
        train_episodes: Training episodes per cell of each algorithm (0 for
            one not trained).
        path: PNG file to write.

    Returns:
        ``path``, or None (nothing written) without any algorithm.
    """
    names = [a for a, seeds in seed_success.items() if seeds]
    if not names:
        return None
    x = np.arange(len(names))
    width = 0.38
    fig, ax = plt.subplots(figsize=(1.5 * len(names) + 2.0, 4.2))
    paper = [
        PAPER_TABLE_IV[a].success_mean if a in PAPER_TABLE_IV else np.nan for a in names
    ]
    ax.bar(
        x - width / 2,
        100 * np.array(paper),
        width,
        color="lightgrey",
        edgecolor="grey",
        hatch="//",
        label=f"paper ({PAPER_EPISODES} episodes, {PAPER_SEEDS} seeds)",
    )
    means = [100 * np.mean(seed_success[a]) for a in names]
    ax.bar(x + width / 2, means, width, color="tab:blue", label="here: mean over seeds")
    for i, name in enumerate(names):
        values = 100 * np.asarray(seed_success[name])
        ax.scatter(
            np.full(values.size, x[i] + width / 2),
            values,
            color="black",
            s=14,
            zorder=3,
            label="here: one seed" if i == 0 else None,
        )
    labels = []
    for name in names:
        n_seeds = seed_count(len(seed_success[name]))
        episodes = train_episodes[name]
        trained = f"{episodes} episodes" if episodes else "not trained"
        labels.append(f"{name}\n{n_seeds}, {trained}")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylim(0, 120)  # room above 100 % for the legend
    ax.set_yticks(np.arange(0, 101, 20))
    ax.set_ylabel("test success (exit share) [%]")
    ax.set_title("Test success beside the paper's Table IV", fontsize=10)
    ax.legend(loc="upper center", ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
