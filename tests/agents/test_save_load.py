from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import SMALL_NETS, fast_pah_kwargs
from fake_ramp_env import FakeRampEnv
from stable_baselines3.common.callbacks import CheckpointCallback

import hierarchical_agents as ha
from hierarchical_agents.layers import RowGATConv


def networks(model: ha.PAH) -> list[torch.nn.Module]:
    """The model's online networks: L's Q-network, F's actor and critic."""
    return [model.lane_agent.q_net, model.follow_agent.actor, model.follow_agent.critic]


def params(model: ha.PAH) -> list[torch.Tensor]:
    return [p.detach().clone() for net in networks(model) for p in net.parameters()]


def test_save_load__identical_predictions(tmp_path) -> None:
    env = FakeRampEnv()
    model = ha.make_algorithm("PAH-MLGAT", env, seed=0, **fast_pah_kwargs())
    model.learn(200, progress_bar=False)
    model.save(tmp_path / "model")
    loaded = ha.PAH.load(tmp_path / "model", env=FakeRampEnv())
    assert loaded.num_timesteps == 200
    assert loaded.lane_params == model.lane_params
    obs, _ = env.reset(seed=7)
    state_a = state_b = None
    for _ in range(6):
        a, state_a = model.predict(obs, state_a)
        b, state_b = loaded.predict(obs, state_b)
        np.testing.assert_array_equal(a["lane"], b["lane"])
        np.testing.assert_array_equal(a["accel"], b["accel"])
        obs, *_ = env.step(a)


def test_save_load__keeps_the_extractor_kwargs_of_every_network(tmp_path) -> None:
    kwargs = fast_pah_kwargs()
    kwargs["features_extractor_kwargs"]["edge_weighting"] = "log_bias"
    model = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)
    model.learn(60, progress_bar=False)
    model.save(tmp_path / "model")
    loaded = ha.PAH.load(tmp_path / "model", env=FakeRampEnv())
    modules = [m for net in networks(loaded) for m in net.modules()]
    layers = [m for m in modules if isinstance(m, RowGATConv)]
    assert len(layers) == 3
    assert {layer.edge_weighting for layer in layers} == {"log_bias"}


def test_save_load__d3qn_and_generic_loader(tmp_path) -> None:
    env = FakeRampEnv()
    model = ha.make_algorithm("D3QN", env, seed=0, features_extractor_kwargs=SMALL_NETS)
    model.learn(50, progress_bar=False)
    model.save(tmp_path / "d3qn.tmp")  # a suffix is kept (atomic writes)
    loaded = ha.load_algorithm(str(tmp_path / "d3qn.tmp"))
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(
        model.predict(obs)[0]["accel"], loaded.predict(obs)[0]["accel"]
    )


def test_training__same_seed_gives_identical_parameters() -> None:
    runs = []
    for _ in range(2):
        model = ha.make_algorithm(
            "PAH-MLGAT", FakeRampEnv(), seed=3, **fast_pah_kwargs()
        )
        model.learn(300, progress_bar=False)
        runs.append(params(model))
    for a, b in zip(*runs, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_checkpoint_callback__saves_model_and_buffers_and_training_resumes(
    tmp_path,
) -> None:
    env = FakeRampEnv()
    model = ha.make_algorithm("PAH-DNN", env, seed=0, **fast_pah_kwargs())
    ckpt = CheckpointCallback(
        60, str(tmp_path), name_prefix="pah", save_replay_buffer=True
    )
    model.learn(120, callback=ckpt, progress_bar=False)
    assert (tmp_path / "pah_120_steps.zip").exists()
    assert (tmp_path / "pah_replay_buffer_120_steps.pkl").exists()
    resumed = ha.PAH.load(tmp_path / "pah_120_steps.zip", env=FakeRampEnv())
    resumed.load_replay_buffer(tmp_path / "pah_replay_buffer_120_steps.pkl")
    assert len(resumed.follow_buffer) == len(model.follow_buffer)
    resumed.learn(60, progress_bar=False, reset_num_timesteps=False)
    assert resumed.num_timesteps == 180


def test_learn__logs_to_csv_with_sb3_logger(tmp_path) -> None:
    from stable_baselines3.common.logger import configure

    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(300, progress_bar=True)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0]
    for key in (
        "rollout/ep_reward_L",
        "rollout/ep_reward_F",
        "rollout/epsilon_L",
        "rollout/sigma_F",
        "train/loss_L",
        "train/critic_loss_F",
        "episode/success_rate",
    ):
        assert key in header


def test_replay_buffer_file__holds_the_filled_part_only(tmp_path) -> None:
    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    sizes = []
    for steps in (100, 400):
        model.learn(steps, progress_bar=False, reset_num_timesteps=False)
        model.save_replay_buffer(tmp_path / f"{steps}.pkl")
        sizes.append((tmp_path / f"{steps}.pkl").stat().st_size)
    capacity_bytes = sum(
        getattr(buffer, name).nbytes
        for buffer in (model.lane_buffer, model.follow_buffer)
        for name in buffer._ARRAYS
    )
    assert sizes[0] < sizes[1] < capacity_bytes / 5  # 500 of 4000 snapshots
    fresh = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=1, **fast_pah_kwargs())
    fresh.load_replay_buffer(tmp_path / "400.pkl")
    for old, new in ((model.lane_buffer, fresh.lane_buffer),
                     (model.follow_buffer, fresh.follow_buffer)):  # fmt: skip
        assert (new.buffer_size, new.pos, new.full) == (
            old.buffer_size,
            old.pos,
            old.full,
        )
        for name in old._ARRAYS:
            np.testing.assert_array_equal(getattr(new, name), getattr(old, name))


def test_episode_checkpoints__keep_only_the_latest_replay_buffer(tmp_path) -> None:
    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    ckpt = ha.callbacks.EpisodeCheckpointCallback(
        1, save_path=str(tmp_path), name_prefix="pah", save_replay_buffer=True
    )
    model.learn(300, callback=ckpt, progress_bar=False)
    assert model.num_episodes >= 2
    assert len(list(tmp_path.glob("pah_*_steps.zip"))) == model.num_episodes
    (buffer,) = tmp_path.glob("pah_replay_buffer_*_steps.pkl")
    assert buffer.name == f"pah_replay_buffer_{ckpt.num_timesteps}_steps.pkl"


def test_replay_buffers__sample_on_the_loading_models_device(tmp_path) -> None:
    model = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, **fast_pah_kwargs())
    model.learn(200, progress_bar=False)
    for buffer in (model.lane_buffer, model.follow_buffer):
        buffer.device = torch.device("meta")  # as if saved by a model elsewhere
    model.save_replay_buffer(tmp_path / "replay.pkl")
    fresh = ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=1, **fast_pah_kwargs())
    fresh.load_replay_buffer(tmp_path / "replay.pkl")
    rng = np.random.default_rng(0)
    for buffer in (fresh.lane_buffer, fresh.follow_buffer):
        batch = buffer.sample(8, rng)
        assert batch.rewards.device.type == "cpu"
        assert all(t.device.type == "cpu" for t in batch.observations.values())


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_device__cuda_without_a_cuda_device_is_an_error() -> None:
    with pytest.raises(ValueError, match="no CUDA device"):
        ha.make_algorithm("PAH-DNN", FakeRampEnv(), seed=0, device="cuda")
    assert ha.make_algorithm("PAH-DNN", FakeRampEnv(), device="auto").device.type == (
        "cpu"
    )


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
@pytest.mark.parametrize("algorithm", ["PAH-MLGAT", "D3QN"])
def test_cuda__trains_on_the_gpu_and_loads_on_the_cpu(tmp_path, algorithm) -> None:
    kwargs = (
        fast_pah_kwargs()
        if algorithm != "D3QN"
        else {"features_extractor_kwargs": SMALL_NETS}
    )
    model = ha.make_algorithm(algorithm, FakeRampEnv(), seed=0, device="cuda", **kwargs)
    model.learn(300, progress_bar=False)
    agents = [getattr(model, a, None) for a in ("lane_agent", "follow_agent", "agent")]
    nets = [n for a in agents if a is not None for n in vars(a).values()]
    devices = {
        p.device.type for n in nets if isinstance(n, torch.nn.Module)
        for p in n.parameters()
    }  # fmt: skip
    assert devices == {"cuda"}
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "replay.pkl")
    loaded = ha.load_algorithm(
        str(tmp_path / "model.zip"), env=FakeRampEnv(), device="cpu"
    )
    loaded.load_replay_buffer(tmp_path / "replay.pkl")
    obs, _ = FakeRampEnv().reset(seed=3)
    gpu, _ = model.predict(obs)
    cpu, _ = loaded.predict(obs)
    np.testing.assert_allclose(gpu["accel"], cpu["accel"], atol=1e-4)
    loaded.learn(50, progress_bar=False, reset_num_timesteps=False)  # on the CPU
