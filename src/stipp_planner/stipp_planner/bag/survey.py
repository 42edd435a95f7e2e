r"""A recorded survey as arrays: samples, ground truth, kernel, configuration, path.

ROS-free (no rclpy): decodes a :class:`~stipp_planner.bag.reader.BagReader`'s stipp topics
(issue 7's node graph, ``docs/graph.md``) into what the offline evaluation of Booth & Carpin,
Section V needs: the samples ``(x, y, t, value)`` with their noise variances, the ground-truth
snapshots on the evaluation grid, the survey's spatiotemporal kernel (eq. 7) and the vehicle's
path. Topics are found by name suffix and type in any namespace (``/samples``,
``/robot1/samples``); a bag holding several namespaces needs ``namespace`` to choose.

Messages delivered twice (a restarted recorder receives the transient-local history again, and
a merged survey folder holds both copies) are de-duplicated: samples by their exact contents,
ground-truth snapshots by field time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from stipp_planner.bag.reader import BagReader
from stipp_planner.errors import DataError, InvalidInputError, StippError
from stipp_planner.gp.validation import ValueLimits, sample_problem

if TYPE_CHECKING:  # importing stipp_planner.gp loads torch (seconds); replay does not need it
    from stipp_planner.gp.hyperparameters import GPHyperparameters

#: (topic suffix, type) of every stream the survey tools read.
SURVEY_TOPICS: dict[str, tuple[str, str]] = {
    "samples": ("samples", "stipp_msgs/msg/Sample"),
    "pose": ("vehicle/pose", "geometry_msgs/msg/PoseStamped"),
    "ground_truth": ("ground_truth", "stipp_msgs/msg/FieldGrid"),
    "waypoints": ("waypoints", "nav_msgs/msg/Path"),
    "goal": ("goal_pose", "geometry_msgs/msg/PoseStamped"),
    "posterior": ("posterior", "stipp_msgs/msg/FieldGrid"),
    "hyperparameters": ("gp/hyperparameters", "stipp_msgs/msg/GPHyperparameters"),
    "status": ("planner/status", "stipp_msgs/msg/PlannerStatus"),
    "config": ("survey/config", "stipp_msgs/msg/SurveyConfig"),
}

_HYPER_FIELDS = ("spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance",
                 "spatial_kernel", "spatial_nu", "temporal_kernel", "temporal_nu")


def stamp_seconds(stamp: Any) -> float:
    """A decoded ``builtin_interfaces/Time`` to seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


@dataclass
class SurveyRecording:
    """The arrays of one recorded survey.

    Attributes:
        namespace: Namespace of the survey's topics (``"/"`` or ``"/robot1/"``).
        topics: Stream key of :data:`SURVEY_TOPICS` -> fully qualified topic name found.
        samples: Observations, shape ``(n, 4)``, columns ``x, y, t, value`` in stamp order;
            ``t`` in survey time (stamp minus the mission start the ground truth shows).
        noise_variance: Noise variance of each sample, shape ``(n,)`` [field units^2].
        truth: Ground truth, shape ``(nt, ny, nx)`` (NaN = land), or None if not recorded.
        truth_times: Field times of the truth snapshots, shape ``(nt,)`` [s].
        bounds: ``(xmin, xmax, ymin, ymax)`` of the truth (or posterior) grid, or None.
        grid_shape: ``(ny, nx)`` of that grid, or None.
        hyperparameters: Latest recorded ``gp/hyperparameters``, or None.
        config: ``survey/config`` as a dict (``scenario``, ``planner``, ``seed``,
            ``parameters`` parsed from its YAML), or None.
        poses: Vehicle poses, shape ``(k, 3)``, columns ``x, y, t``.
        waypoints: Latest planned path, shape ``(w, 3)``, columns ``x, y, t``.
        frame_id: Map frame of the samples.
        notes: Lines about what was dropped or missing.
    """

    namespace: str
    topics: dict[str, str]
    samples: np.ndarray
    noise_variance: np.ndarray
    truth: np.ndarray | None
    truth_times: np.ndarray
    bounds: tuple[float, float, float, float] | None
    grid_shape: tuple[int, int] | None
    hyperparameters: GPHyperparameters | None
    config: dict[str, Any] | None
    poses: np.ndarray
    waypoints: np.ndarray
    frame_id: str = "map"
    notes: list[str] = field(default_factory=list)

    def config_hyperparameters(self) -> dict[str, Any]:
        """Kernel values found in ``survey/config``'s parameter YAML (the mapper's first).

        Returns:
            Field name -> value for every :class:`GPHyperparameters` field found (may be empty).
        """
        params = (self.config or {}).get("parameters")
        best: dict[str, Any] = {}
        for path, mapping in _mappings(params, ()):
            found = {k: mapping[k] for k in _HYPER_FIELDS if k in mapping}
            if "spatial_lengthscale" in found and "temporal_lengthscale" in found:
                if any("mapper" in str(p) for p in path):
                    return found
                best = best or found
        return best

    def config_value(self, key: str) -> Any:
        """The first value of ``key`` in ``survey/config``'s YAML (a mapper's first), or None."""
        params = (self.config or {}).get("parameters")
        fallback = None
        for path, mapping in _mappings(params, ()):
            if key in mapping:
                if any("mapper" in str(p) for p in path):
                    return mapping[key]
                fallback = mapping[key] if fallback is None else fallback
        return fallback


def _mappings(node: Any, path: tuple[str, ...]) -> Iterable[tuple[tuple[str, ...], dict]]:
    if isinstance(node, dict):
        yield path, node
        for key, value in node.items():
            yield from _mappings(value, (*path, str(key)))


def find_namespaces(bag: BagReader) -> list[str]:
    """Namespaces holding a stipp ``samples`` topic (``"/"``, ``"/robot1/"``, ...)."""
    suffix, msgtype = SURVEY_TOPICS["samples"]
    return sorted(name[: -len(suffix)] for name in bag.topics_of_type(msgtype)
                  if name.endswith("/" + suffix))


_VEHICLE_KEYS = ("samples", "pose", "waypoints", "goal", "status", "config")


def fleet_parent(namespaces: list[str]) -> str | None:
    """The outer namespace of a fleet's vehicles (``/x/robot_0/``, ``/x/robot_1/`` -> ``/x/``).

    Returns:
        The parent namespace if ``namespaces`` are two or more ``<parent>robot_<i>/`` of one
        parent (``docs/graph.md``, multi-robot surveys), else None.
    """
    import re

    parents = set()
    for ns in namespaces:
        m = re.fullmatch(r"(.*/)robot_\d+/", ns)
        if m is None:
            return None
        parents.add(m.group(1))
    return parents.pop() if len(namespaces) > 1 and len(parents) == 1 else None


def _describe_topics(bag: BagReader) -> str:
    listing = ", ".join(f"{t.name} [{t.msgtype}]" for t in bag.topics.values())
    return listing or "none"


def survey_topics(bag: BagReader, namespace: str | None = None,
                  require: Iterable[str] = ("samples",)) -> tuple[str, dict[str, str]]:
    """Choose the survey's namespace and find its topics.

    Args:
        bag: The bag.
        namespace: ``"/robot1"`` (leading/trailing slashes optional); found if None.
        require: Stream keys of :data:`SURVEY_TOPICS` that must be present.

    Returns:
        ``(namespace, {stream key: topic name})``.

    Raises:
        DataError: No stipp survey topics (only foreign ones), several namespaces and none
            chosen, or a required stream missing.
    """
    if namespace is None:
        found = find_namespaces(bag)
        if not found:
            raise DataError(
                f"{bag.files[0].parent} holds no stipp survey topics (no "
                f"stipp_msgs/msg/Sample on a 'samples' topic); it has: {_describe_topics(bag)}")
        if len(found) > 1:
            raise DataError(f"the bag holds {len(found)} surveys, in namespaces "
                            f"{', '.join(found)}; choose one with --namespace")
        ns = found[0]
    else:
        ns = "/" + namespace.strip("/") + "/" if namespace.strip("/") else "/"
    topics: dict[str, str] = {}
    for key, (suffix, msgtype) in SURVEY_TOPICS.items():
        name = ns + suffix
        info = bag.topics.get(name)
        if info is not None and info.msgtype == msgtype and info.count:
            topics[key] = name
        elif info is not None and info.msgtype != msgtype:
            raise DataError(f"topic {name} carries {info.msgtype}, expected {msgtype}")
    missing = [key for key in require if key not in topics]
    if missing:
        want = ", ".join(f"{ns}{SURVEY_TOPICS[k][0]} [{SURVEY_TOPICS[k][1]}]" for k in missing)
        raise DataError(f"the bag has no messages on {want}; it has: {_describe_topics(bag)}")
    return ns, topics


def hyperparameters_from_msg(msg: Any) -> GPHyperparameters:
    """A decoded ``stipp_msgs/GPHyperparameters`` to the core record.

    A smoothness the message marks as ignored (RBF kernels) is replaced by the default 1.5.

    Raises:
        DataError: The recorded values are invalid.
    """
    from stipp_planner.gp.hyperparameters import MATERN_NUS, GPHyperparameters

    values = {k: getattr(msg, k) for k in _HYPER_FIELDS}
    for kernel, nu in (("spatial_kernel", "spatial_nu"), ("temporal_kernel", "temporal_nu")):
        if values[kernel] != "matern" and float(values[nu]) not in MATERN_NUS:
            values[nu] = 1.5
    try:
        return GPHyperparameters(**values)
    except InvalidInputError as exc:
        raise DataError(f"the recorded gp/hyperparameters are invalid: {exc}") from exc


def load_survey(bag: BagReader, namespace: str | None = None,
                limits: ValueLimits | None = None) -> SurveyRecording:
    """Decode a recorded survey's streams into arrays.

    Samples with non-finite or implausible numbers (:func:`~stipp_planner.gp.validation.
    sample_problem`: a ``DBL_MAX`` value, ``x = 1e300``, a fill sentinel) are skipped, with a
    note that counts them by reason.

    Args:
        bag: The bag (one or several files, merged).
        namespace: The survey's namespace; found if None (see :func:`survey_topics`).
        limits: Plausible sample ranges; :class:`~stipp_planner.gp.validation.ValueLimits`
            defaults if None.

    A fleet's bag (samples in ``<ns>robot_0/``, ``<ns>robot_1/``, ...; ``namespace`` None) is
    merged: every vehicle's samples, poses and configuration with the shared ground truth,
    posterior and hyperparameters of ``<ns>``; ``poses`` holds one vehicle after the other,
    separated by a NaN row.

    Returns:
        The recording; ``truth`` is None when ``ground_truth`` was not recorded (a real robot).

    Raises:
        DataError: No survey topics, inconsistent grids, or undecodable messages.
    """
    notes: list[str] = []
    vehicles = find_namespaces(bag) if namespace is None else []
    parent = fleet_parent(vehicles)
    if parent is None:
        ns, topics = survey_topics(bag, namespace)
        by_topic = {name: key for key, name in topics.items()}
    else:
        ns, topics = survey_topics(bag, parent, require=())
        by_topic = {name: key for key, name in topics.items()}
        for v in vehicles:
            _, own = survey_topics(bag, v)
            by_topic.update({name: key for key, name in own.items() if key in _VEHICLE_KEYS})
        topics = {**{k: n for n, k in by_topic.items()}, **topics}
        notes.append(f"a fleet of {len(vehicles)} vehicles ({', '.join(vehicles)}): their "
                     "samples merged into one map")
    decoded: dict[str, list[Any]] = {key: [] for key in set(by_topic.values())}
    pose_owner: list[str] = []
    seen_samples: set[bytes] = set()
    duplicates = 0
    for msg in bag.messages(list(by_topic)):
        key = by_topic[msg.topic]
        if key == "pose":
            pose_owner.append(msg.topic)
        if key == "samples":
            if msg.data in seen_samples:
                duplicates += 1
                continue
            seen_samples.add(msg.data)
        decoded[key].append(bag.deserialize(msg))
    if duplicates:
        notes.append(f"dropped {duplicates} duplicate sample message(s) (re-delivered history)")

    rows, noise = [], []
    dropped: dict[str, int] = {}
    first: dict[str, str] = {}
    frame_ids: set[str] = set()
    for s in decoded["samples"]:
        row = (float(s.x), float(s.y), stamp_seconds(s.header.stamp), float(s.value))
        poison = sample_problem(*row, float(s.noise_variance), limits)
        if poison is not None:
            dropped[poison[0]] = dropped.get(poison[0], 0) + 1
            first.setdefault(poison[0], poison[1])
            continue
        rows.append(row)
        noise.append(float(s.noise_variance))
        frame_ids.add(s.header.frame_id)
    if dropped:
        notes.append(f"skipped {sum(dropped.values())} sample(s) with non-finite or "
                     "implausible numbers: " + "; ".join(
                         f"{reason} {n} (first: {first[reason]})"
                         for reason, n in sorted(dropped.items())))
    samples = np.array(rows, dtype=float).reshape(-1, 4)
    noise_arr = np.array(noise, dtype=float)
    order = np.argsort(samples[:, 2], kind="stable")
    samples, noise_arr = samples[order], noise_arr[order]

    truth, truth_times, bounds, grid_shape = _truth_cube(decoded.get("ground_truth", []), notes)
    # Survey time vs ROS time: a snapshot is stamped in ROS time and describes field_time (survey
    # time); a constant difference is the mission start, which the samples are shifted by.
    offsets = {round(stamp_seconds(g.header.stamp) - float(g.field_time), 3)
               for g in decoded.get("ground_truth", [])}
    mission_start = offsets.pop() if len(offsets) == 1 else 0.0
    if mission_start:
        samples[:, 2] -= mission_start
        notes.append(f"survey time = ROS time - {mission_start:g} s (the ground truth's stamps)")
    if bounds is None and decoded.get("posterior"):
        last = decoded["posterior"][-1]
        bounds, grid_shape = _grid_geometry(last), (int(last.height), int(last.width))

    hyper = None
    if decoded.get("hyperparameters"):
        hyper = hyperparameters_from_msg(decoded["hyperparameters"][-1])
    config = _merged_config(decoded.get("config", []), notes)
    pose_rows = [(owner, [p.pose.position.x, p.pose.position.y,
                          stamp_seconds(p.header.stamp) - mission_start])
                 for owner, p in zip(pose_owner, decoded.get("pose", []), strict=True)]
    parts = [[r for o, r in pose_rows if o == owner] for owner in dict.fromkeys(pose_owner)]
    joined = [r for part in parts for r in ([*part, [math.nan] * 3] if len(parts) > 1 else part)]
    poses = np.array(joined, dtype=float).reshape(-1, 3)
    waypoints = np.zeros((0, 3))
    if decoded.get("waypoints"):
        path = decoded["waypoints"][-1]
        waypoints = np.array([[p.pose.position.x, p.pose.position.y,
                               stamp_seconds(p.header.stamp)] for p in path.poses],
                             dtype=float).reshape(-1, 3)
    if len(frame_ids) > 1:
        notes.append(f"samples come in several frames {sorted(frame_ids)}; used as they are")
    return SurveyRecording(
        namespace=ns, topics=topics, samples=samples, noise_variance=noise_arr, truth=truth,
        truth_times=truth_times, bounds=bounds, grid_shape=grid_shape, hyperparameters=hyper,
        config=config, poses=poses, waypoints=waypoints,
        frame_id=next(iter(frame_ids)) if len(frame_ids) == 1 else "map", notes=notes)


def _merged_config(msgs: list[Any], notes: list[str]) -> dict[str, Any] | None:
    """One survey configuration from every node's ``survey/config`` message.

    field_sim's message (the one naming a scenario) gives scenario, planner and seed; other
    nodes' fill in what it leaves empty. The parameter documents are merged by node name, a
    node's later message replacing its earlier one.
    """
    if not msgs:
        return None
    params: dict[str, Any] | None = None
    for c in msgs:
        try:
            doc = yaml.safe_load(c.parameters_yaml) if c.parameters_yaml else None
        except yaml.YAMLError as exc:
            notes.append(f"survey/config's parameters_yaml does not parse ({exc}); ignored")
            continue
        if isinstance(doc, dict):
            params = {**(params or {}), **doc}
    survey = [c for c in msgs if c.scenario]
    main = survey[-1] if survey else msgs[-1]
    planner = main.planner or next((c.planner for c in reversed(msgs) if c.planner), "")
    seed = int(main.seed) if survey else next((int(c.seed) for c in reversed(msgs) if c.seed), 0)
    return {"scenario": main.scenario, "planner": planner, "seed": seed, "parameters": params}


def _grid_geometry(msg: Any) -> tuple[float, float, float, float]:
    res_y = float(msg.resolution_y) or float(msg.resolution)
    return (float(msg.origin_x), float(msg.origin_x) + int(msg.width) * float(msg.resolution),
            float(msg.origin_y), float(msg.origin_y) + int(msg.height) * res_y)


def _truth_cube(grids: list[Any], notes: list[str]
                ) -> tuple[np.ndarray | None, np.ndarray, tuple[float, float, float, float] | None,
                           tuple[int, int] | None]:
    if not grids:
        return None, np.zeros(0), None, None
    by_time: dict[float, Any] = {}
    for g in grids:
        by_time.setdefault(float(g.field_time), g)  # first copy of a re-delivered snapshot
    times = np.array(sorted(by_time), dtype=float)
    first = by_time[times[0]]
    geometry = (_grid_geometry(first), int(first.height), int(first.width))
    cube = np.empty((times.size, geometry[1], geometry[2]))
    for k, t in enumerate(times):
        g = by_time[t]
        if (_grid_geometry(g), int(g.height), int(g.width)) != geometry:
            raise DataError(f"the ground-truth snapshot at t = {t:g} s has another grid "
                            f"({g.width} x {g.height} from ({g.origin_x:g}, {g.origin_y:g})) "
                            f"than the first ({geometry[2]} x {geometry[1]})")
        values = np.asarray(g.mean, dtype=float)
        if values.size != geometry[1] * geometry[2]:
            raise DataError(f"the ground-truth snapshot at t = {t:g} s has {values.size} "
                            f"values for a {g.width} x {g.height} grid")
        cube[k] = values.reshape(geometry[1], geometry[2])
    if len(grids) > times.size:
        notes.append(f"dropped {len(grids) - times.size} repeated ground-truth snapshot(s)")
    return cube, times, geometry[0], (geometry[1], geometry[2])


def survey_hyperparameters(recording: SurveyRecording,
                           overrides: dict[str, Any] | None = None) -> tuple[GPHyperparameters,
                                                                             str]:
    """The survey's kernel: recorded ``gp/hyperparameters``, else ``survey/config``, + overrides.

    Args:
        recording: The recording.
        overrides: Field name -> value replacing the recorded ones (e.g. from the CLI).

    Returns:
        ``(hyperparameters, source)`` with ``source`` saying where they came from.

    Raises:
        DataError: Nothing recorded and no complete overrides, or invalid values.
    """
    from stipp_planner.gp.hyperparameters import GPHyperparameters

    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    if recording.hyperparameters is not None:
        base, source = recording.hyperparameters.to_dict(), "recorded gp/hyperparameters"
    elif recording.config_hyperparameters():
        base, source = recording.config_hyperparameters(), "survey/config parameters"
    else:
        base, source = {}, "command line"
    values = base | overrides
    if overrides and base:
        source += " with command-line overrides of " + ", ".join(sorted(overrides))
    missing = [k for k in ("spatial_lengthscale", "temporal_lengthscale") if k not in values]
    if missing:
        raise DataError("the bag records no GP hyperparameters (no gp/hyperparameters, no "
                        "kernel in survey/config); give at least --spatial-lengthscale and "
                        "--temporal-lengthscale")
    try:
        return GPHyperparameters(**values), source
    except (StippError, TypeError) as exc:
        raise DataError(f"invalid GP hyperparameters from the {source}: {exc}") from exc
