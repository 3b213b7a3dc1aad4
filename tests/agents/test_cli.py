from __future__ import annotations

import pytest
from fake_ramp_env import FakeRampEnv

from hierarchical_agents import cli


def test_cli__train_then_evaluate(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(
        cli, "make_env", lambda config, **kw: FakeRampEnv(graph=config["graph"])
    )
    out = tmp_path / "run"
    cli.main(
        [
            "train",
            "--algo",
            "PAH-DNN",
            "--episodes",
            "2",
            "--seed",
            "0",
            "--out",
            str(out),
            "--checkpoint-every",
            "1",
        ]
    )
    assert (out / "model.zip").exists() and (out / "progress.csv").exists()
    assert cli.load_algorithm(str(out / "model.zip")).num_episodes == 2
    # FakeRampEnv episodes last 30 steps: one checkpoint per episode.
    checkpoints = sorted((out / "checkpoints").glob("PAH-DNN_*_steps.zip"))
    assert [c.name for c in checkpoints] == [
        "PAH-DNN_30_steps.zip",
        "PAH-DNN_60_steps.zip",
    ]
    cli.main(["evaluate", "--model", str(out / "model.zip"), "--episodes", "1"])
    assert "ep_reward_L" in capsys.readouterr().out


def test_cli__unknown_algorithm_exits() -> None:
    with pytest.raises(SystemExit):
        cli.main(["train", "--algo", "NOPE"])


def test_cli__resume_finds_the_checkpoint_replay_buffer(tmp_path) -> None:
    ckpt = tmp_path / "PAH-DNN_3000_steps.zip"
    assert cli.replay_buffer_path(ckpt).name == "PAH-DNN_replay_buffer_3000_steps.pkl"
    assert cli.replay_buffer_path(tmp_path / "model.zip").name == "model.replay.pkl"
