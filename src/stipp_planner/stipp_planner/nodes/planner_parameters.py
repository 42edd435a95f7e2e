"""The planner node's parameter rules: the PlannerConfig fields it exposes, checked together.

Booth & Carpin, Sec. "Informative Planning" and "Experiments": the planner's settings (speed,
sampling and replanning intervals, horizon, stopping rules, tree caps, GP hyperparameters,
query grid) are :class:`~stipp_planner.planning.config.PlannerConfig` fields; the node declares
its own (:data:`NODE_PARAMS`: ``planner``, ``bounds``, ``fleet``, ...), then each of
:data:`CONFIG_PARAMS` as a ROS parameter of the same name, with this description and range,
and checks a set of values with :func:`check_node_parameters` (its on-set callback, so rclpy
rejects a bad value with the reason). The gates' and the schedule's settings follow from the
parameters by :func:`sample_gate_settings`, :func:`pose_gate_settings` and
:func:`schedule_settings`, at start and after every change.

Pure (no rclpy).
"""

from __future__ import annotations

import math
from typing import Any

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.nodes.common import fleet_namespaces
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.fleet_rules import COORDINATIONS
from stipp_planner.planning.planners import INFORMED_PLANNERS

__all__ = ["CONFIG_PARAMS", "NODE_PARAMS", "check_node_parameters", "config_summary",
           "planner_config_from_parameters", "pose_gate_settings", "pose_tolerance",
           "sample_gate_settings", "schedule_settings", "survey_t_max"]

#: The node's own parameters, in declaration order (before :data:`CONFIG_PARAMS`) ->
#: (default, description, low, high, read_only). Those of the GPS frame and the Nav2 output
#: are declared by :class:`~stipp_planner.nodes.geo_frame.GeoFrame` and
#: :func:`~stipp_planner.nodes.nav2_goal_sender.declare_goal_parameters`.
NODE_PARAMS: dict[str, tuple[Any, str, float | None, float | None, bool]] = {
    "planner": ("IIG-ST", "planner: IIG-ST | IIG | IIG-ST-adaptive | IIG-adaptive", None, None,
                False),
    "seed": (0, "seed; replanning k uses np.random.default_rng([seed, k])", 0, 2**62, False),
    "frame_id": ("map", "map frame of samples, poses and the plan", None, None, False),
    "bounds": ([0.0, 500.0, 0.0, 500.0], "survey domain [xmin, xmax, ymin, ymax] [map units]",
               None, None, False),
    "mission_start": (-1.0, "ROS time of survey time 0 [s]; negative: 0 under use_sim_time, "
                      "else the stamp of the first pose received (wall-clock robots); "
                      "changeable at run time", -1.0, 1e12, False),
    "stamp_tolerance": (1.0, "slack on the admissible sample stamps [mission_start, now] [s]",
                        0.0, 1e9, False),
    "sample_wait_timeout": (5.0, "wall time to wait for the sample at t_k before planning "
                            "without it [s]", 0.0, 1e6, False),
    "stale_timeout": (20.0, "wall time since the last accepted sample after which the last "
                      "plan is held (planning does not restart it; default two replanning "
                      "intervals) [s]", 0.1, 1e9, False),
    "land_mask": ("", "land cells the plan may not enter: '' (none) | 'ocean' | "
                  "'netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]' (a user's raster)",
                  None, None, True),
    "pose_jump_tolerance": (50.0, "a pose farther than max_speed * dt + this from the last one "
                            "is rejected as a jump; 3 consistent jumped poses in a row are "
                            "accepted (re-localisation) [map units]", 0.0, 1e12, False),
    "tree_z_scale": (1.0, "z of tree markers per s of node time [map units / s]", 0.0, 1e9,
                     False),
    "max_abs_value": (1e6, "samples with |value| above this are rejected as implausible "
                      "(DBL_MAX, fill sentinels) [field units]", 1e-12, 1e30, True),
    "max_abs_coordinate": (1e9, "samples with |x| or |y| above this are rejected as "
                           "implausible [map units]", 1e-9, 1e15, True),
    "clearance": (0.0, "distance plan legs keep from land and obstacles [map units]; field_sim "
                  "checks legs with the same function (stipp_contract.segments)", 0.0, 1e12,
                  True),
    "use_map": (True, "plan around the latched nav_msgs/OccupancyGrid on 'map' when one is "
                "published (a land_mask, if set, takes precedence)", None, None, False),
    "map_occupied_threshold": (65, "map cells with a value above this are blocked [0..100]",
                               0, 100, False),
    "map_unknown_is_free": (False, "treat unknown map cells (-1) and points off the map as "
                            "free (default: blocked)", None, None, False),
    "fleet": ("", "the fleet's vehicle namespaces in replanning order, this node's among them, "
              "e.g. '/robot_0 /robot_1'; '': a single vehicle", None, None, True),
    "fleet_coordination": ("sequential", "fleet: sequential (plans exchanged on fleet/plan, "
                           "pending observations, separation) | independent", None, None,
                           True),
    "fleet_turn_timeout": (30.0, "fleet: wall time to wait for each earlier vehicle's plan of "
                           "t_k before skipping it [s]", 0.0, 1e6, False),
    "fleet_min_separation": (-1.0, "fleet: distance kept from the others' planned positions "
                             "at the same time [map units]; negative: 5% of the shorter side "
                             "of bounds", -1.0, 1e12, False),
    "open_ended": (False, "continuous operation: replan until stopped (t_max ignored); the "
                   "query grid slides with time over [t_k - query_window, t_k + "
                   "planning_horizon]", None, None, False),
    "query_window": (30.0, "open_ended: past time the query grid covers before t_k [s]", 0.0,
                     1e12, False),
}

#: PlannerConfig fields the node exposes as parameters -> (description, low, high).
CONFIG_PARAMS: dict[str, tuple[str, float | None, float | None]] = {
    "max_speed": ("vehicle speed limit [map units / s] (paper: 100 per 5 s = 20)", 1e-9, 1e12),
    "sampling_interval": ("time between samples; every tree edge spans it [s] (paper: 5)",
                          1e-6, 1e9),
    "replanning_interval": ("time between replanning instants t_k, a multiple of "
                            "sampling_interval [s] (paper: 10)", 1e-6, 1e9),
    "t_max": ("mission end, survey time [s] (paper: 100)", 1e-6, 1e12),
    "max_distance": ("distance budget of the whole survey [map units]; .inf for none",
                     1e-9, math.inf),
    "planning_horizon": ("how far ahead one plan looks [s]", 1e-6, 1e12),
    "variance_threshold": ("stop growing when the predicted mean posterior variance reaches "
                           "this fraction of the prior variance (outputscale), in (0, 1] "
                           "(paper: 0.15, eq. 11)", 0.0, 1.0),
    "ric_threshold": ("IIG relative-information-contribution threshold [-]", 0.0, 1e9),
    "ric_window": ("RIC values averaged [-]", 1, 1_000_000),
    "stop_rules": ("optional stopping rules, a subset of [variance_threshold, ric]", None, None),
    "max_iterations": ("cap on tree iterations per plan (lockstep surveys are capped by it)",
                       1, 100_000_000),
    "max_wall_time": ("cap on the wall time of one planning call [s]", 1e-6, 1e9),
    "max_nodes": ("cap on tree nodes per plan, root included [-]", 1, 100_000_000),
    "batch_size": ("tree iterations per batched information-model call (1: one at a time, "
                   "node for node) [-]", 1, 100_000),
    "steer": ("tree steering: rig (every move cut at the step) | rrt (PythonRobotics RRT: "
              "x_feas within expand_distance, near nodes connect to it exactly)", None, None),
    "expand_distance": ("longest Steer(nearest, sample) move [map units], capped by the step; "
                        ".inf for the step", 1e-9, math.inf),
    "near_radius": ("near-neighbour radius of the tree [map units]", 1e-9, 1e12),
    "max_near": ("near nodes extended per iteration [-]", 1, 1_000_000),
    "min_child_separation": ("smallest distance between two children of a node [map units]",
                             0.0, 1e12),
    "pruning": ("branch-and-bound pruning on/off", None, None),
    "bound_lattice": ("lattice points per axis of the pruning bound [-]", 1, 10_000),
    "path_length_fraction": ("path selection keeps paths longer than this fraction of the "
                             "longest, in [0, 1)", 0.0, 1.0),
    "path_similarity": ("similarity ratio above which two paths compete, in [0, 1)", 0.0, 1.0),
    "spatial_lengthscale": ("GP spatial length scale l_s [map units] (paper: 30)", 1e-9, 1e12),
    "temporal_lengthscale": ("GP temporal length scale l_t [s] (paper: 20)", 1e-9, 1e12),
    "outputscale": ("GP prior variance sigma^2 [field units^2]", 1e-12, 1e12),
    "noise_variance": ("GP observation noise variance sigma_n^2 [field units^2]", 1e-12, 1e12),
    "spatial_kernel": ("spatial kernel: matern | rbf", None, None),
    "spatial_nu": ("Matern smoothness of the spatial kernel: 0.5 | 1.5 | 2.5", 0.5, 2.5),
    "temporal_kernel": ("temporal kernel: rbf | matern | none", None, None),
    "grid_nx": ("query grid points along x [-] (paper: 25)", 1, 10_000),
    "grid_ny": ("query grid points along y [-] (paper: 25)", 1, 10_000),
    "grid_nt": ("query grid points along t over [0, t_max] [-] (paper: 50)", 2, 100_000),
    "backend": ("information backend: exact | love", None, None),
    "adaptive_iterations": ("optimiser iterations per refit (IIG-ST-adaptive) [-]", 0, 100_000),
    "adaptive_min_samples": ("samples needed before IIG-ST-adaptive refits [-]", 0, 100_000_000),
    "max_planning_samples": ("most past observations one replanning uses, the newest: bounds "
                             "a plan's cost and the node's memory on long missions [-]",
                             1, 100_000_000),
    "planning_window_epsilon": ("0: plan with observations of every time; in (0, 1): leave out "
                                "those whose temporal correlation with the newest is below it "
                                "[-]", 0.0, 0.999999),
    "max_memory_mb": ("refuse a query grid / tree whose arrays would need more than this "
                      "[MiB]", 1.0, 1e9),
    "sensing": ("what a tree edge counts: nodes (one reading per waypoint, the paper) | "
                "along_legs (every reading the sensor takes on the leg)", None, None),
    "sample_interval": ("along_legs: time between two sensor readings, sampling_interval a "
                        "whole multiple of it [s]; 0: unset", 0.0, 1e9),
    "sample_spacing": ("along_legs: distance between two sensor readings [map units]; "
                       "0: unset", 0.0, 1e12),
}


def planner_config_from_parameters(values: dict[str, Any]) -> PlannerConfig:
    """Build the :class:`PlannerConfig` that a set of node parameter values describes.

    Args:
        values: Parameter name -> value (at least every key of ``CONFIG_PARAMS``).

    Returns:
        The validated configuration.

    Raises:
        ConfigError: If a value or a cross-parameter rule is invalid.
    """
    fields = {k: values[k] for k in CONFIG_PARAMS}
    fields["stop_rules"] = tuple(fields["stop_rules"])
    return PlannerConfig(**fields)


def check_node_parameters(values: dict[str, Any]) -> PlannerConfig:
    """Validate the planner node's parameters together.

    Args:
        values: Parameter name -> value.

    Returns:
        The planner configuration they describe.

    Raises:
        ConfigError: On the first invalid value, with a message naming it.
    """
    if values["planner"] not in INFORMED_PLANNERS:
        raise ConfigError(
            f"planner must be one of {list(INFORMED_PLANNERS)}, got {values['planner']!r}"
        )
    if not 0.0 < values["variance_threshold"] <= 1.0:
        raise ConfigError(
            f"variance_threshold must be in (0, 1], got {values['variance_threshold']!r}"
        )
    b = list(values["bounds"])
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[0] >= b[1] or b[2] >= b[3]:
        raise ConfigError(f"bounds must be [xmin, xmax, ymin, ymax] with min < max, got {b}")
    if values["fleet_coordination"] not in COORDINATIONS:
        raise ConfigError(f"fleet_coordination must be one of {list(COORDINATIONS)}, got "
                          f"{values['fleet_coordination']!r}")
    fleet_namespaces(values["fleet"])
    config = planner_config_from_parameters(values)
    try:
        config.hyperparameters()
    except InvalidInputError as exc:
        raise ConfigError(str(exc)) from exc
    return config


def config_summary(planner: str, config: PlannerConfig, open_ended: bool) -> str:
    """The one-line account of a configuration the node logs at start and after changes."""
    c = config
    end = "open-ended" if open_ended else f"t_max {c.t_max:g} s"
    return (f"{planner} ({end}, replanning every "
            f"{c.replanning_interval:g} s, sampling every {c.sampling_interval:g} s, "
            f"speed {c.max_speed:g}, grid {c.grid_nx}x{c.grid_ny}x{c.grid_nt}, "
            f"max_iterations {c.max_iterations})")


def survey_t_max(values: dict[str, Any], config: PlannerConfig) -> float:
    """The mission end [s]: ``t_max``, or ``inf`` when ``open_ended``."""
    return math.inf if values["open_ended"] else config.t_max


def pose_tolerance(values: dict[str, Any], config: PlannerConfig) -> float:
    """How far after the clock a pose may be stamped [s] (plus a /clock lag on sim time)."""
    lag = 2.0 * config.replanning_interval if values["use_sim_time"] else 0.0
    return values["stamp_tolerance"] + lag


def sample_gate_settings(values: dict[str, Any]) -> dict[str, Any]:
    """The sample gate's settings from the parameters (``SampleGate`` fields)."""
    b = values["bounds"]
    return {"bounds": (b[0], b[1], b[2], b[3]), "frame_id": values["frame_id"],
            "stamp_tolerance": values["stamp_tolerance"]}


def pose_gate_settings(values: dict[str, Any], config: PlannerConfig) -> dict[str, Any]:
    """The pose gate's settings from the parameters (``PoseGate`` fields but ``is_valid``)."""
    b = values["bounds"]
    return {"bounds": (b[0], b[1], b[2], b[3]), "frame_id": values["frame_id"],
            "max_speed": config.max_speed, "jump_tolerance": values["pose_jump_tolerance"],
            "stamp_tolerance": pose_tolerance(values, config)}


def schedule_settings(values: dict[str, Any], config: PlannerConfig) -> dict[str, Any]:
    """The replanning schedule's settings from the parameters (``ReplanScheduler`` fields)."""
    return {"interval": config.replanning_interval, "t_max": survey_t_max(values, config),
            "sample_wait_timeout": values["sample_wait_timeout"],
            "stale_timeout": values["stale_timeout"]}
