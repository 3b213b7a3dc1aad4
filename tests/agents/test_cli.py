from __future__ import annotations

import json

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
    cli.main(
        ["evaluate", "--model", str(out / "model.zip"), "--episodes", "1"]
        + ["--device", "cpu"]
    )
    assert "ep_reward_L" in capsys.readouterr().out


def test_cli__unknown_algorithm_exits() -> None:
    with pytest.raises(SystemExit):
        cli.main(["train", "--algo", "NOPE"])


@pytest.mark.parametrize("device", ["gpu", "cuda:0"])
def test_cli__unusable_device_exits_with_its_reason(device) -> None:
    import torch

    if device.startswith("cuda") and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(SystemExit, match=f"--device {device}"):
        cli.main(["train", "--device", device])


def test_cli__resume_finds_the_checkpoint_replay_buffer(tmp_path) -> None:
    ckpt = tmp_path / "PAH-DNN_3000_steps.zip"
    assert cli.replay_buffer_path(ckpt).name == "PAH-DNN_replay_buffer_3000_steps.pkl"
    assert cli.replay_buffer_path(tmp_path / "model.zip").name == "model.replay.pkl"


@pytest.fixture(scope="module")
def untrained_model(tmp_path_factory):
    """A PAH-DNN model for the real env, saved untrained (evaluation plumbing)."""
    import hierarchical_agents as ha

    path = tmp_path_factory.mktemp("model") / "model.zip"
    env = ha.make_env(ha.algorithm_env_config("PAH-DNN"))
    ha.make_algorithm("PAH-DNN", env, seed=0).save(path)
    return path


def test_evaluate__video_writes_a_gif_with_one_frame_per_step(
    untrained_model, tmp_path, monkeypatch, capsys
) -> None:
    from PIL import Image

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    video = tmp_path / "episode.gif"
    args = ["evaluate", "--model", str(untrained_model), "--episodes", "1"]
    short = ["--env", "episode_seconds=3", "--env", "cav_spawn_window=1"]
    cli.main([*args, *short, "--video", str(video)])
    out = capsys.readouterr().out
    assert "1000000" in out  # the episode's seed: the benchmark's first test seed
    with Image.open(video) as gif:
        frames = gif.n_frames
    assert frames == 31  # the reset's frame and one per 0.1 s step of 3 s
    assert f"video: {video} (31 frames)" in out
    text = out[out.index("{") : out.rindex("}") + 1]
    assert "NaN" not in text  # JSON has no NaN: an empty mean prints null
    summary = json.loads(text)
    assert summary["success_rate"] == 0.0  # 3 s: no CAV reaches the exit
    assert summary["travel_time_exited"] is None  # no exited trip to average


def test_evaluate__bad_video_suffix_and_render_without_display_fail_fast(
    untrained_model, monkeypatch
) -> None:
    args = ["evaluate", "--model", str(untrained_model)]
    with pytest.raises(ValueError, match="allowed suffixes"):
        cli.main([*args, "--video", "episode.mp4"])
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(cli.sys, "platform", "linux")
    with pytest.raises(SystemExit, match="no display.*--video"):
        cli.main([*args, "--render"])


def test_cli__version_and_help_name_their_command(capsys) -> None:
    import mixed_autonomy_env

    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert capsys.readouterr().out.strip() == (
        f"mixed-autonomy {mixed_autonomy_env.__version__}"
    )
    with pytest.raises(SystemExit):
        cli.main(["benchmark", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert help_text.startswith("usage: mixed-autonomy benchmark")
    assert "(default: smoke)" in help_text and "`" not in help_text


def test_import_without_torch__names_the_extra_to_install() -> None:
    import subprocess
    import sys

    code = "import sys; sys.modules['torch'] = None; import hierarchical_agents"
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode != 0
    assert "mixed-autonomy-grl[agents]" in proc.stderr.splitlines()[-1]
