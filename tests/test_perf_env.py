from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

import pytest

from mixed_autonomy_env.config import RampConfig

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture()
def bench(monkeypatch: pytest.MonkeyPatch) -> tuple[ModuleType, ModuleType]:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return (
        importlib.import_module("highway_env_reference"),
        importlib.import_module("perf_env"),
    )


def test_highway_env_reference__keeps_its_vehicle_count(bench) -> None:
    reference_module, _ = bench
    cfg = RampConfig(
        road_length=200.0,
        merge_start=20.0,
        merge_end=60.0,
        diverge_start=120.0,
        diverge_end=160.0,
    )
    reference = reference_module.HighwayEnvReference(cfg, 8, seed=1)
    for _ in range(150):
        reference.step()
    assert reference.n_vehicles == 8
    assert reference.recycled > 0
    assert reference.n_crashed == 0


def test_scaled_config__keeps_density_and_ramp_proportions(bench) -> None:
    _, perf = bench
    base, cfg = RampConfig(), perf.scaled_config(60)
    assert cfg.max_vehicles == 60
    assert cfg.road_length == pytest.approx(2 * base.road_length)
    assert cfg.diverge_end / cfg.road_length == pytest.approx(
        base.diverge_end / base.road_length
    )
    assert cfg.hv_flows == base.hv_flows


def test_perf_env__prints_a_row_per_size(bench, capsys) -> None:
    _, perf = bench
    assert perf.main(["--sizes", "10", "12", "--steps", "3", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line.split()[0] for line in out.splitlines() if line[:5].strip()]
    assert {"10", "12"} <= set(rows)
    assert "ours/highway_env" in out


def test_highway_env_graph_observer__builds_one_graph_per_controlled_vehicle(
    bench,
) -> None:
    reference_module, perf = bench
    cfg = perf.scaled_config(12)
    reference = reference_module.HighwayEnvReference(cfg, 12, seed=2)
    observer = reference_module.HighwayEnvGraphObserver(reference, 3)
    reference.step()
    observations = observer.observe()
    assert len(observations) == 3
    for obs in observations:
        assert obs["nodes"].shape == (12, len(reference_module.OBSERVED_FEATURES))
        assert obs["adj_L"].shape == obs["adj_F"].shape == (12, 12)
        assert obs["nodes"][0, 0] == 1.0  # the observer itself is present
        assert obs["adj_F"][0, 0] == 1.0  # and has its self-loop
        assert obs["gaps"].shape == (6,)


def test_perf_env__env_step_table_and_soak_at_a_tiny_size(bench, capsys) -> None:
    _, perf = bench
    argv = ["--sizes", "10", "--steps", "3", "--repeats", "1"]
    assert perf.main([*argv, "--env-vehicles", "12", "--soak", "1"]) == 0
    out = capsys.readouterr().out
    for row in ("gymnasium env", "pettingzoo env", "highway_env + obs"):
        assert row in out
    assert "env-step speed-up" in out
    assert "soak: 1 random-policy episodes" in out
    assert "checks: passed" in out


def test_perf_env__env_step_table_can_be_skipped(bench, capsys) -> None:
    _, perf = bench
    argv = ["--sizes", "10", "--steps", "3", "--repeats", "1", "--env-vehicles", "0"]
    assert perf.main(argv) == 0
    out = capsys.readouterr().out
    assert "gymnasium env" not in out
    assert "soak" not in out
