"""A synthetic recorded survey (every stipp topic) built without ROS, for the bag/tool tests.

The field is a closed form, so the truth on the evaluation grid and the samples are exact;
messages are serialized with rosbags' CDR codec (the same bytes rclpy publishes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from rosbags.typesys.store import Typestore

from stipp_planner.bag import BagWriter, QosSpec, stipp_typestore
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters

BOUNDS = (0.0, 500.0, 0.0, 500.0)
T_MAX = 100.0
HYPER = GPHyperparameters(spatial_lengthscale=100.0, temporal_lengthscale=100.0,
                          outputscale=1.0, noise_variance=0.01)
LATCHED = QosSpec("reliable", "transient_local", depth=1)
HISTORY = QosSpec("reliable", "transient_local", depth=1000)
SAMPLES_QOS = QosSpec("reliable", "transient_local", depth=20000)

#: topic -> (type, QoS) of everything a survey recording holds.
TOPICS = {
    "/samples": ("stipp_msgs/msg/Sample", SAMPLES_QOS),
    "/vehicle/pose": ("geometry_msgs/msg/PoseStamped", LATCHED),
    "/ground_truth": ("stipp_msgs/msg/FieldGrid", HISTORY),
    "/waypoints": ("nav_msgs/msg/Path", LATCHED),
    "/goal_pose": ("geometry_msgs/msg/PoseStamped", LATCHED),
    "/posterior": ("stipp_msgs/msg/FieldGrid", LATCHED),
    "/gp/hyperparameters": ("stipp_msgs/msg/GPHyperparameters", LATCHED),
    "/planner/status": ("stipp_msgs/msg/PlannerStatus", HISTORY),
    "/survey/config": ("stipp_msgs/msg/SurveyConfig", LATCHED),
    "/clock": ("rosgraph_msgs/msg/Clock", QosSpec()),
}


def field_value(x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The synthetic field [field units]."""
    return np.sin(x / 80.0) * np.cos(y / 120.0) + 0.004 * t * np.cos(x / 200.0)


def grid(nx: int = 25, ny: int = 25, nt: int = 50) -> QueryGrid:
    return QueryGrid.regular(BOUNDS, (0.0, T_MAX), nx=nx, ny=ny, nt=nt)


def truth_cube(g: QueryGrid) -> np.ndarray:
    tt, yy, xx = np.meshgrid(g.ts, g.ys, g.xs, indexing="ij")
    out = field_value(xx, yy, tt)
    out[:, 0, 0] = np.nan  # one land cell
    return out


def sample_array(n: int = 21, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``(samples (n, 4), noise (n,))`` along a circle, every 5 s, with seeded noise."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T_MAX, n)
    x = 250 + 180 * np.cos(t / 16.0)
    y = 250 + 180 * np.sin(t / 16.0)
    v = field_value(x, y, t) + rng.normal(0.0, 0.1, n)
    return np.column_stack([x, y, t, v]), np.full(n, 0.01)


def _stamp(ts: Typestore, t: float) -> object:
    ns = int(round(t * 1e9))
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ts: Typestore, t: float, frame: str = "map") -> object:
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, t), frame_id=frame)


def _pose(ts: Typestore, x: float, y: float, t: float, off: float = 0.0) -> object:
    T = ts.types  # noqa: N806
    return T["geometry_msgs/msg/PoseStamped"](
        header=_header(ts, t + off),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))


def _field_grid(ts: Typestore, mean: np.ndarray, var: np.ndarray | None, t: float,
                off: float = 0.0) -> object:
    ny, nx = mean.shape
    return ts.types["stipp_msgs/msg/FieldGrid"](
        header=_header(ts, t + off), origin_x=BOUNDS[0], origin_y=BOUNDS[2],
        resolution=(BOUNDS[1] - BOUNDS[0]) / nx, resolution_y=(BOUNDS[3] - BOUNDS[2]) / ny,
        width=nx, height=ny, field_time=float(t), mean=np.asarray(mean, np.float32).ravel(),
        variance=(np.zeros(0, np.float32) if var is None
                  else np.asarray(var, np.float32).ravel()))


@dataclass
class Survey:
    """Everything written into a synthetic survey bag, for the tests to compare against."""

    samples: np.ndarray
    noise: np.ndarray
    grid: QueryGrid
    truth: np.ndarray
    hyper: GPHyperparameters
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)  # (topic, ns, cdr)

    def count(self, topic: str) -> int:
        return sum(1 for m in self.messages if m[0] == topic)


def survey_messages(ts: Typestore | None = None, n_samples: int = 21, nt: int = 50,
                    namespace: str = "/", with_hyper: bool = True,
                    mission_start: float = 0.0) -> Survey:
    """The messages of a survey in the order a recorder would receive them.

    ``mission_start`` [s] is added to every header stamp (ROS time = survey time + it), as a
    robot on wall-clock time would stamp them; field times stay survey times.
    """
    off = mission_start
    ts = stipp_typestore() if ts is None else ts
    T = ts.types  # noqa: N806
    g = grid(nt=nt)
    truth = truth_cube(g)
    samples, noise = sample_array(n_samples)
    sv = Survey(samples, noise, g, truth, HYPER)
    events: list[tuple[float, str, object]] = []
    # As the graph records it: field_sim's message names the survey; the mapper latches its
    # own parameters on the same topic.
    field_params = {"field_sim": {"ros__parameters": {"seed": 7, "t_max": T_MAX}}}
    mapper_params = {"mapper": {"ros__parameters": HYPER.to_dict() | {"prior_mean": 0.0}}}
    events.append((0.0, "/survey/config", T["stipp_msgs/msg/SurveyConfig"](
        header=_header(ts, 0.0), scenario="synthetic", planner="IIG-ST", seed=7,
        parameters_yaml=yaml.safe_dump(field_params))))
    events.append((0.0, "/survey/config", T["stipp_msgs/msg/SurveyConfig"](
        header=_header(ts, 0.0), scenario="", planner="", seed=0,
        parameters_yaml=yaml.safe_dump(mapper_params))))
    if with_hyper:
        events.append((0.0, "/gp/hyperparameters", T["stipp_msgs/msg/GPHyperparameters"](
            header=_header(ts, 0.0), spatial_kernel="matern", spatial_nu=1.5,
            temporal_kernel="rbf", temporal_nu=0.0, spatial_lengthscale=100.0,
            temporal_lengthscale=100.0, outputscale=1.0, noise_variance=0.01)))
    for (x, y, t, v), nv in zip(samples, noise, strict=True):
        events.append((t, "/samples", T["stipp_msgs/msg/Sample"](
            header=_header(ts, t + off), x=float(x), y=float(y), value=float(v),
            noise_variance=float(nv), sensor_id="probe")))
        events.append((t, "/vehicle/pose", _pose(ts, x, y, t, off)))
    for k, t in enumerate(g.ts):
        events.append((float(t), "/ground_truth", _field_grid(ts, truth[k], None, t, off)))
    for k, t0 in enumerate(np.arange(0.0, T_MAX, 10.0)):
        path_t = np.linspace(t0 + 5, t0 + 20, 4)
        poses = [_pose(ts, 250 + 100 * np.cos(tt / 16), 250 + 100 * np.sin(tt / 16), tt)
                 for tt in path_t]
        events.append((t0, "/waypoints", T["nav_msgs/msg/Path"](header=_header(ts, t0),
                                                               poses=poses)))
        events.append((t0, "/goal_pose", poses[0]))
        events.append((t0, "/planner/status", T["stipp_msgs/msg/PlannerStatus"](
            header=_header(ts, t0), replanning_index=k, tree_size=100 + k,
            information_gain=1.5, predicted_mean_variance=0.2, stop_reason="ric",
            planning_wall_time=0.1, planner="IIG-ST", message="")))
        events.append((t0, "/posterior", _field_grid(
            ts, np.full(truth.shape[1:], 0.1 * k), np.full(truth.shape[1:], 0.5), t0)))
    for t in np.arange(0.0, T_MAX + 1, 1.0):
        events.append((float(t), "/clock", T["rosgraph_msgs/msg/Clock"](clock=_stamp(ts, t))))
    events.sort(key=lambda e: e[0])
    prefix = "/" + namespace.strip("/") if namespace.strip("/") else ""
    for t, topic, msg in events:
        name = topic if topic == "/clock" else prefix + topic
        sv.messages.append((name, int(round(t * 1e9)) + 1,
                            bytes(ts.serialize_cdr(msg, TOPICS[topic][0]))))
    return sv


def write_survey_bag(path: Path, survey: Survey, ts: Typestore | None = None,
                     **writer_kwargs: object) -> Path:
    """Write ``survey``'s messages into a new bag at ``path``; returns ``path``."""
    with BagWriter(path, typestore=ts, **writer_kwargs) as bag:
        for topic, stamp, data in survey.messages:
            base = topic if topic in TOPICS else "/" + topic.split("/", 2)[2]
            msgtype, qos = TOPICS[base]
            bag.add_topic(topic, msgtype, qos)
            bag.write(topic, stamp, data)
    return path
