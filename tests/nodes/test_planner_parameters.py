"""The planner node's parameter rules (nodes.planner_parameters), without DDS."""

from __future__ import annotations

from typing import Any

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.nodes.common import SampleGate
from stipp_planner.nodes.planner_parameters import (
    CONFIG_PARAMS,
    NODE_PARAMS,
    check_node_parameters,
    config_summary,
    planner_config_from_parameters,
    pose_gate_settings,
    sample_gate_settings,
    schedule_settings,
    survey_t_max,
)
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.pose_gate import PoseGate
from stipp_planner.planning.replan_scheduler import ReplanScheduler


def values(**change: Any) -> dict[str, Any]:
    defaults = PlannerConfig()
    v: dict[str, Any] = {k: getattr(defaults, k) for k in CONFIG_PARAMS}
    v["stop_rules"] = list(v["stop_rules"])
    v |= {"planner": "IIG-ST", "bounds": [0.0, 500.0, 0.0, 500.0],
          "fleet_coordination": "sequential", "fleet": ""}
    return v | change


def test_every_exposed_parameter_is_a_config_field_with_a_description() -> None:
    fields = set(PlannerConfig.__dataclass_fields__)
    assert set(CONFIG_PARAMS) <= fields
    assert all(desc for desc, _, _ in CONFIG_PARAMS.values())


def test_the_defaults_give_the_default_config() -> None:
    assert check_node_parameters(values()) == PlannerConfig()
    assert planner_config_from_parameters(values(max_speed=7.0)).max_speed == 7.0


@pytest.mark.parametrize("change,match", [
    ({"planner": "RRT"}, r"planner must be one of \['IIG-ST'"),
    ({"variance_threshold": 0.0}, r"variance_threshold must be in \(0, 1\], got 0.0"),
    ({"bounds": [0.0, 500.0, 10.0, 10.0]}, "bounds must be"),
    ({"fleet_coordination": "chaos"}, "fleet_coordination must be one of"),
    ({"spatial_lengthscale": -1.0}, "spatial_lengthscale"),
])
def test_an_invalid_value_is_refused_with_its_name(change: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        check_node_parameters(values(**change))


def test_the_summary_names_the_planner_the_end_and_the_caps() -> None:
    cfg = PlannerConfig()
    assert config_summary("IIG", cfg, False) == (
        f"IIG (t_max {cfg.t_max:g} s, replanning every {cfg.replanning_interval:g} s, "
        f"sampling every {cfg.sampling_interval:g} s, speed {cfg.max_speed:g}, grid "
        f"{cfg.grid_nx}x{cfg.grid_ny}x{cfg.grid_nt}, max_iterations {cfg.max_iterations})")
    assert config_summary("IIG", cfg, True).startswith("IIG (open-ended, replanning every")


def node_values(**change: Any) -> dict[str, Any]:
    return values(frame_id="map", stamp_tolerance=1.0, pose_jump_tolerance=50.0,
                  sample_wait_timeout=5.0, stale_timeout=20.0, open_ended=False,
                  use_sim_time=False) | change


def test_the_gates_and_the_schedule_follow_the_parameters() -> None:
    v, cfg = node_values(bounds=[1.0, 2.0, 3.0, 4.0]), PlannerConfig(replanning_interval=10.0)
    gate = SampleGate(**sample_gate_settings(v))
    assert (gate.bounds, gate.frame_id, gate.stamp_tolerance) == ((1.0, 2.0, 3.0, 4.0), "map",
                                                                  1.0)
    poses = PoseGate(**pose_gate_settings(v, cfg))
    assert (poses.max_speed, poses.jump_tolerance, poses.stamp_tolerance) == \
        (cfg.max_speed, 50.0, 1.0)
    schedule = ReplanScheduler(**schedule_settings(v, cfg))
    assert (schedule.interval, schedule.t_max, schedule.sample_wait_timeout,
            schedule.stale_timeout) == (10.0, cfg.t_max, 5.0, 20.0)


def test_sim_time_widens_the_pose_stamps_and_open_ended_has_no_end() -> None:
    cfg = PlannerConfig(replanning_interval=10.0)
    assert pose_gate_settings(node_values(use_sim_time=True), cfg)["stamp_tolerance"] == 21.0
    assert survey_t_max(node_values(), cfg) == cfg.t_max
    assert survey_t_max(node_values(open_ended=True), cfg) == float("inf")
    assert schedule_settings(node_values(open_ended=True), cfg)["t_max"] == float("inf")


def test_the_node_table_is_apart_from_the_config_and_its_defaults_are_in_range() -> None:
    assert not set(NODE_PARAMS) & set(CONFIG_PARAMS)
    for name, (default, desc, low, high, read_only) in NODE_PARAMS.items():
        assert desc and isinstance(read_only, bool), name
        if low is not None:
            assert low <= default <= high, name
    # The defaults are valid parameters of a node (check_node_parameters accepts them).
    defaults = {k: v[0] for k, v in NODE_PARAMS.items()}
    check_node_parameters(values() | defaults)
