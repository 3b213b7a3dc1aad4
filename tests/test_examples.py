"""Each interop recipe of examples/ at a tiny budget (docs/interop.md)."""

import importlib.util
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TINY = ["--episode-seconds", "5", "--n-cavs", "2"]  # 50-step episodes


def _load(name):
    spec = importlib.util.spec_from_file_location(
        f"example_{name}", EXAMPLES / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(autouse=True)
def _keep_torch_threads():
    """The scripts set torch's thread count; give the rest of the suite its own."""
    import torch

    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


def _check_episodes(episodes, with_sb3_stats=True):
    assert episodes, "no episode ended"
    for episode in episodes:
        assert 0.0 <= episode["success_rate"] <= 1.0
        if with_sb3_stats:
            assert int(episode["l"]) == 50 and np.isfinite(float(episode["r"]))


@pytest.mark.parametrize("action", ["box", "multidiscrete"])
def test_sb3_ppo(action):
    out = _load("sb3_ppo").main(
        ["--timesteps", "256", "--n-steps", "128", "--action", action, *TINY]
    )
    assert out["model"].num_timesteps == 256
    _check_episodes(out["episodes"])  # Monitor's r/l beside our metrics


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_sb3_sac_td3(algo):
    args = ["--algo", algo, "--timesteps", "200", "--buffer-size", "500"]
    args += ["--learning-starts", "150", "--hidden", "32", *TINY]
    out = _load("sb3_sac").main(args)
    model = out["model"]
    assert model.num_timesteps == 200
    assert model.replay_buffer.buffer_size == 500
    _check_episodes(out["episodes"])  # RecordEpisodeStatistics/Monitor + ours


def test_supersuit_vec_env():
    pytest.importorskip("supersuit")
    out = _load("supersuit_sb3").main(["--timesteps", "256", "--n-steps", "64", *TINY])
    assert out["model"].num_timesteps == 256
    _check_episodes(out["episodes"], with_sb3_stats=False)
    assert out["callback"].padded_steps > 0  # CAV 1 is padded until it appears


def test_torchrl_collector():
    pytest.importorskip("torchrl")
    out = _load("torchrl_collect").main(
        ["--batches", "3", "--frames-per-batch", "64", *TINY]
    )
    assert [batch.numel() for batch in out["batches"]] == [64, 64, 64]
    first = out["batches"][0]
    assert first["next", "cav", "observation"].shape == (64, 2, 6151)
    assert first["next", "cav", "info", "padded"].shape == (64, 2)
    assert len(out["episodes"]) == 3  # one 50-step episode per 64 frames
    _check_episodes(out["episodes"], with_sb3_stats=False)


def test_tianshou_collects_whole_episodes():
    pytest.importorskip("tianshou", reason="tianshou is in the [interop] extra only")
    example = _load("tianshou_aec")
    out = example.main(["--episodes", "1", *TINY])
    assert out["stats"].n_collected_episodes == 1
    # 50 env steps of 2 agents: the AEC episode is never cut short.
    assert out["stats"].lens.tolist() == [100]


@pytest.mark.parametrize("fixed", [True, False])
def test_tianshou_episode_outlives_the_first_finished_agent(fixed):
    pytest.importorskip("tianshou", reason="tianshou is in the [interop] extra only")
    example = _load("tianshou_aec")
    # CAV 0 keeps its lane on a 30 m acceleration lane: it crashes at ~2.7 s.
    env = example.make_env(5.0, 2, fixed_agents=fixed, merge_start=10.0, merge_end=40.0)
    env.reset(seed=0)
    keep = 1 * 5 + 2  # lane keep, acceleration 0 m/s^2
    steps = 0
    while True:
        _, _, terminated, truncated, _ = env.step(keep)
        steps += 1
        if terminated or truncated:
            break
    penv = env.env.unwrapped
    assert penv.simulator.outcome[0] == 4  # CAV 0 crashed
    if fixed:
        assert penv.agents == []  # Tianshou stopped at the real episode end
        assert steps % 2 == 0 and steps > 60  # both agents, every env step
    else:
        assert penv.agents == ["cav_1"]  # stopped while CAV 1 still drives


def test_rllib_multi_agent_ppo():
    pytest.importorskip(
        "ray.rllib",
        reason="RLlib pins gymnasium==1.2.2; install the [rllib] extra in a "
        "separate environment (docs/interop.md)",
    )
    out = _load("rllib_ppo").main(["--iterations", "1", *TINY])
    assert out["iterations"] == 1
    assert "success_rate" in out["metrics"]


def test_rllib_in_its_own_environment():
    """RLlib's gymnasium pin keeps it out of this environment: run it in its own."""
    python = os.environ.get("RLLIB_PYTHON")
    if not python:
        pytest.skip(
            "set RLLIB_PYTHON to the python of an environment with the [rllib] "
            "extra (docs/interop.md)"
        )
    root = EXAMPLES.parent
    env = {**os.environ, "PYTHONPATH": str(root)}
    args = [python, str(EXAMPLES / "rllib_ppo.py"), "--iterations", "1", *TINY]
    run = subprocess.run(
        args, cwd=root, env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "iteration 1: 200.0 env steps, success rate" in run.stdout
