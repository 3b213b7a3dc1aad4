"""Benchmark profiles and command-line overrides."""

from __future__ import annotations

import pytest

from hierarchical_agents.benchmark.cli import build_parser, build_specs
from hierarchical_agents.benchmark.profiles import (
    PROFILES,
    Profile,
    exploration_overrides,
)
from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams


def test_paper_profile__uses_table_iii_schedules_as_they_are():
    paper = PROFILES["paper"]
    assert (paper.train_episodes, len(paper.seeds), paper.test_episodes) == (
        1000,
        5,
        10,
    )
    assert exploration_overrides("PAH-MLGAT", paper) == {}


def test_short_profiles__shrink_exploration_by_their_share_of_1000_episodes():
    quick = PROFILES["quick"]
    share = quick.train_episodes / 1000
    pah = exploration_overrides("PAH-GAT", quick)
    assert pah["lane"]["exploration_steps"] == round(
        DQNHyperparams().exploration_steps * share
    )
    assert pah["follow"]["noise_steps"] == round(DDPGHyperparams().noise_steps * share)
    assert set(exploration_overrides("D3QN", quick)) == {"dqn"}


def test_cli__overrides_merge_per_algorithm():
    args = build_parser().parse_args(
        [
            "--profile",
            "quick",
            "--algos",
            "PAH-GAT",
            "D3QN",
            "--seeds",
            "4",
            "--set",
            "lane.learning_rate=0.001",
            "--set",
            "PAH-GAT:follow.batch_size=32",
            "--env",
            "episode_seconds=60",
        ]
    )
    specs, out = build_specs(args)
    assert [(s.algorithm, s.seed) for s in specs] == [("PAH-GAT", 4), ("D3QN", 4)]
    gat, d3qn = specs
    assert gat.overrides["lane"]["learning_rate"] == 0.001
    assert gat.overrides["follow"]["batch_size"] == 32
    assert "noise_steps" in gat.overrides["follow"]  # merged, not replaced
    assert "follow" not in d3qn.overrides
    assert gat.env_config == {"episode_seconds": 60}


@pytest.mark.parametrize(
    "changes",
    [{"algorithms": ("PAH-XYZ",)}, {"seeds": ()}, {"train_episodes": 0}],
)
def test_bad_profile__raises(changes):
    with pytest.raises(ValueError):
        PROFILES["smoke"].with_changes(**changes)
    assert isinstance(PROFILES["smoke"], Profile)
