"""Two benchmark runs paired cell by cell (hierarchical_agents.benchmark.compare)."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from hierarchical_agents.benchmark.cell import write_csv
from hierarchical_agents.benchmark.compare import (
    compare_runs,
    pooled_difference,
    read_run,
    setting_differences,
    to_markdown,
)
from hierarchical_agents.benchmark.storage import write_json

ROOT = Path(__file__).resolve().parents[1]


def settings(seed: int, masking: bool | None = False, cpu: str = "AMD EPYC") -> dict:
    """A cell's settings.json; ``masking=None`` records no action_masking."""
    lane = {"gamma": 0.99, "n_steps": 1}
    if masking is not None:
        lane["action_masking"] = masking
    return {
        "git_commit": f"{seed}" * 40,
        "platform": {"cpu": cpu, "python": "3.11.7"},
        "settings": {
            "algorithm": "PAH-MLGAT",
            "seed": seed,
            "train_episodes": 100,
            "test_episodes": 2,
            "overrides": {"lane": lane},
            "env_config": {"n_cavs": 5, "deceleration_lane_locked": False},
        },
        "version": "0.3.0",
    }


def write_cell(
    out: Path,
    algorithm: str,
    seed: int,
    exits: list[float],
    record: dict | None = None,
    finished: bool = True,
) -> None:
    """A cell folder whose test episodes exit ``exits`` and crash the rest."""
    folder = out / "cells" / algorithm / f"seed_{seed}"
    rows = [
        {
            "episode": k,
            "success_rate": e,
            "crash_rate": 1.0 - e,
            "missed_exit_rate": 0.0,
            "timeout_rate": 0.0,
            "not_entered_rate": 0.0,
        }
        for k, e in enumerate(exits)
    ]
    write_csv(folder / "test_episodes.csv", rows)
    write_json(folder / "settings.json", record or settings(seed))
    if finished:
        write_json(folder / "result.json", {"algorithm": algorithm, "seed": seed})


@pytest.fixture
def runs(tmp_path: Path) -> tuple[Path, Path]:
    base, variant = tmp_path / "base", tmp_path / "variant"
    for seed, (ours, theirs) in enumerate([(0.8, 0.6), (1.0, 0.9), (0.4, 0.7)]):
        write_cell(base, "PAH-MLGAT", seed, [ours, ours])
        write_cell(variant, "PAH-MLGAT", seed, [theirs, theirs], settings(seed, True))
    write_cell(base, "PAH-MLGAT", 3, [1.0, 1.0])  # no partner in the variant
    write_cell(variant, "PAH-MLGAT", 4, [0.0, 0.0], finished=False)  # unfinished
    write_cell(base, "PAH-GAT", 0, [0.5, 0.5])  # the variant has no PAH-GAT
    return base, variant


def test_compare_runs__pairs_the_seeds_both_finished(runs):
    base, variant = (read_run(r) for r in runs)
    assert sorted(variant.outcomes["PAH-MLGAT"]) == [0, 1, 2]  # seed 4 unfinished
    (row,) = compare_runs(base, variant)  # PAH-GAT: in the base run only
    assert row["algorithm"] == "PAH-MLGAT"
    assert row["seeds"] == [0, 1, 2]
    assert row["diff_per_seed"] == pytest.approx([-0.2, -0.1, 0.3])
    assert row["diff_mean"] == pytest.approx(0.0)
    # Student's t over 3 seeds: t(0.975, 2) · sd / √3
    assert row["diff_ci95"] == pytest.approx(4.302653 * 0.264575 / 3**0.5, rel=1e-4)
    assert (row["base_mean"], row["variant_mean"]) == pytest.approx((2.2 / 3,) * 2)
    assert row["base"][2]["crash_rate"] == pytest.approx(0.6)
    assert row["differences"] == {"overrides.lane.action_masking": (False, True)}
    assert row["commits"] == (["0" * 40, "1" * 40, "2" * 40],) * 2
    assert pooled_difference([row]) == {
        "cells": 3,
        "below": 2,
        "mean": pytest.approx(0.0),
        "ci95": pytest.approx(row["diff_ci95"]),
    }
    with pytest.raises(ValueError, match="PAH-GAT has no finished cell in .*variant"):
        compare_runs(base, variant, ["PAH-GAT"])


def test_read_run__refuses_a_folder_without_a_finished_cell(tmp_path):
    write_cell(tmp_path, "PAH-DNN", 0, [1.0], finished=False)
    with pytest.raises(ValueError, match="no finished cell"):
        read_run(tmp_path)
    write_cell(tmp_path, "PAH-DNN", 1, [1.0])
    (tmp_path / "cells" / "PAH-DNN" / "seed_1" / "settings.json").unlink()
    with pytest.raises(ValueError, match="seed_1 holds results without settings"):
        read_run(tmp_path)


def test_setting_differences__name_changed_settings_and_cpu_not_seed_or_commit():
    assert setting_differences(settings(0), settings(1)) == {}
    assert setting_differences(settings(0), settings(0, True, cpu="Intel Xeon")) == {
        "overrides.lane.action_masking": (False, True),
        "platform.cpu": ("AMD EPYC", "Intel Xeon"),
    }
    # A folder recorded before action_masking existed ran without it.
    assert setting_differences(settings(0, None), settings(0, False)) == {}
    assert setting_differences(settings(0, None), settings(0, True)) == {
        "overrides.lane.action_masking": (False, True)
    }
    older_env = settings(0)
    del older_env["settings"]["env_config"]["deceleration_lane_locked"]
    assert setting_differences(older_env, settings(0)) == {}
    extra = settings(0)
    extra["settings"]["validate_every"] = 25
    assert setting_differences(settings(0), extra) == {"validate_every": (None, 25)}


def test_to_markdown__states_the_differences_then_every_seed(tmp_path, runs):
    base, variant = runs
    other_cpu = tmp_path / "other_cpu"
    for seed in (0, 1):
        write_cell(other_cpu, "PAH-MLGAT", seed, [1.0], settings(seed, cpu="Intel"))
    text = to_markdown(compare_runs(read_run(base), read_run(variant)), "A", "B")
    assert "- `overrides.lane.action_masking`: False → True (PAH-MLGAT)" in text
    assert "CPUs differ" not in text and "git commits" not in text
    assert "| PAH-MLGAT | 0: 80.0 / 20.0 / 0.0 / 0.0; 1: 100.0" in text
    assert "0: -20.0, 1: -10.0, 2: +30.0" in text
    assert "+0.0 ± 65.7 points over 3 cells, 2 below" in text
    text = to_markdown(compare_runs(read_run(base), read_run(other_cpu)), "A", "C")
    assert "- `platform.cpu`: 'AMD EPYC' → 'Intel' (PAH-MLGAT)" in text
    assert "The CPUs differ" in text
    assert (
        "| PAH-MLGAT | 0: 80.0 / 20.0 / 0.0 / 0.0; 1: 100.0 / 0.0 / 0.0 / 0.0 |" in text
    )
    assert "The runs ran at other git commits" not in text  # same commits per seed
    assert "no finished cell of one seed in common" in to_markdown([], "A", "B")


def test_compare_runs_script__prints_the_comparison(runs):
    base, variant = runs
    done = subprocess.run(
        [sys.executable, "benchmarks/compare_runs.py", str(base), str(variant)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.startswith(f"base: {base}\nvariant: {variant}\n")
    assert "| PAH-MLGAT |" in done.stdout and "PAH-GAT |" not in done.stdout


def test_compare_runs__lists_the_rows_in_table_ivs_order(tmp_path):
    base, variant = tmp_path / "base", tmp_path / "variant"
    for run in (base, variant):
        for algorithm in ("Rule-based", "PAH-MLGAT", "PAH-GAT", "PAH-GCN"):
            write_cell(run, algorithm, 0, [1.0])
    rows = compare_runs(read_run(base), read_run(variant))
    assert [r["algorithm"] for r in rows] == [
        "PAH-GCN",
        "PAH-GAT",
        "PAH-MLGAT",
        "Rule-based",
    ]
    asked = compare_runs(read_run(base), read_run(variant), ["PAH-MLGAT", "PAH-GCN"])
    assert [r["algorithm"] for r in asked] == ["PAH-MLGAT", "PAH-GCN"]


def test_compare_runs__pairs_each_row_with_the_base_algorithm(tmp_path):
    base, variant = tmp_path / "dnn", tmp_path / "graphs"
    for seed, exit_share in enumerate([0.9, 0.5, 1.0]):
        record = settings(seed)
        record["settings"]["algorithm"] = "PAH-DNN"
        write_cell(base, "PAH-DNN", seed, [exit_share], record)
    for seed, (mlgat, gat) in enumerate([(1.0, 0.8), (0.75, 0.5)]):
        write_cell(variant, "PAH-MLGAT", seed, [mlgat])
        write_cell(variant, "PAH-GAT", seed, [gat])
    write_cell(variant, "PAH-DNN", 0, [0.0])
    runs = read_run(base), read_run(variant)
    rows = compare_runs(*runs, base_algorithm="PAH-DNN")
    # The variant's rows but PAH-DNN itself, in Table IV's order, each on the
    # seeds it shares with the base row.
    assert [(r["algorithm"], r["base_algorithm"]) for r in rows] == [
        ("PAH-GAT", "PAH-DNN"),
        ("PAH-MLGAT", "PAH-DNN"),
    ]
    gat, mlgat = rows
    assert mlgat["seeds"] == [0, 1]
    assert mlgat["diff_per_seed"] == pytest.approx([0.1, 0.25])
    assert gat["diff_per_seed"] == pytest.approx([-0.1, 0.0])
    assert mlgat["base"][1]["success_rate"] == pytest.approx(0.5)
    assert mlgat["differences"] == {"algorithm": ("PAH-DNN", "PAH-MLGAT")}
    (dnn,) = compare_runs(*runs, ["PAH-DNN"], base_algorithm="PAH-DNN")
    assert dnn["diff_per_seed"] == pytest.approx([-0.9])  # asked for: kept
    text = to_markdown(rows, "dnn", "graphs")
    assert "| PAH-MLGAT vs base PAH-DNN | 0: 90.0 / 10.0 / 0.0 / 0.0;" in text
    # (the helper records PAH-MLGAT as the algorithm of PAH-GAT's cells too)
    assert (
        "- `algorithm`: 'PAH-DNN' → 'PAH-MLGAT' "
        "(PAH-GAT vs base PAH-DNN, PAH-MLGAT vs base PAH-DNN)\n"
    ) in text
    with pytest.raises(ValueError, match="PAH-GCN has no finished cell in .*dnn"):
        compare_runs(*runs, base_algorithm="PAH-GCN")
    with pytest.raises(ValueError, match="PAH-GCN has no finished cell in .*graphs"):
        compare_runs(*runs, ["PAH-GCN"], base_algorithm="PAH-DNN")


def test_compare_runs_script__base_algo_and_refusals(tmp_path, monkeypatch, capsys):
    # In-process, as the perf scripts' tests run theirs:
    # test_compare_runs_script__prints_the_comparison runs the script itself.
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    script = importlib.import_module("compare_runs")
    for seed in (0, 1):
        write_cell(tmp_path, "Rule-based", seed, [1.0])
        write_cell(tmp_path, "PAH-MLGAT", seed, [0.5])
    runs = [str(tmp_path), str(tmp_path)]
    monkeypatch.setattr(
        sys, "argv", ["compare_runs.py", *runs, "--base-algo", "Rule-based"]
    )
    script.main()
    printed = capsys.readouterr().out
    assert "| PAH-MLGAT vs base Rule-based |" in printed
    assert "0: -50.0, 1: -50.0" in printed
    monkeypatch.setattr(
        sys, "argv", ["compare_runs.py", *runs, "--base-algo", "PAH-GCN"]
    )
    with pytest.raises(SystemExit) as refused:
        script.main()
    assert refused.value.code == 2
    assert "error: PAH-GCN has no finished cell in" in capsys.readouterr().err
