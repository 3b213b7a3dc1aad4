"""The benchmark end to end through its command line, at a tiny budget."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import os
import platform
import stat
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "--profile",
    "smoke",
    "--algos",
    "PAH-DNN",
    "PAH-MLGAT",
    "D3QN",
    "Rule-based",
    "--train-episodes",
    "1",
    "--test-episodes",
    "2",
    "--workers",
    "1",
    "--env",
    "episode_seconds=25",
    "--env",
    "cav_spawn_window=5",
]


def _argv(out: Path, *extra: str) -> list[str]:
    """The benchmark's arguments at the tiny budget, writing to ``out``."""
    return [*TINY, "--out", str(out), *extra]


def _run(out: Path, *extra: str) -> subprocess.CompletedProcess:
    """The benchmark script in a new Python process."""
    return subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "run_baselines.py"),
            *_argv(out, *extra),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )


def _main(out: Path, *extra: str) -> subprocess.CompletedProcess:
    """The benchmark's ``main`` in this process, its output captured.

    The script's start-up (its exit status, its imports) is tested by
    ``first_run`` and the first refusal of an unknown hyperparameter; the
    reruns call ``main`` here, which saves a Python start with torch (≈ 8 s
    of CPU) each.
    """
    from hierarchical_agents.benchmark import main

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            code = main(_argv(out, *extra))
        except SystemExit as exit_info:  # argparse refusals
            code = exit_info.code
    return subprocess.CompletedProcess([], code, stdout.getvalue(), stderr.getvalue())


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    # D3QN fails as it starts: no acceleration to choose from
    return out, _run(out, "--set", "D3QN:accelerations=()")


def test_smoke__table_has_the_rows_and_columns_of_table_iv(first_run):
    from hierarchical_agents.benchmark.table import TABLE_METRICS

    out, proc = first_run
    with open(out / "table_iv.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["algorithm"] for r in rows] == ["PAH-DNN", "PAH-MLGAT", "Rule-based"]
    for row in rows:
        assert int(row["episodes"]) == 2
        for metric in TABLE_METRICS:
            assert f"{metric}_mean" in row and f"{metric}_std" in row
        for metric in ("success_rate", "crash_rate", "reward_L", "reward_F"):
            assert np.isfinite(float(row[f"{metric}_mean"]))
    with open(out / "cells" / "PAH-DNN" / "seed_0" / "test_episodes.csv") as f:
        exits = sum(float(r["n_exited"]) for r in csv.DictReader(f))
    assert int(rows[0]["trips"]) == exits
    with open(out / "table_iv_improvements.csv", newline="") as f:
        assert [r["algorithm"] for r in csv.DictReader(f)] == ["PAH-MLGAT"]
    markdown = (out / "table_iv.md").read_text()
    assert "| PAH-MLGAT |" in markdown and "| Imp. over PAH-DNN |" in markdown
    assert "| Rule-based (not learned) |" in markdown
    outcomes = (out / "outcomes.md").read_text()
    assert "| PAH-MLGAT | 0: " in outcomes and "| Rule-based | 0: " in outcomes
    beside_paper = (out / "table_iv_vs_paper.md").read_text()
    assert "| PAH-MLGAT | 95.2 % (8.5 %) |" in beside_paper  # the paper's row
    assert "| 1 × 1, 2 |" in beside_paper  # 1 seed × 1 episode, 2 tests per seed
    assert "paper p_success" in proc.stdout
    stability = (out / "training_stability.md").read_text()  # learned rows only
    assert "| PAH-MLGAT | 0 | 1 | 1 |" in stability and "Rule-based" not in stability
    rule_based = out / "cells" / "Rule-based" / "seed_0"
    assert (rule_based / "result.json").exists()
    assert not (rule_based / "model.zip").exists()  # nothing is trained
    with open(rule_based / "test_episodes.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 2
    assert "p_success" in proc.stdout  # the table is printed
    assert "PAH-DNN seed 0: episode 1/1, training success" in proc.stdout


def test_smoke__cells_record_their_settings_and_files_are_0644(first_run):
    from hierarchical_agents.benchmark.storage import read_json

    out, _ = first_run
    record = read_json(out / "cells" / "PAH-DNN" / "seed_0" / "settings.json")
    assert record["settings"]["train_episodes"] == 1
    env_config = record["settings"]["env_config"]  # resolved: defaults filled in
    assert (env_config["episode_seconds"], env_config["cav_spawn_window"]) == (25, 5)
    assert env_config["route_features"] is True and env_config["n_cavs"] == 5
    assert record["version"]
    ran_on = record["platform"]  # where it ran: training differs across them
    assert ran_on["packages"]["torch"] == metadata.version("torch")
    assert ran_on["python"] == platform.python_version() and ran_on["cpu"]
    umask = os.umask(0)
    os.umask(umask)
    for path in (
        out / "table_iv.md",
        out / "cells" / "PAH-DNN" / "seed_0" / "model.zip",
    ):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_smoke__figures_are_valid_pngs(first_run):
    out, _ = first_run
    for name in (
        "training_curves",
        "trajectories_3d",
        "trajectories_lanes",
        "success_beside_paper",
    ):
        data = (out / f"{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_failing_cell__is_reported_while_the_others_finish(first_run):
    out, proc = first_run
    assert proc.returncode == 1
    assert "FAILED D3QN seed 0" in proc.stderr
    assert "accelerations must hold at least one value" in proc.stderr
    assert (out / "cells" / "D3QN" / "seed_0" / "error.txt").exists()
    for name in ("PAH-DNN", "PAH-MLGAT"):
        assert (out / "cells" / name / "seed_0" / "result.json").exists()


def test_second_invocation__skips_finished_cells_and_retries_the_failed(first_run):
    out, _ = first_run
    model = out / "cells" / "PAH-DNN" / "seed_0" / "model.zip"
    stamp = model.stat().st_mtime_ns
    proc = _main(out)
    assert proc.returncode == 0, proc.stderr
    assert model.stat().st_mtime_ns == stamp  # not retrained
    assert (out / "cells" / "D3QN" / "seed_0" / "result.json").exists()
    assert not (out / "cells" / "D3QN" / "seed_0" / "error.txt").exists()


def test_subset_rerun__reuses_cells_and_keeps_the_whole_table(first_run):
    out, _ = first_run
    proc = _main(out, "--algos", "Rule-based")
    assert proc.returncode == 0, proc.stderr
    assert "(reused 1 finished cells)" in proc.stdout
    with open(out / "table_iv.csv", newline="") as f:
        names = [r["algorithm"] for r in csv.DictReader(f)]
    # Every finished cell's row: D3QN's only where a retry on this worker
    # (test_second_invocation) finished it, so the test holds in any order.
    finished = sorted(p.parent.parent.name for p in out.glob("cells/*/*/result.json"))
    assert names == finished
    assert {"PAH-DNN", "PAH-MLGAT", "Rule-based"} <= set(names)
    assert (out / "trajectories_3d.png").exists()


def test_rerun_with_other_settings__is_refused_before_anything_runs(first_run):
    out, _ = first_run
    table = (out / "table_iv.md").read_bytes()
    proc = _main(out, "--env", "episode_seconds=30", "--algos", "PAH-DNN")
    assert proc.returncode == 2
    assert "refused" in proc.stderr and "episode_seconds" in proc.stderr
    assert (out / "table_iv.md").read_bytes() == table


def test_rerun_with_other_settings__leaves_mismatched_cells_out_of_the_report(
    first_run, tmp_path
):
    import shutil

    out, _ = first_run
    copy = tmp_path / "copy"
    shutil.copytree(out / "cells" / "Rule-based", copy / "cells" / "Rule-based")
    proc = _main(copy, "--algos", "Rule-based", "--test-episodes", "1", "--seeds", "1")
    assert proc.returncode == 0, proc.stderr
    assert "left out of the report: 1 finished cells" in proc.stdout
    with open(copy / "table_iv.csv", newline="") as f:
        (row,) = csv.DictReader(f)
    assert row["episodes"] == "1"  # seed 1's episode only
    assert not (copy / "training_curves.png").exists()  # nothing to draw
    assert "training: not drawn" in proc.stdout


def test_rerun_with_other_test_episodes__tests_the_trained_models_again(
    first_run, tmp_path
):
    import json
    import shutil

    out, _ = first_run
    copy = tmp_path / "copy"
    for algorithm in ("PAH-DNN", "Rule-based"):
        shutil.copytree(out / "cells" / algorithm, copy / "cells" / algorithm)
    cell = copy / "cells" / "PAH-DNN" / "seed_0"
    trained = {n: (cell / n).read_bytes() for n in ("model.zip", "train_episodes.csv")}
    old_tests = (cell / "test_episodes.csv").read_text().splitlines()
    old_record = json.loads((cell / "settings.json").read_text())
    old_result = json.loads((cell / "result.json").read_text())
    args = ("--algos", "PAH-DNN", "Rule-based", "--test-episodes", "3")
    proc = _main(copy, *args)
    assert proc.returncode == 0, proc.stderr
    assert "reused" not in proc.stdout
    assert {n: (cell / n).read_bytes() for n in trained} == trained  # not retrained
    tests = (cell / "test_episodes.csv").read_text().splitlines()
    assert len(tests) == 1 + 3 and tests[:3] == old_tests  # same first episodes
    record = json.loads((cell / "settings.json").read_text())
    assert record["settings"] == {**old_record["settings"], "test_episodes": 3}
    assert record["git_commit"] == old_record["git_commit"]
    assert record["platform"] == old_record["platform"]  # the training's
    assert set(record["test"]) == {"version", "git_commit", "platform"}
    result = json.loads((cell / "result.json").read_text())
    assert result["train_seconds"] == old_result["train_seconds"]
    assert not (cell / "train_state.json").exists()
    with open(copy / "table_iv.csv", newline="") as f:
        assert {r["episodes"] for r in csv.DictReader(f)} == {"3"}
    assert "(reused 2 finished cells)" in _main(copy, *args).stdout


def test_cell_tested_by_an_older_version__report_refused_until_tested_again(
    first_run, tmp_path
):
    import shutil

    from hierarchical_agents.benchmark.cell import read_csv, write_csv

    out, _ = first_run
    copy = tmp_path / "copy"
    shutil.copytree(out / "cells" / "PAH-DNN", copy / "cells" / "PAH-DNN")
    cell = copy / "cells" / "PAH-DNN" / "seed_0"
    trained = {n: (cell / n).read_bytes() for n in ("model.zip", "train_episodes.csv")}
    tests = read_csv(cell / "test_episodes.csv")
    for row in tests:
        del row["n_lane_changes_exited"]
    write_csv(cell / "test_episodes.csv", tests)
    # a report that includes the cell without testing it is refused
    proc = _main(copy, "--algos", "Rule-based")
    assert proc.returncode == 1
    assert "report not written" in proc.stderr and "Traceback" not in proc.stderr
    assert "n_lane_changes_exited" in proc.stderr and "rerun" in proc.stderr
    proc = _main(copy, "--algos", "PAH-DNN")  # the fix: its model is tested again
    assert proc.returncode == 0, proc.stderr
    assert "reused" not in proc.stdout
    assert {n: (cell / n).read_bytes() for n in trained} == trained  # not retrained
    with open(cell / "test_episodes.csv", newline="") as f:
        assert "n_lane_changes_exited" in next(csv.reader(f))
    assert (copy / "table_iv.md").exists()


def _tiny_cell(out_dir, seed: int, train_episodes: int):
    """A PAH-DNN cell of 20 s episodes that checkpoints after every episode."""
    from hierarchical_agents.benchmark.cell import CellSpec

    return CellSpec(
        algorithm="PAH-DNN",
        seed=seed,
        out_dir=str(out_dir),
        train_episodes=train_episodes,
        test_episodes=1,
        checkpoint_every=1,
        env_config={"episode_seconds": 20.0, "cav_spawn_window": 5.0},
    )


def test_interrupted_cell__resumes_from_its_checkpoint(tmp_path):
    from hierarchical_agents.benchmark.cell import (
        read_csv,
        run_cell,
        write_settings,
    )

    spec = _tiny_cell(tmp_path, seed=3, train_episodes=2)
    first = run_cell(dataclasses.replace(spec, train_episodes=1))
    assert first.status == "done"
    # Pretend the 2-episode run was killed after its first checkpoint: put
    # the 1-episode state back as a checkpoint and drop the result.
    folder = spec.folder
    (folder / "model.zip").rename(folder / "checkpoint.zip")
    (folder / "result.json").unlink()
    write_settings(spec)  # ... which had recorded the 2-episode settings
    from hierarchical_agents.benchmark.cell import make_env
    from hierarchical_agents.registry import load_algorithm

    load_algorithm(
        str(folder / "checkpoint.zip"), env=make_env(spec)
    ).save_replay_buffer(folder / "replay.pkl")
    (folder / "train_state.json").write_text('{"seconds": 1.0}')
    second = run_cell(spec)
    assert second.status == "done", second.error
    assert second.resumed_from == 1
    assert second.train_episodes == 2
    assert len(read_csv(folder / "train_episodes.csv")) == 2


def test_killed_cell__resumes_from_its_replay_checkpoint(tmp_path, monkeypatch):
    from hierarchical_agents.benchmark import cell as cell_module

    learns = {"learning_starts": 50, "train_freq": 20, "gradient_steps": 2}
    spec = dataclasses.replace(
        _tiny_cell(tmp_path, seed=3, train_episodes=3),
        overrides={"lane": learns, "follow": learns},  # replay matters from step 50
    )
    save = cell_module.EpisodeRecorder.checkpoint

    def killed_after_two(recorder):
        save(recorder)
        if recorder.model.num_episodes == 2:
            raise RuntimeError("killed")

    monkeypatch.setattr(cell_module.EpisodeRecorder, "checkpoint", killed_after_two)
    assert cell_module.run_cell(spec).status == "failed"
    folder = spec.folder
    assert (folder / "replay" / "manifest.pkl.gz").exists()
    assert len(list((folder / "replay").glob("chunk_*"))) == 2  # one per save
    monkeypatch.undo()
    result = cell_module.run_cell(spec)
    assert result.status == "done", result.error
    assert (result.resumed_from, result.train_episodes) == (2, 3)
    assert not (folder / "replay").exists()  # training state goes at the end
    # Nothing lost: the resumed run trains as the uninterrupted one.
    whole = dataclasses.replace(spec, out_dir=str(tmp_path / "whole"))
    assert cell_module.run_cell(whole).status == "done"
    logs = [(s.folder / "train_episodes.csv").read_text() for s in (spec, whole)]
    assert logs[0] == logs[1]


def test_ray_backend__runs_cells_as_tasks(tmp_path):
    pytest.importorskip("ray")  # the optional "distributed" extra
    proc = _run(tmp_path, "--backend", "ray", "--algos", "PAH-DNN")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "cells" / "PAH-DNN" / "seed_0" / "result.json").exists()


def test_validation__tests_the_best_model_and_leaves_training_unchanged(tmp_path):
    from hierarchical_agents.benchmark.cell import read_csv, run_cell

    spec = _tiny_cell(tmp_path / "plain", seed=2, train_episodes=3)
    validated = dataclasses.replace(
        spec, out_dir=str(tmp_path / "validated"), validate_every=2, validate_episodes=2
    )
    plain_result, result = run_cell(spec), run_cell(validated)
    assert plain_result.status == result.status == "done", result.error
    plain, folder = spec.folder, validated.folder
    # Validation draws no random numbers: the same training episodes.
    train_log = "train_episodes.csv"
    assert (plain / train_log).read_text() == (folder / train_log).read_text()
    rows = read_csv(folder / "validation.csv")
    assert [r["episode"] for r in rows] == [2.0, 3.0]  # every 2 and at the end
    best = max(rows, key=lambda r: (r["success_rate"], r["episode"]))
    assert result.tested_episode == int(best["episode"])
    assert (folder / "best_model.zip").exists()
    # The final model's test is kept beside the tested (best) model's.
    final = (folder / "test_episodes_final.csv").read_text()
    assert final == (plain / "test_episodes.csv").read_text()
    assert plain_result.tested_episode == 3
    from hierarchical_agents.benchmark.report import write_report

    files, _ = write_report([validated], Path(validated.out_dir))
    outcomes = Path(files["outcomes_md"]).read_text()
    assert f"| 2: {result.tested_episode} |" in outcomes  # the tested model named


def test_validation_settings__recorded_only_when_on():
    from hierarchical_agents.benchmark.cell import CellSpec, cell_settings

    spec = CellSpec("PAH-DNN", 0, "out", 3, 1, 1)
    assert "validate_every" not in cell_settings(spec)
    on = cell_settings(dataclasses.replace(spec, validate_every=5))
    assert (on["validate_every"], on["validate_episodes"]) == (5, 10)
    with pytest.raises(ValueError, match="validate_every"):
        dataclasses.replace(spec, validate_every=-1)


def test_cell_settings__record_the_learner_hyperparameters_resolved():
    from hierarchical_agents.benchmark.cell import CellSpec, cell_settings
    from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams

    spec = CellSpec("PAH-DNN", 0, "out", 3, 1, 1, overrides={"lane": {"gamma": 0.9}})
    overrides = cell_settings(spec)["overrides"]
    assert set(overrides) == {"lane", "follow"}
    assert overrides["lane"]["gamma"] == 0.9  # as given ...
    assert overrides["lane"]["buffer_size"] == DQNHyperparams().buffer_size  # ...
    assert overrides["follow"]["tau"] == DDPGHyperparams().tau  # and the defaults
    flat = cell_settings(dataclasses.replace(spec, algorithm="D3QN", overrides={}))
    assert flat["overrides"]["dqn"]["batch_size"] == DQNHyperparams().batch_size
    with pytest.raises(ValueError, match="unknown DQNHyperparams keys"):
        cell_settings(dataclasses.replace(spec, overrides={"lane": {"gama": 0.9}}))


def _resumable_cell(tmp_path):
    """A PAH-DNN cell folder with its settings and a checkpoint to resume."""
    from hierarchical_agents.benchmark.cell import CellSpec, write_settings

    spec = CellSpec("PAH-DNN", 0, str(tmp_path), 3, 1, 1)
    write_settings(spec)
    (spec.folder / "checkpoint.zip").write_bytes(b"")  # something to resume
    return spec


def test_settings_conflict__when_a_hyperparameter_default_changes(
    tmp_path, monkeypatch
):
    from hierarchical_agents.benchmark.cell import settings_conflict
    from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams
    from hierarchical_agents.pah import PAH

    spec = _resumable_cell(tmp_path)
    assert settings_conflict(spec) is None

    @dataclasses.dataclass(frozen=True)
    class LargerBuffer(DQNHyperparams):
        buffer_size: int = 300_000

    monkeypatch.setattr(
        PAH, "HYPERPARAMS", {"lane": LargerBuffer, "follow": DDPGHyperparams}
    )
    conflict = settings_conflict(spec)  # the same command, a new default
    assert conflict is not None and "'buffer_size': 300000" in conflict


def test_settings_conflict__none_for_an_env_field_added_later(tmp_path):
    import json

    from hierarchical_agents.benchmark.cell import settings_conflict

    spec = _resumable_cell(tmp_path)
    path = spec.folder / "settings.json"
    record = json.loads(path.read_text())
    # A folder recorded before the fields existed: the env then behaved as
    # route_deadlines_ahead_only=False, route_feature_scale=250.
    del record["settings"]["env_config"]["route_deadlines_ahead_only"]
    del record["settings"]["env_config"]["route_feature_scale"]
    path.write_text(json.dumps(record))
    then = {"route_deadlines_ahead_only": False, "route_feature_scale": 250.0}
    assert settings_conflict(dataclasses.replace(spec, env_config=then)) is None
    conflict = settings_conflict(spec)  # today's defaults: True, 500 m
    assert conflict is not None and "route_deadlines_ahead_only" in conflict
    assert "route_feature_scale" in conflict


def test_unknown_hyperparameter__is_refused_before_anything_runs(tmp_path, capsys):
    # The script's exit status once; the other refusals through ``main`` in
    # this process, which saves a Python start (≈ 7 s with torch) each.
    proc = _run(tmp_path, "--set", "PAH-DNN:lane.bufer_size=5")
    assert proc.returncode == 2
    assert "unknown DQNHyperparams keys ['bufer_size']" in proc.stderr
    from hierarchical_agents.benchmark import main

    for setting, message in [
        ("lane.buffer_size=5", "D3QN (D3QN) takes no argument ['lane']"),  # dqn.
        ("D3QN:dqn.batch_size=0", "DQNHyperparams.batch_size must be >= 1, got 0"),
        # Not a Python literal, so a string, and a truthy one: refused by type.
        (
            "PAH-DNN:follow.bootstrap_at_trip_end=false",
            "bootstrap_at_trip_end='false': expected bool",
        ),
        (
            "PAH-MLGAT:features_extractor_class=GAT",
            "unknown features_extractor_class 'GAT'",
        ),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            main(_argv(tmp_path, "--set", setting))
        assert exit_info.value.code == 2, setting
        assert message in capsys.readouterr().err, setting
    assert not (tmp_path / "cells").exists()


def test_train_env__applies_to_training_only(tmp_path):
    from hierarchical_agents.benchmark.cell import CellSpec, read_csv, run_cell

    spec = CellSpec(
        algorithm="PAH-DNN",
        seed=0,
        out_dir=str(tmp_path),
        train_episodes=2,
        test_episodes=2,
        checkpoint_every=1,
        env_config={"episode_seconds": 20.0, "cav_spawn_window": 5.0},
        train_env_config={"episode_seconds": 8.0},
    )
    result = run_cell(spec)
    assert result.status == "done", result.error
    train = read_csv(spec.folder / "train_episodes.csv")
    test = read_csv(spec.folder / "test_episodes.csv")
    assert max(r["ep_len"] for r in train) <= 80  # 8 s of 0.1 s steps
    assert max(r["ep_len"] for r in test) > 80


def test_train_env__recorded_when_set_and_must_keep_the_spaces():
    from hierarchical_agents.benchmark.cell import (
        CellSpec,
        cell_env_config,
        cell_settings,
        check_train_env,
    )

    spec = CellSpec("PAH-DNN", 0, "out", 3, 1, 1, env_config={"reward": {"c1": 2.0}})
    assert "train_env_config" not in cell_settings(spec)
    guarded = dataclasses.replace(
        spec,
        train_env_config={
            "cav_safe_braking": 5.0,
            "reward": {"guard_refusal_penalty": 50.0},
        },
    )
    training = cell_env_config(guarded, training=True)
    assert training["reward"] == {"c1": 2.0, "guard_refusal_penalty": 50.0}
    assert "cav_safe_braking" not in cell_env_config(guarded)
    recorded = cell_settings(guarded)["train_env_config"]
    assert recorded["cav_safe_braking"] == 5.0
    assert recorded["reward"]["c1"] == 2.0
    check_train_env(guarded)
    with pytest.raises(ValueError, match="observation_space"):
        check_train_env(
            dataclasses.replace(spec, train_env_config={"route_features": False})
        )


def test_train_env__changing_it_refuses_a_rerun(first_run):
    out, _ = first_run
    proc = _main(out, "--train-env", "episode_seconds=20")
    assert proc.returncode == 2, proc.stderr
    assert "train_env_config" in proc.stderr
