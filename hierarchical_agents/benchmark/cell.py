"""One cell of the benchmark grid: train an algorithm on a seed, then test it.

A cell's folder holds everything it produced::

    cells/<algorithm>/seed_<s>/
        checkpoint.zip, replay/      resumable training state (while training;
                                     replay/: ``ReplayCheckpoint``'s chunks)
        train_episodes.csv           one row per training episode
        model.zip                    the trained model
        validation.csv               with validation on: one row per
                                     validation (greedy episodes on seeds of
                                     their own, every ``validate_every``
                                     training episodes and at the end)
        best_model.zip               with validation on: the model of the
                                     best validation, the one tested
        test_episodes.csv            one row per test episode (of the tested
                                     model)
        test_episodes_final.csv      with validation on: the final model's
                                     test, for comparison
        median_trajectories.npz      every vehicle's (t, x, lane, v) in the
                                     median-reward test episode
        settings.json                written first: what the cell runs
                                     (:func:`cell_settings`) and with which
                                     package version, git commit and
                                     platform (``provenance``)
        result.json                  written last: the cell is finished
        error.txt                    the traceback, if the cell failed

With validation on (``CellSpec.validate_every``), the tested model is the one
that exited most CAVs on the validation episodes (ties go to the later, longer
trained model): the model selection of SB3's ``EvalCallback``. Validation runs
on its own env and seeds and draws no random numbers, so training is the same
with and without it.

The rule-based row (``profiles.RULE_BASED``) is not trained: its cell tests the
scripted driver on the seed's test episodes and writes no model.

Every file is written atomically, so an interrupted run leaves either the old
or the new version. Rerunning a finished cell returns its ``result.json``, or
tests its model again when its test lacks a metric the env reports now
(:func:`tested_by_older_version`); rerunning an unfinished one resumes from its
last checkpoint; either only when the rerun asks for the settings the folder
records (:func:`settings_conflict`).
"""

from __future__ import annotations

import copy
import csv
import io
import json
import shutil
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from hierarchical_agents.benchmark.profiles import RULE_BASED, RULE_BASED_PLAN
from hierarchical_agents.benchmark.progress import EpisodeProgress
from hierarchical_agents.benchmark.provenance import provenance
from hierarchical_agents.benchmark.replay_checkpoint import ReplayCheckpoint
from hierarchical_agents.benchmark.storage import (
    read_json,
    write_atomically,
    write_json,
    write_text,
)
from hierarchical_agents.benchmark.validation import (
    BEST_MODEL_FILE,
    VALIDATION_FILE,
    Validation,
)
from hierarchical_agents.callbacks import episode_ended
from hierarchical_agents.evaluation import (
    TEST_SEED_BASE,
    VALIDATION_SEED_BASE,
    evaluate,
)
from hierarchical_agents.hyperparams import FIELDS_ADDED_LATER
from hierarchical_agents.overrides import merge
from hierarchical_agents.registry import (
    algorithm_env_config,
    load_algorithm,
    make_algorithm,
    resolved_overrides,
)
from mixed_autonomy_env import MixedAutonomyRampEnv, make_config
from mixed_autonomy_env.config import CONFIG_FIELDS_ADDED_LATER
from mixed_autonomy_env.scripted import ScriptedPolicy
from mixed_autonomy_env.wrappers.info import metric_names


@dataclass(frozen=True)
class CellSpec:
    """What one cell runs.

    Attributes:
        algorithm: Name in Table II.
        seed: Training seed.
        out_dir: The benchmark's output folder.
        train_episodes: Training episodes.
        test_episodes: Greedy test episodes.
        checkpoint_every: Checkpoint period [episodes].
        overrides: Constructor overrides for the algorithm.
        env_config: Extra env config (on top of what the algorithm needs).
        train_env_config: Env config of the training episodes only, merged
            over ``env_config`` (e.g. a training-time lane-change guard);
            validation and test episodes run on ``env_config`` alone. It must
            leave the observation and action spaces as they are.
        validate_every: Validation period [episodes]; 0 turns validation off
            (the final model is tested).
        validate_episodes: Greedy episodes per validation.
    """

    algorithm: str
    seed: int
    out_dir: str
    train_episodes: int
    test_episodes: int
    checkpoint_every: int
    overrides: dict[str, Any] = field(default_factory=dict)
    env_config: dict[str, Any] = field(default_factory=dict)
    train_env_config: dict[str, Any] = field(default_factory=dict)
    validate_every: int = 0
    validate_episodes: int = 10

    def __post_init__(self) -> None:
        if self.validate_every < 0 or self.validate_episodes < 1:
            raise ValueError(
                f"validate_every={self.validate_every}, validate_episodes="
                f"{self.validate_episodes}: allowed validate_every >= 0 "
                "(0: off) and validate_episodes >= 1"
            )

    @property
    def folder(self) -> Path:
        """The cell's folder."""
        return Path(self.out_dir) / "cells" / self.algorithm / f"seed_{self.seed}"

    @property
    def test_seed(self) -> int:
        """Seed of the first test episode (episode k adds k)."""
        return first_test_seed(self.seed)

    @property
    def validation_seed(self) -> int:
        """Seed of the first validation episode (episode k adds k)."""
        return VALIDATION_SEED_BASE + 1000 * self.seed


def first_test_seed(seed: int) -> int:
    """Seed of training seed ``seed``'s first test episode (episode k adds k)."""
    return TEST_SEED_BASE + 1000 * seed


SETTINGS_FILE = "settings.json"
TEST_FILE = "test_episodes.csv"
FINAL_TEST_FILE = "test_episodes_final.csv"
"""With validation on: the final model's test, beside the tested model's."""
REPLAY_DIR = "replay"
LEGACY_REPLAY_FILE = "replay.pkl"  # one pickle of every buffer (earlier folders)
REUSABLE_FILES = ("result.json", "checkpoint.zip", "model.zip", TEST_FILE)
"""What a rerun would reuse from a cell folder (so settings must match)."""


def has_results(folder: Path) -> bool:
    """Whether ``folder`` holds anything a rerun would reuse."""
    return any((folder / name).exists() for name in REUSABLE_FILES)


def tested_by_older_version(spec: CellSpec) -> bool:
    """Whether the cell's test file lacks a metric the env reports now."""
    path = spec.folder / TEST_FILE
    if not path.exists():
        return False
    with open(path, newline="") as f:
        header = next(csv.reader(f), [])
    return not set(metric_names(make_config(cell_env_config(spec)))) <= set(header)


def cell_settings(spec: CellSpec) -> dict[str, Any]:
    """What decides a cell's results, as JSON values (tuples become lists).

    The env config is recorded resolved (every field of ``RampConfig``, its
    defaults filled in), so that a change of an env default between two runs
    counts as a change of settings, and two spellings of one config match. The
    constructor overrides are recorded with the learner hyperparameters
    resolved the same way (:func:`resolved_overrides`), so a folder run before
    a Table III default changed no longer matches; the other constructor
    arguments are recorded as given. The checkpoint period and the
    output folder are left out: they change where and how often a cell saves,
    not what it learns. The validation settings are recorded only when
    validation is on (they decide which model is tested), and the training
    env only when it differs from the test env, so that folders run without
    either keep matching.
    """
    settings = {
        "algorithm": spec.algorithm,
        "seed": spec.seed,
        "train_episodes": spec.train_episodes,
        "test_episodes": spec.test_episodes,
        "overrides": (
            spec.overrides
            if spec.algorithm == RULE_BASED
            else resolved_overrides(spec.algorithm, spec.overrides)
        ),
        "env_config": asdict(make_config(cell_env_config(spec))),
    }
    if spec.train_env_config:
        training = cell_env_config(spec, training=True)
        settings["train_env_config"] = asdict(make_config(training))
    if spec.validate_every:
        settings["validate_every"] = spec.validate_every
        settings["validate_episodes"] = spec.validate_episodes
    return json.loads(json.dumps(settings, sort_keys=True))


TEST_ONLY_SETTINGS = frozenset({"test_episodes"})
"""Recorded settings that decide the test, not the training: when only they
change, a finished cell's trained model is tested again instead of refused."""


def _differing_settings(spec: CellSpec) -> dict[str, tuple[Any, Any]]:
    """Each setting ``spec``'s folder records otherwise: (recorded, asked)."""
    recorded, wanted = comparable_settings(
        read_json(spec.folder / SETTINGS_FILE)["settings"], cell_settings(spec)
    )
    return {
        k: (recorded.get(k), wanted.get(k))
        for k in sorted({*recorded, *wanted})
        if recorded.get(k) != wanted.get(k)
    }


def comparable_settings(
    first: dict[str, Any], second: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Two cells' recorded ``settings`` made comparable, as copies.

    A rule-based cell's overrides are dropped (no learner: folders recorded
    before --set skipped this row hold the items they were given, and ran the
    same driver whatever they held). A settings group that lacks a field the
    other's same group has, and that was added later (the learners'
    ``FIELDS_ADDED_LATER``, the env's ``CONFIG_FIELDS_ADDED_LATER``), gets the
    value the code before the field behaved as.
    """
    first, second = copy.deepcopy(first), copy.deepcopy(second)
    if RULE_BASED in (first.get("algorithm"), second.get("algorithm")):
        first.pop("overrides", None)
        second.pop("overrides", None)
    for a, b in ((first, second), (second, first)):
        a_groups, b_groups = a.get("overrides"), b.get("overrides")
        if isinstance(a_groups, dict) and isinstance(b_groups, dict):
            for group, params in b_groups.items():
                _fill_fields_added_later(
                    a_groups.get(group), params, FIELDS_ADDED_LATER
                )
        for key in ("env_config", "train_env_config"):
            _fill_fields_added_later(a.get(key), b.get(key), CONFIG_FIELDS_ADDED_LATER)
    return first, second


def _fill_fields_added_later(
    recorded: Any, wanted: Any, added_later: dict[str, Any]
) -> None:
    """Give a recorded settings group the fields ``wanted`` has that it lacks.

    A folder recorded before a field existed (``added_later``: the learners'
    ``FIELDS_ADDED_LATER``, the env's ``CONFIG_FIELDS_ADDED_LATER``) ran at the
    value the code then behaved as, so it still matches a run that asks for
    that value.
    """
    if not (isinstance(recorded, dict) and isinstance(wanted, dict)):
        return
    for name, value in added_later.items():
        if name in wanted:
            recorded.setdefault(name, value)


def settings_match(spec: CellSpec) -> bool:
    """Whether the cell's folder records exactly the settings ``spec`` asks."""
    path = spec.folder / SETTINGS_FILE
    return path.exists() and not _differing_settings(spec)


def settings_conflict(spec: CellSpec) -> str | None:
    """Why the cell's folder cannot be reused for ``spec``; None if it can.

    A folder can be reused (finished cell) or resumed (checkpoint) only when
    its ``settings.json`` records the training settings ``spec`` asks for; a
    change of ``TEST_ONLY_SETTINGS`` alone is no conflict (:func:`run_cell`
    tests the trained model again). A folder without anything to reuse (none,
    or only a failed cell's error) has no conflict: running the cell records
    the new settings.
    """
    folder = spec.folder
    if not has_results(folder):
        return None
    path = folder / SETTINGS_FILE
    if not path.exists():
        return (
            f"{folder} holds results without {SETTINGS_FILE} (written before "
            "settings were recorded), so they cannot be matched to this run; "
            "use another --out or move the folder away"
        )
    differing = {
        k: pair
        for k, pair in _differing_settings(spec).items()
        if k not in TEST_ONLY_SETTINGS
    }
    if not differing:
        return None
    details = "; ".join(
        f"{k}: recorded {old!r}, asked {new!r}" for k, (old, new) in differing.items()
    )
    return (
        f"{folder} was run with other settings ({details}); use another --out, "
        "or rerun with the recorded settings"
    )


def write_settings(spec: CellSpec) -> None:
    """Record the cell's settings and provenance (see :func:`cell_settings`)."""
    write_json(
        spec.folder / SETTINGS_FILE,
        {"settings": cell_settings(spec), **provenance()},
    )


@dataclass
class CellResult:
    """Outcome of a cell.

    Attributes:
        algorithm: Name in Table II.
        seed: Training seed.
        status: ``"done"`` or ``"failed"``.
        train_seconds: Wall time of training in this and earlier runs [s].
        test_seconds: Wall time of testing [s].
        train_episodes: Training episodes completed.
        train_steps: Env steps trained.
        resumed_from: Episodes already done when this run started.
        tested_episode: Training episodes of the tested model (with
            validation on, the best validation's; else the final model's).
        error: The traceback of a failure.
    """

    algorithm: str
    seed: int
    status: str
    train_seconds: float = 0.0
    test_seconds: float = 0.0
    train_episodes: int = 0
    train_steps: int = 0
    resumed_from: int = 0
    tested_episode: int = 0
    error: str = ""


class EpisodeRecorder(BaseCallback):
    """Logs each training episode, checkpoints, and stops after a budget.

    Args:
        spec: The cell.
        rows: Training-episode rows so far (kept across resumes).
        elapsed: Training seconds spent in earlier runs.
        replay: Where checkpoints put the replay buffers.
        validation: Validates every ``spec.validate_every`` episodes and at
            the end; None with validation off.
    """

    def __init__(
        self,
        spec: CellSpec,
        rows: list[dict[str, float]],
        elapsed: float,
        replay: ReplayCheckpoint,
        validation: Validation | None = None,
    ):
        super().__init__()
        self.spec = spec
        self.replay = replay
        self.rows = rows
        self.elapsed = elapsed
        self.validation = validation
        self._start = time.perf_counter()
        self.progress = EpisodeProgress(
            f"{spec.algorithm} seed {spec.seed}", spec.train_episodes, len(rows)
        )

    def _on_step(self) -> bool:
        if not episode_ended(self):
            return True
        summary = dict(self.locals.get("episode_summary") or {})
        row = {"episode": float(self.model.num_episodes), **summary}
        row["steps"] = float(self.model.num_timesteps)
        self.rows.append(row)
        self.progress.episode_done(row.get("episode/success_rate", float("nan")))
        episodes = self.model.num_episodes
        done = episodes >= self.spec.train_episodes
        if self.validation is not None and (
            done or episodes % self.spec.validate_every == 0
        ):
            self.validate()
        if done or episodes % self.spec.checkpoint_every == 0:
            self.checkpoint()
        return not done

    def validate(self) -> None:
        """Validate the model, save it if best, write ``validation.csv``."""
        assert self.validation is not None
        folder = self.spec.folder
        row = self.validation(
            self.model,
            lambda: write_atomically(folder / BEST_MODEL_FILE, self.model.save),
        )
        write_csv(folder / VALIDATION_FILE, self.validation.rows)
        print(
            f"{self.spec.algorithm} seed {self.spec.seed}: validation at episode "
            f"{row['episode']:.0f}: success {100 * row['success_rate']:.0f} % "
            f"(best {100 * self.validation.best['success_rate']:.0f} % at episode "
            f"{self.validation.best['episode']:.0f})",
            flush=True,
        )

    def seconds(self) -> float:
        """Training seconds including earlier runs [s]."""
        return self.elapsed + time.perf_counter() - self._start

    def checkpoint(self) -> None:
        """Save model, replay buffer and episode log (each atomically)."""
        folder = self.spec.folder
        self.replay.save(self.model.replay_buffer)
        (folder / LEGACY_REPLAY_FILE).unlink(missing_ok=True)  # now superseded
        write_csv(folder / "train_episodes.csv", self.rows)
        write_json(folder / "train_state.json", {"seconds": self.seconds()})
        # The model last: its presence means the other files match it.
        write_atomically(folder / "checkpoint.zip", self.model.save)


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write rows (dicts) as CSV atomically; the header is the union of keys."""
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=keys)
    writer.writeheader()
    writer.writerows(rows)
    write_text(path, buffer.getvalue())


def read_csv(path: Path) -> list[dict[str, float]]:
    """Rows of a CSV written by :func:`write_csv`, as floats."""
    with open(path, newline="") as f:
        return [
            {k: float(v) for k, v in row.items() if v != ""}
            for row in csv.DictReader(f)
        ]


def run_cell(spec: CellSpec) -> CellResult:
    """Train and test one cell, resuming or skipping what is already done.

    Never raises: a failure is written to ``error.txt`` and returned.
    """
    folder = spec.folder
    result_file = folder / "result.json"
    conflict = settings_conflict(spec)
    if conflict is not None:
        return CellResult(spec.algorithm, spec.seed, "failed", error=conflict)
    if has_results(folder) and not settings_match(spec):
        _record_new_test(spec)  # only TEST_ONLY_SETTINGS differ
    elif result_file.exists() and tested_by_older_version(spec):
        _record_new_test(spec)  # the env reports metrics its test lacks
    if result_file.exists():
        return CellResult(**read_json(result_file))
    folder.mkdir(parents=True, exist_ok=True)
    if not has_results(folder):
        write_settings(spec)  # a fresh start (a resumed cell keeps its record)
    torch.set_num_threads(1)  # cells run side by side, one core each
    try:
        result = _train_and_test(spec)
    except Exception:  # noqa: BLE001 - reported, so the other cells go on
        error = traceback.format_exc()
        (folder / "error.txt").write_text(error)
        return CellResult(spec.algorithm, spec.seed, "failed", error=error)
    (folder / "error.txt").unlink(missing_ok=True)
    write_json(result_file, asdict(result))
    for name in ("checkpoint.zip", LEGACY_REPLAY_FILE, "train_state.json"):
        (folder / name).unlink(missing_ok=True)
    shutil.rmtree(folder / REPLAY_DIR, ignore_errors=True)
    return result


def _record_new_test(spec: CellSpec) -> None:
    """Record ``spec``'s test settings; a finished cell is then tested again.

    The training settings and their provenance stay as recorded; the test's
    provenance (version, commit, platform) is added under ``test``. A finished
    cell's result is removed, with its training time kept where an unfinished
    cell keeps it, so that the run takes the trained model's path of
    :func:`_train_and_test`: an interruption of the new test leaves a cell
    that the next run tests again.
    """
    folder = spec.folder
    record = read_json(folder / SETTINGS_FILE)
    record["settings"].update(
        {k: v for k, v in cell_settings(spec).items() if k in TEST_ONLY_SETTINGS}
    )
    record["test"] = provenance()
    result_file = folder / "result.json"
    if result_file.exists():
        seconds = read_json(result_file)["train_seconds"]
        write_json(folder / "train_state.json", {"seconds": seconds})
    write_json(folder / SETTINGS_FILE, record)
    result_file.unlink(missing_ok=True)


def cell_env_config(
    spec: CellSpec, record_trajectories: bool = False, training: bool = False
) -> dict[str, Any]:
    """The env config of a cell: the extra config plus what its algorithm needs.

    Args:
        spec: The cell.
        record_trajectories: Record every vehicle's trajectory (tests).
        training: The training env's config, with ``spec.train_env_config``.
    """
    needs = {} if spec.algorithm == RULE_BASED else algorithm_env_config(spec.algorithm)
    extra = spec.env_config
    if training:
        extra = merge(extra, spec.train_env_config)
    return {**extra, **needs, "record_trajectories": record_trajectories}


def make_env(
    spec: CellSpec, record_trajectories: bool = False, training: bool = False
) -> MixedAutonomyRampEnv:
    """The env of a cell (:func:`cell_env_config`)."""
    return MixedAutonomyRampEnv(
        config=cell_env_config(spec, record_trajectories, training)
    )


def check_train_env(spec: CellSpec) -> None:
    """Raise ValueError if the training env's spaces differ from the test env's.

    A model trained on one observation space cannot be tested on another, so
    ``train_env_config`` may change the dynamics and rewards, not the spaces.
    """
    if not spec.train_env_config:
        return
    train, test = make_env(spec, training=True), make_env(spec)
    for name in ("observation_space", "action_space"):
        if getattr(train, name) != getattr(test, name):
            raise ValueError(
                f"--train-env {spec.train_env_config} changes the {name} of "
                f"{spec.algorithm}'s env; give such settings with --env"
            )


def _train_and_test(spec: CellSpec) -> CellResult:
    if spec.algorithm == RULE_BASED:
        return _test_rule_based(spec)
    folder = spec.folder
    env = make_env(spec, training=True)
    checkpoint = folder / "checkpoint.zip"
    if (folder / "model.zip").exists():  # trained, test unfinished
        model = load_algorithm(str(folder / "model.zip"), env=env)
        rows = read_csv(folder / "train_episodes.csv")
        elapsed = read_json(folder / "train_state.json")["seconds"]
        resumed_from = model.num_episodes
    else:
        replay = ReplayCheckpoint(folder / REPLAY_DIR)
        if checkpoint.exists():
            model = load_algorithm(str(checkpoint), env=env)
            if replay.exists():
                model.set_replay_buffers(replay.load(), source=str(replay.folder))
            else:  # a folder checkpointed before ReplayCheckpoint
                model.load_replay_buffer(folder / LEGACY_REPLAY_FILE)
            rows = read_csv(folder / "train_episodes.csv")[: model.num_episodes]
            elapsed = read_json(folder / "train_state.json")["seconds"]
        else:
            model = make_algorithm(
                spec.algorithm, env, seed=spec.seed, **spec.overrides
            )
            rows, elapsed = [], 0.0
        resumed_from = model.num_episodes
        recorder = EpisodeRecorder(
            spec, rows, elapsed, replay, _validation(spec, model.num_episodes)
        )
        remaining = spec.train_episodes - model.num_episodes
        if remaining > 0:
            steps_bound = remaining * env.cfg.n_steps  # episodes end by then
            model.learn(
                steps_bound,
                callback=recorder,
                progress_bar=False,
                reset_num_timesteps=resumed_from == 0,
            )
        write_csv(folder / "train_episodes.csv", rows)
        elapsed = recorder.seconds()
        write_json(folder / "train_state.json", {"seconds": elapsed})
        write_atomically(folder / "model.zip", model.save)

    start = time.perf_counter()
    tested = model
    if spec.validate_every:
        _test_and_write(
            spec, lambda env: model, FINAL_TEST_FILE, median_trajectories=False
        )
        tested = load_algorithm(str(folder / BEST_MODEL_FILE), env=env)
    _test_and_write(spec, lambda env: tested)
    return CellResult(
        algorithm=spec.algorithm,
        seed=spec.seed,
        status="done",
        train_seconds=elapsed,
        test_seconds=time.perf_counter() - start,
        train_episodes=model.num_episodes,
        train_steps=model.num_timesteps,
        resumed_from=resumed_from,
        tested_episode=tested.num_episodes,
    )


def _validation(spec: CellSpec, episodes: int) -> Validation | None:
    """The cell's validation, with the rows of earlier runs up to ``episodes``."""
    if not spec.validate_every:
        return None
    path = spec.folder / VALIDATION_FILE
    rows = read_csv(path) if path.exists() else []
    return Validation(
        make_env(spec),
        spec.validate_episodes,
        spec.validation_seed,
        [r for r in rows if r["episode"] <= episodes],
    )


def _test_rule_based(spec: CellSpec) -> CellResult:
    """The rule-based row: no training, the scripted driver tested."""
    start = time.perf_counter()
    write_csv(spec.folder / "train_episodes.csv", [])
    _test_and_write(spec, lambda env: ScriptedPolicy(env, RULE_BASED_PLAN))
    return CellResult(
        algorithm=spec.algorithm,
        seed=spec.seed,
        status="done",
        test_seconds=time.perf_counter() - start,
    )


def _test_and_write(
    spec: CellSpec,
    policy_for: Callable[[Any], Any],
    file: str = TEST_FILE,
    median_trajectories: bool = True,
) -> None:
    """Test, then write the test episodes' rows and the median trajectories.

    Args:
        spec: The cell.
        policy_for: Builds the tested policy for the test env (a trained model
            ignores the env; the scripted driver reads its simulator).
        file: Where the rows go, in the cell's folder.
        median_trajectories: Record the episodes and write the median one's
            trajectories (the tested model's test; the final model's test
            beside it needs none).
    """
    env = make_env(spec, record_trajectories=median_trajectories)
    test_rows, trajectories = _test(policy_for(env), env, spec)
    write_csv(spec.folder / file, test_rows)
    if not median_trajectories:
        return
    median = _median_episode(test_rows)
    write_atomically(
        spec.folder / "median_trajectories.npz",
        lambda tmp: _save_npz(tmp, trajectories[median]),
    )


def _test(
    model: Any, env: MixedAutonomyRampEnv, spec: CellSpec
) -> tuple[list[dict[str, float]], list[dict]]:
    """Greedy test episodes on seeds disjoint from training.

    Returns:
        One row per episode, and each episode's trajectories when ``env``
        records them (else none).
    """
    rows, trajectories = [], []
    for k in range(spec.test_episodes):
        (row,) = evaluate(model, env, n_episodes=1, seed=spec.test_seed + k)
        rows.append({"episode": float(k), "seed": float(spec.test_seed + k), **row})
        if env.cfg.record_trajectories:
            trajectories.append(env.trajectories())
    return rows, trajectories


def _median_episode(rows: list[dict[str, float]]) -> int:
    """Index of the test episode with the median total reward (L + F)."""
    totals = np.array([r["ep_reward_L"] + r["ep_reward_F"] for r in rows])
    return int(np.argsort(totals)[(len(totals) - 1) // 2])


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)
