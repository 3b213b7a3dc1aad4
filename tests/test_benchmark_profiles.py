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


def test_cli__the_rule_based_row_takes_no_learner_settings(tmp_path):
    from hierarchical_agents.benchmark.cell import (
        settings_conflict,
        settings_match,
        write_settings,
    )
    from hierarchical_agents.benchmark.storage import read_json, write_json

    args = build_parser().parse_args(
        ["--profile", "paper", "--algos", "PAH-DNN", "Rule-based", "--seeds", "0"]
        + ["--set", "lane.batch_size=32", "--out", str(tmp_path)]
    )
    (learned, rule_based), _ = build_specs(args)
    assert learned.overrides["lane"]["batch_size"] == 32
    assert rule_based.overrides == {}  # an untargeted --set skips it
    with pytest.raises(ValueError, match="unknown prefix 'Rule-based'"):
        build_specs(build_parser().parse_args(["--set", "Rule-based:lane.gamma=0.9"]))
    # A rule-based folder that recorded the --set items it was given (as
    # before) matches: they never changed what the driver did.
    write_settings(rule_based)
    path = rule_based.folder / "settings.json"
    record = read_json(path)
    record["settings"]["overrides"] = {"lane": {"batch_size": 32}}
    write_json(path, record)
    (rule_based.folder / "result.json").write_text("{}")
    assert settings_match(rule_based) and settings_conflict(rule_based) is None
    record["settings"]["test_episodes"] = 50  # other settings still count
    write_json(path, record)
    assert not settings_match(rule_based)
