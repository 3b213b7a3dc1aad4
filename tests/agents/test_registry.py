from __future__ import annotations

import pytest
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents.extractors import MGATExtractor, MLMGATExtractor
from hierarchical_agents.registry import resolved_overrides


def _extractors(model: ha.PAH) -> set[type]:
    nets = [model.lane_agent.q_net, model.follow_agent.actor, model.follow_agent.critic]
    return {type(net.features_extractor) for net in nets}


def test_make_algorithm__an_extractor_given_by_name_replaces_the_rows_own() -> None:
    default = ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0)
    ablated = ha.make_algorithm(
        "PAH-MLGAT", FakeRampEnv(), seed=0, features_extractor_class="MGATExtractor"
    )
    assert _extractors(default) == {MLMGATExtractor}
    assert _extractors(ablated) == {MGATExtractor}


def test_unknown_extractor_name__is_refused_with_the_valid_names() -> None:
    with pytest.raises(ValueError, match="valid names: .*'MGATExtractor'"):
        resolved_overrides("PAH-MLGAT", {"features_extractor_class": "GATExtractor"})
    with pytest.raises(ValueError, match="unknown features_extractor_class"):
        ha.make_algorithm(
            "PAH-DNN", FakeRampEnv(), features_extractor_class="GATExtractor"
        )
