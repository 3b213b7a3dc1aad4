"""Strict, validated configuration."""

from __future__ import annotations

import dataclasses

import pytest

from mixed_autonomy_env.config import GraphConfig, RampConfig, make_config


def test_defaults__match_the_paper_scenario():
    cfg = RampConfig()
    assert (cfg.n_cavs, cfg.max_vehicles) == (5, 50)
    assert cfg.hv_flows == (360.0, 720.0, 720.0)
    assert cfg.hv_lane_speeds == (12.0, 18.0, 22.0)
    assert (cfg.dt, cfg.lane_decision_interval, cfg.episode_seconds) == (0.1, 5, 150)
    assert cfg.n_steps == 1500
    assert cfg.road_length == 1000.0


def test_config__is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RampConfig().dt = 0.2  # type: ignore[misc]


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"n_cavs": 6, "max_vehicles": 5}, "max_vehicles"),
        ({"hv_flows": (360.0, -1.0, 720.0)}, "hv_flows"),
        ({"hv_flows": (360.0, 720.0)}, "hv_flows"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.1}, "dt"),
        ({"merge_end": 1200.0}, "merge_end"),
        ({"diverge_end": 1500.0}, "diverge_end"),
        ({"diverge_start": 100.0}, "diverge_start"),
        ({"n_cavs": 0}, "n_cavs"),
        ({"n_cavs": 2.5}, "n_cavs"),
        ({"graph": "dense"}, "graph"),
        ({"speed_limit": float("nan")}, "speed_limit"),
        ({"cav_spawn_window": 200.0}, "cav_spawn_window"),
        ({"lane_decision_interval": 0}, "lane_decision_interval"),
        ({"record_trajectories": "yes"}, "record_trajectories"),
        ({"route_features": 1}, "route_features"),
    ],
)
def test_bad_config__raises_value_error_naming_the_field(overrides, field):
    with pytest.raises(ValueError, match=field):
        RampConfig(**overrides)


def test_mapping__converted_strictly_with_nested_parts():
    cfg = make_config(
        {"graph": "basic", "hv_flows": [0, 0, 0], "graph_params": {"lc_distance": 30.0}}
    )
    assert cfg.graph == "basic"
    assert cfg.hv_flows == (0, 0, 0)
    assert cfg.graph_params == GraphConfig(lc_distance=30.0)


def test_mapping__unknown_key_lists_the_valid_ones():
    with pytest.raises(ValueError, match="n_cav.*valid keys.*n_cavs"):
        make_config({"n_cav": 3})
    with pytest.raises(ValueError, match="lc_distanse"):
        make_config({"graph_params": {"lc_distanse": 3}})


def test_make_config__rejects_other_types():
    with pytest.raises(ValueError, match="RampConfig"):
        make_config(42)  # type: ignore[arg-type]
    assert make_config(None) == RampConfig()
