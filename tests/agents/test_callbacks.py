from __future__ import annotations

import pytest
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents.callbacks import (
    EpisodeCheckpointCallback,
    ProgressBarCallback,
    StopTrainingOnEpisodes,
)


def test_episode_callbacks__stop_and_checkpoint_on_episode_counts(tmp_path) -> None:
    env = FakeRampEnv(episode_steps=30)
    model = ha.make_algorithm("PAH-DNN", env, seed=0)
    callbacks = [
        StopTrainingOnEpisodes(3),
        EpisodeCheckpointCallback(2, save_path=str(tmp_path), name_prefix="m"),
        ProgressBarCallback(3, unit="episode"),
    ]
    model.learn(10_000, callback=callbacks, progress_bar=False)
    assert model.num_episodes == 3
    assert model.num_timesteps == 90
    assert [p.name for p in tmp_path.glob("*.zip")] == ["m_60_steps.zip"]


@pytest.mark.parametrize(
    "make",
    [
        lambda: StopTrainingOnEpisodes(0),
        lambda: EpisodeCheckpointCallback(0, save_path="x"),
        lambda: ProgressBarCallback(3, unit="second"),
    ],
)
def test_episode_callbacks__bad_arguments_raise(make) -> None:
    with pytest.raises(ValueError):
        make()
