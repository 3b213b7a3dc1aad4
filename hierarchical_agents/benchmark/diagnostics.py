"""Where a trained cell's CAVs fail: lane traces, stops and L's Q-values by position.

A cell's test reports only shares of outcomes (exit, crash, missed exit,
timeout). :func:`replay_cell` replays its greedy test episodes (the same seeds,
env and tested model, or the rule-based driver) and records what the
shares leave out:

- each CAV trip's lanes along the road (the position where it entered each
  lane) and its outcome: a missed exit that stayed in lane 2 reads differently
  from one that weaved between lanes 1 and 2;
- where a CAV first came to rest (speed below :data:`STOPPED_SPEED`): the
  acceleration-lane stall behind a timeout;
- where and how fast each lane change started: a CAV that weaves between
  lanes, or changes lanes at rest (the simulator's timed lane changes allow
  it, highway-env's steering does not);
- where a trip ended and the lane command of its last lane decision, with how
  long before the end it came and the CAV's own safety coefficients κ toward
  the front and the rear neighbour of the lane the command points to (its own
  lane for "keep"): a crash on the step of a "left" with κ = 1 toward the
  rear reads as a change in front of a vehicle that could not brake, one long
  after the command as a rear-end;
- with a hierarchical learner, the L network's Q-values (left, keep, right) at
  every lane decision, with the CAV's position and lane, the commands the road
  lets run there and how far the command given moves F's acceleration through
  its a_L feature: :func:`q_values_by_position` averages them over position
  bins, which shows where L starts to prefer moving toward the off-ramp, and
  how much of its "keep" it gives as a command the road ignores;
- with it, the command L would give if its graph had no edges but the
  self-loops (:func:`without_lane_edges`: every CAV sees its own features
  only): how often the neighbours decide a lane command (never for an
  extractor that ignores the adjacency, such as the DNN).

``benchmarks/inspect_cell.py`` prints them as tables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hierarchical_agents.adapter import (
    LANE_KEEP_INDEX,
    LIVE_OUTCOMES,
    lane_command_column,
    with_lane_command,
)
from hierarchical_agents.base import CAVAlgorithm
from hierarchical_agents.benchmark.cell import SETTINGS_FILE, first_test_seed
from hierarchical_agents.benchmark.profiles import RULE_BASED, RULE_BASED_PLAN
from hierarchical_agents.benchmark.storage import read_json
from hierarchical_agents.benchmark.validation import BEST_MODEL_FILE
from hierarchical_agents.pah import PAH
from hierarchical_agents.registry import load_algorithm
from mixed_autonomy_env import MixedAutonomyRampEnv
from mixed_autonomy_env.config import CONFIG_FIELDS_ADDED_LATER
from mixed_autonomy_env.observation import feature_names
from mixed_autonomy_env.scripted import ScriptedPolicy

STOPPED_SPEED = 0.5
"""A CAV below this speed [m/s] counts as stopped."""

LANE_COMMANDS = ("left", "keep", "right")
"""L's actions in Q-value column order."""

COMMAND_KAPPAS = (
    ("kappa_2", "kappa_5"),
    ("kappa_1", "kappa_4"),
    ("kappa_3", "kappa_6"),
)
"""The (front, rear) κ features toward the lane of each command, in that order."""


@dataclass
class Trip:
    """One CAV's drive from entering the road to its outcome.

    Attributes:
        episode: Index of the test episode.
        uid: The vehicle's episode-unique id.
        outcome: ``"exited"``, ``"crashed"``, ``"missed_exit"`` or
            ``"timeout"``; ``""`` if the episode ended first.
        lanes: (position [m], lane) where the CAV was first seen in each lane
            it drove in, in order (lane -1 is the auxiliary lane: the
            acceleration lane near the start, the deceleration lane near the
            end).
        stop_x: Position [m] where it first came to rest; None if it never did.
        lane_change_starts: (position [m], speed [m/s]) of the CAV at the
            start of the step in which each of its lane changes started.
        end_x: Position [m] at the last step it was seen on the road.
        end_lane: Its lane at that step.
        last_command: ``"left"``, ``"keep"`` or ``"right"``, the command of
            its last lane decision; None if it made none.
        command_age: Time [s] from that decision to the end of the trip (0.0
            when the trip ended in the step the command was given).
        command_kappa: The CAV's (front, rear) κ toward the lane of that
            command, as its L observation showed them at the decision
            (κ_2, κ_5 for "left", κ_3, κ_6 for "right", κ_1, κ_4 for "keep");
            None if it made no decision.
    """

    episode: int
    uid: int
    outcome: str = ""
    lanes: list[tuple[float, int]] = field(default_factory=list)
    stop_x: float | None = None
    lane_change_starts: list[tuple[float, float]] = field(default_factory=list)
    end_x: float = 0.0
    end_lane: int = 0
    last_command: str | None = None
    command_age: float | None = None
    command_kappa: tuple[float, float] | None = None


@dataclass(frozen=True)
class LaneDecision:
    """L's Q-values at one lane decision of one CAV.

    Attributes:
        x: The CAV's position [m].
        lane: Its lane.
        q_values: [3] Q-values of left, keep, right.
        allowed: [3] bool, the commands the road lets run there
            (``info["lane_action_mask"]``); the env runs "keep" for the others.
        command: The command the model gave (0 left, 1 keep, 2 right).
        follow_accel_shift: F's greedy acceleration [m/s²] with that command
            in its a_L feature minus with "keep" there (0 for "keep"; NaN
            where F reads no a_L): how much the command steers F, whether or
            not the road runs it.
        command_without_edges: The command the model gives on the same
            observation with its L graph cut to self-loops
            (:func:`without_lane_edges`).
    """

    x: float
    lane: int
    q_values: np.ndarray
    allowed: np.ndarray
    command: int
    follow_accel_shift: float
    command_without_edges: int


@dataclass
class Replay:
    """What :func:`replay` recorded."""

    trips: list[Trip] = field(default_factory=list)
    decisions: list[LaneDecision] = field(default_factory=list)


def replay(
    model: CAVAlgorithm | ScriptedPolicy,
    env: MixedAutonomyRampEnv,
    seed: int,
    n_episodes: int,
) -> Replay:
    """Run greedy episodes and record trips and (PAH only) L's Q-values.

    Args:
        model: A trained algorithm, or a rule-based driver.
        env: Its test env.
        seed: Episode k is reset with ``seed + k``.
        n_episodes: Number of episodes.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    record = Replay()
    m = model.n_cavs
    dt = env.cfg.dt
    names = feature_names(env.cfg.graph, env.cfg.route_features)[0]
    kappa_columns = [[names.index(k) for k in pair] for pair in COMMAND_KAPPAS]
    for k in range(n_episodes):
        obs, info = env.reset(seed=seed + k)
        open_trips: dict[int, Trip] = {}
        state: Any = None
        done = False
        while not done:
            sim = env.simulator.state
            deciding = np.asarray(info["lane_decision"], dtype=bool) & sim.active[:m]
            for i in np.flatnonzero(sim.active[:m]):
                _observe(open_trips, k, sim, i)
            action, state = model.predict(
                obs,
                state,
                deterministic=True,
                lane_decision=info["lane_decision"],
                action_masks=info["lane_action_mask"],
            )
            if isinstance(model, PAH) and deciding.any():
                alone, _ = model.predict(
                    without_lane_edges(obs),
                    None,
                    deterministic=True,
                    lane_decision=info["lane_decision"],
                    action_masks=info["lane_action_mask"],
                )
                _record_decisions(
                    record,
                    model,
                    sim,
                    obs,
                    info,
                    deciding,
                    action["lane"],
                    alone["lane"],
                )
            for trip in open_trips.values():
                if trip.command_age is not None:
                    trip.command_age += dt
            for i in np.flatnonzero(deciding):
                command = int(action["lane"][i])
                front, rear = obs["nodes_L"][i, kappa_columns[command]]
                open_trips[i].last_command = LANE_COMMANDS[command]
                open_trips[i].command_age = 0.0
                open_trips[i].command_kappa = (float(front), float(rear))
            on_road, changes = sim.active[:m].copy(), sim.n_lane_changes[:m].copy()
            position, speed = sim.x[:m].copy(), sim.speed[:m].copy()
            obs, _, terminated, truncated, info = env.step(action)
            done = bool(terminated or truncated)
            started = on_road & (env.simulator.state.n_lane_changes[:m] > changes)
            for i in np.flatnonzero(started):
                open_trips[i].lane_change_starts.append(
                    (float(position[i]), float(speed[i]))
                )
            for i, outcome in enumerate(info["outcome"]):
                if outcome not in LIVE_OUTCOMES and i in open_trips:
                    open_trips[i].outcome = str(outcome)
                    record.trips.append(open_trips.pop(i))
        record.trips.extend(open_trips.values())
    return record


def without_lane_edges(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``obs`` with an L adjacency of self-loops only (every present node's)."""
    cut = dict(obs)
    cut["adj_L"] = np.diag(obs["node_mask"]).astype(obs["adj_L"].dtype)
    return cut


def _record_decisions(
    record: Replay,
    model: PAH,
    sim: Any,
    obs: dict[str, np.ndarray],
    info: dict[str, Any],
    deciding: np.ndarray,
    command: np.ndarray,
    command_without_edges: np.ndarray,
) -> None:
    """Add one step's lane decisions: Q-values, mask, commands and F's shift."""
    q = model.lane_agent.q_values(model.obs_tensor(obs, "L"))
    allowed = np.asarray(info["lane_action_mask"], dtype=bool)
    shift = _follow_accel_shifts(model, obs, command, deciding)
    for i in np.flatnonzero(deciding):
        record.decisions.append(
            LaneDecision(
                float(sim.x[i]),
                int(sim.lane[i]),
                q[i],
                allowed[i],
                int(command[i]),
                float(shift[i]),
                int(command_without_edges[i]),
            )
        )


def _follow_accel_shifts(
    model: PAH, obs: dict[str, np.ndarray], command: np.ndarray, deciding: np.ndarray
) -> np.ndarray:
    """F's greedy acceleration [m/s²] with a slot's command in a_L minus with "keep".

    Only that slot's a_L changes; the other slots keep their commands.

    Returns:
        [M] float, NaN for slots not deciding and where F reads no a_L.
    """
    shifts = np.full(model.n_cavs, np.nan)
    column = lane_command_column(model.observation_space)
    if column is None:
        return shifts

    def accel(lane: np.ndarray) -> np.ndarray:
        obs_f = with_lane_command(obs, lane, deciding, column)
        u = model.follow_agent.act(model.obs_tensor(obs_f, "F"), 0.0, model.rng)
        return model.accel_from_normalised(u)

    given = accel(command)
    for i in np.flatnonzero(deciding):
        if command[i] == LANE_KEEP_INDEX:
            shifts[i] = 0.0
            continue
        keep = np.array(command, copy=True)
        keep[i] = LANE_KEEP_INDEX
        shifts[i] = given[i] - accel(keep)[i]
    return shifts


def _observe(open_trips: dict[int, Trip], episode: int, sim: Any, i: int) -> None:
    """Add slot ``i``'s current lane and stop to its open trip."""
    uid = int(sim.uid[i])
    trip = open_trips.get(i)
    if trip is None or trip.uid != uid:
        trip = open_trips[i] = Trip(episode, uid)
    lane, x = int(sim.lane[i]), float(sim.x[i])
    if not trip.lanes or trip.lanes[-1][1] != lane:
        trip.lanes.append((x, lane))
    if trip.stop_x is None and sim.speed[i] < STOPPED_SPEED:
        trip.stop_x = x
    trip.end_x, trip.end_lane = x, lane


def q_values_by_position(
    decisions: list[LaneDecision], bin_width: float = 50.0
) -> list[dict[str, float]]:
    """Mean Q-values of the lane decisions per (lane, position bin).

    Args:
        decisions: From :func:`replay`.
        bin_width: Width of a position bin [m].

    Returns:
        One row per lane and bin with decisions, sorted: ``lane``, ``x_from``
        and ``x_to`` [m], ``n``, the mean Q of each command (``q_left``,
        ``q_keep``, ``q_right``), ``right_minus_keep`` (mean difference),
        ``share_<command>``, how often each command was the one the model
        gave (its greedy command; for a model trained with a lane mask the
        best allowed one, so that a masked command's Q, which no target
        trains, is shown but never chosen), ``share_ignored``, how often the
        given command was one the road does not let run (the env runs "keep"
        instead; 0 for a masked model), ``share_masked_change``, how often it
        was ignored and the best allowed command is a change (where this
        model with a lane mask would change lanes instead of keeping),
        ``taken_left`` and ``taken_right``, how often the model gave that
        change among the decisions where the road allows it (NaN where it
        never does): whether it takes a change its route needs where it can,
        read apart from the decisions where the change is masked or ignored,
        and ``accel_shift_ignored``, the mean |``follow_accel_shift``| [m/s²] over
        the decisions whose given command the road ignored (NaN if none, or F
        reads no a_L): how far such a command, a "keep" on the road, moves F's
        acceleration, and ``share_decided_by_edges``, how often the command
        differs from ``command_without_edges`` (the neighbours decided it).
    """
    if bin_width <= 0:
        raise ValueError(f"bin_width must be > 0 [m], got {bin_width}")
    groups: dict[tuple[int, int], list[LaneDecision]] = {}
    for d in decisions:
        groups.setdefault((d.lane, int(d.x // bin_width)), []).append(d)
    rows = []
    for (lane, b), group in sorted(groups.items()):
        q = np.stack([d.q_values for d in group])
        allowed = np.stack([d.allowed for d in group])
        given = np.array([d.command for d in group])
        given_counts = np.bincount(given, minlength=len(LANE_COMMANDS))
        ignored = ~allowed[np.arange(len(group)), given]
        masked_choice = np.where(allowed, q, -np.inf).argmax(axis=1)
        masked_change = ignored & (masked_choice != LANE_KEEP_INDEX)
        shift = np.array([d.follow_accel_shift for d in group])
        shifts_ignored = np.abs(shift[ignored & ~np.isnan(shift)])
        taken = {
            c: float((given[allowed[:, j]] == j).mean())
            if allowed[:, j].any()
            else np.nan
            for j, c in enumerate(LANE_COMMANDS)
            if j != LANE_KEEP_INDEX
        }
        rows.append(
            {
                "lane": lane,
                "x_from": b * bin_width,
                "x_to": (b + 1) * bin_width,
                "n": len(group),
                **{
                    f"q_{c}": float(q[:, j].mean()) for j, c in enumerate(LANE_COMMANDS)
                },
                "right_minus_keep": float((q[:, 2] - q[:, 1]).mean()),
                **{
                    f"share_{c}": float(given_counts[j] / len(group))
                    for j, c in enumerate(LANE_COMMANDS)
                },
                "share_ignored": float(ignored.mean()),
                "share_masked_change": float(masked_change.mean()),
                **{f"taken_{c}": v for c, v in taken.items()},
                "accel_shift_ignored": (
                    float(shifts_ignored.mean()) if shifts_ignored.size else np.nan
                ),
                "share_decided_by_edges": float(
                    np.mean([d.command != d.command_without_edges for d in group])
                ),
            }
        )
    return rows


def load_cell(
    folder: str | Path,
) -> tuple[CAVAlgorithm | ScriptedPolicy, MixedAutonomyRampEnv, int]:
    """A finished cell's tested model, its test env and its first test seed.

    The tested model is ``best_model.zip`` when the cell validated, else
    ``model.zip`` (as the cell chose it), and for the rule-based cell its
    driver (``RULE_BASED_PLAN``); the env is the one the cell's
    ``settings.json`` records.

    Raises:
        ValueError: For a learned cell without a trained model (unfinished).
    """
    folder = Path(folder)
    settings = read_json(folder / SETTINGS_FILE)["settings"]
    config = {**CONFIG_FIELDS_ADDED_LATER, **settings["env_config"]}
    config["record_trajectories"] = False
    env = MixedAutonomyRampEnv(config=config)
    seed = first_test_seed(int(settings["seed"]))
    if settings["algorithm"] == RULE_BASED:
        return ScriptedPolicy(env, RULE_BASED_PLAN), env, seed
    path = folder / (BEST_MODEL_FILE if settings.get("validate_every") else "model.zip")
    if not path.exists():
        raise ValueError(f"{folder} has no trained model (the cell is unfinished)")
    return load_algorithm(str(path), env=env), env, seed


def replay_cell(folder: str | Path, n_episodes: int) -> Replay:
    """:func:`replay` of a cell's first ``n_episodes`` test episodes."""
    model, env, seed = load_cell(folder)
    return replay(model, env, seed, n_episodes)
