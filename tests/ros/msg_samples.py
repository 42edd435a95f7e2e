"""Filled instances of every stipp_msgs type, shared by the round-trip test and its peer."""

from __future__ import annotations

import math
from typing import Any

from stipp_msgs.msg import (
    FieldGrid,
    GPHyperparameters,
    PlannerStatus,
    Sample,
    SampleArray,
    SurveyConfig,
)
from stipp_msgs.srv import QueryPosterior


def _header(msg: Any, sec: int, frame: str = "map") -> Any:
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = 250_000_000
    msg.header.frame_id = frame
    return msg


def make_sample(i: int = 0) -> Sample:
    s = _header(Sample(), 10 + i)
    s.x, s.y, s.value, s.noise_variance, s.sensor_id = 12.5 + i, -3.25, 0.75 * i, 0.01, f"probe{i}"
    return s


def filled_messages() -> dict[str, Any]:
    """One message of every type, every field set to a non-default value."""
    grid = _header(FieldGrid(), 42)
    grid.origin_x, grid.origin_y, grid.resolution, grid.resolution_y = -10.0, 5.0, 20.0, 10.0
    grid.width, grid.height, grid.field_time = 3, 2, 55.5
    grid.mean = [0.5, -1.0, float("nan"), 2.0, 3.5, -0.25]
    grid.variance = [0.1, 0.2, float("nan"), 0.4, 0.5, 0.6]
    hyper = _header(GPHyperparameters(), 7)
    hyper.spatial_kernel, hyper.spatial_nu, hyper.temporal_kernel = "matern", 1.5, "rbf"
    hyper.temporal_nu, hyper.spatial_lengthscale, hyper.temporal_lengthscale = 2.5, 30.0, 20.0
    hyper.outputscale, hyper.noise_variance = 1.25, 0.01
    status = _header(PlannerStatus(), 9)
    status.replanning_index, status.tree_size, status.information_gain = 3, 812, 17.25
    status.predicted_mean_variance, status.stop_reason = 0.15, "variance_threshold"
    status.planning_wall_time, status.planner, status.message = 0.31, "IIG-ST", "ok"
    array = _header(SampleArray(), 11)
    array.samples = [make_sample(i) for i in range(3)]
    config = _header(SurveyConfig(), 1)
    config.scenario, config.planner, config.seed = "advection_diffusion", "IIG-ST", 1234567890123
    config.parameters_yaml = "planner:\n  variance_threshold: 0.15\n"
    return {
        "Sample": make_sample(5),
        "SampleArray": array,
        "FieldGrid": grid,
        "GPHyperparameters": hyper,
        "PlannerStatus": status,
        "SurveyConfig": config,
    }


def query_request() -> QueryPosterior.Request:
    req = QueryPosterior.Request()
    req.x, req.y, req.t = [1.0, 2.0], [3.0, 4.0], [5.0, 6.0]
    return req


def answer_query(req: QueryPosterior.Request) -> QueryPosterior.Response:
    """The peer's deterministic service answer: mean = x + y, variance = t."""
    res = QueryPosterior.Response()
    res.mean = [a + b for a, b in zip(req.x, req.y, strict=True)]
    res.variance = list(req.t)
    res.error = "" if len(req.x) else "no points"
    return res


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Compare two ROS messages field by field (NaN equals NaN); return the differing paths."""
    if hasattr(a, "get_fields_and_field_types"):
        out: list[str] = []
        for field in a.get_fields_and_field_types():
            out += differences(getattr(a, field), getattr(b, field), f"{path}.{field}")
        return out
    if isinstance(a, str) or not hasattr(a, "__len__"):
        same = a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))
        return [] if same else [f"{path}: {a!r} != {b!r}"]
    if len(a) != len(b):
        return [f"{path}: length {len(a)} != {len(b)}"]
    out = []
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        out += differences(float(x) if hasattr(x, "dtype") else x,
                           float(y) if hasattr(y, "dtype") else y, f"{path}[{i}]")
    return out
