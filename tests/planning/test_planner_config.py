"""PlannerConfig: paper defaults, YAML loading, and every user-facing error path."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.planning.config import (
    PlannerConfig,
    default_config_path,
    load_planner_config,
    planner_config_from_mapping,
)


def test_paper_defaults() -> None:
    cfg = PlannerConfig()
    # Experimental setting: 100 map units per 5 time units, sample every 5, replan every 10.
    assert cfg.step_length == pytest.approx(100.0)
    assert cfg.sampling_interval == 5.0
    assert cfg.steps_per_replan == 2
    assert cfg.t_max == 100.0
    assert math.isinf(cfg.max_distance)
    assert cfg.variance_threshold == 0.15
    assert cfg.spatial_kernel == "matern" and cfg.spatial_nu == 1.5
    assert cfg.temporal_kernel == "rbf"
    assert (cfg.grid_nx, cfg.grid_ny, cfg.grid_nt) == (25, 25, 50)
    assert cfg.grid_nx * cfg.grid_ny * cfg.grid_nt == 31_250
    assert (cfg.coverage_observations, cfg.coverage_path_length) == (21, 1610.0)


def test_packaged_yaml_matches_dataclass_defaults() -> None:
    path = default_config_path()
    assert path.name == "planner_defaults.yaml"
    assert load_planner_config(path).to_mapping() == PlannerConfig().to_mapping()
    assert load_planner_config().to_mapping() == PlannerConfig().to_mapping()


def test_yaml_overrides_and_coercion(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("planner:\n  max_iterations: 40.0\n  max_distance: .inf\n  start: [10, 20]\n"
                 "  stop_rules: [ric, variance_threshold]\n")
    cfg = load_planner_config(p)
    assert cfg.max_iterations == 40 and isinstance(cfg.max_iterations, int)
    assert cfg.start == (10.0, 20.0)
    assert cfg.stop_rules == ("ric", "variance_threshold")
    assert cfg.replace(max_speed=10).step_length == pytest.approx(50.0)


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        ({"max_sped": 3.0}, "unknown planner config key 'max_sped'; did you mean 'max_speed'?"),
        ({"zzz": 1}, "unknown planner config key 'zzz'"),
        ({"max_iterations": "ten"}, "max_iterations must be an integer, got 'ten' (str)"),
        ({"max_iterations": 2.5}, "max_iterations must be an integer, got 2.5 (float)"),
        ({"max_speed": True}, "max_speed must be a number, got True (bool)"),
        ({"pruning": 1}, "pruning must be a boolean, got 1 (int)"),
        ({"backend": "fast"}, "backend must be one of ['exact', 'love'], got 'fast'"),
        ({"max_speed": -1.0}, "max_speed must be > 0, got -1.0"),
        ({"variance_threshold": -0.1}, "variance_threshold must be >= 0, got -0.1"),
        ({"path_similarity": 1.0}, "path_similarity must be in [0, 1), got 1.0"),
        ({"stop_rules": "ric"}, "stop_rules must be a list of rule names, got 'ric'"),
        ({"stop_rules": ["rik"]},
         "stop_rules entry must be one of ['variance_threshold', 'ric'], got 'rik'"),
        ({"replanning_interval": 7.0}, "replanning_interval must be a positive multiple of"),
        ({"planning_horizon": 2.0}, "planning_horizon (2.0) must be >= sampling_interval (5.0)"),
        ({"start": [1.0]}, "start must be null or a pair of numbers [x, y], got [1.0]"),
        ({"spatial_lengthscale": float("nan")}, "spatial_lengthscale must not be NaN"),
    ],
)
def test_invalid_settings_raise(mapping: dict, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        planner_config_from_mapping(mapping)
    assert message in str(err.value)


def test_replace_rejects_unknown_key() -> None:
    with pytest.raises(ConfigError, match="unknown planner config key 'horizon'"):
        PlannerConfig().replace(horizon=3.0)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read planner config"):
        load_planner_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("max_speed: [1,\n")
    with pytest.raises(ConfigError, match="is not valid YAML"):
        load_planner_config(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="planner config must be a mapping, got list"):
        load_planner_config(listy)
    typo = tmp_path / "typo.yaml"
    typo.write_text("t_mx: 50\n")
    with pytest.raises(ConfigError, match=r"typo.yaml: unknown planner config key 't_mx'"):
        load_planner_config(typo)
