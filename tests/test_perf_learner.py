from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture()
def perf_learner(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return importlib.import_module("perf_learner")


def run_main(module: ModuleType, monkeypatch: pytest.MonkeyPatch, *argv: str) -> None:
    monkeypatch.setattr(sys, "argv", ["perf_learner.py", *argv])
    module.main()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--set", "lane.action_masking=True"], "--set needs --end-to-end"),
        (["--end-to-end", "--rounds", "0"], "--rounds must be at least 1"),
        (
            ["--end-to-end", "--algos", "D3QN", "--set", "lane.action_masking=True"],
            "takes no argument ['lane']",
        ),
        (
            ["--end-to-end", "--algos", "PAH-DNN", "--set", "lane.masking=True"],
            "unknown DQNHyperparams keys ['masking']",
        ),
    ],
)
def test_perf_learner__refuses_bad_options(
    perf_learner, monkeypatch, capsys, argv, message
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        run_main(perf_learner, monkeypatch, *argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_end_to_end__times_defaults_and_the_setting_in_turns(
    perf_learner, monkeypatch, capsys
) -> None:
    run_main(
        perf_learner,
        monkeypatch,
        "--end-to-end",
        "--threads",
        "1",
        "--algos",
        "PAH-DNN",
        "--warmup",
        "20",
        "--steps",
        "10",
        "--rounds",
        "2",
        "--set",
        "lane.action_masking=True",
    )
    lines = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in lines if line.startswith("PAH-DNN")]
    assert [row[1] for row in rows[:2]] == ["defaults", "--set"]
    for row in rows[:2]:
        total, act, env_step, update, other = (float(x) for x in row[2:7])
        assert act > 0 and env_step > 0 and total > act + env_step
        assert update >= 0 and other >= 0  # the stopwatches do not overlap
    assert "total with --set / defaults:" in lines[-1]
    assert float(lines[-1].split()[-1]) > 0
