"""Planner configuration with the paper's defaults, loadable from YAML.

Booth & Carpin, Experimental setting (Sec. "Experimental setting"): the vehicle moves at most
100 map units every 5 time units, samples once every 5 time units, replans every 10 time units,
the mission lasts 100 time units, and planning within each replanning increment stops when the
predicted posterior variance reaches 0.15 (Sec. "Convergence criterion", eq. 11). The kernel is
a Matérn-3/2 in space times an RBF in time (eq. 4); the query grid is 25 x 25 x 50
("1/20 scale spatial resolution"). The optimal priors of Fig. 3 (l_s = 30, l_t = 20) are the
default length scales; the coverage baselines get 21 observations over 1,610 map units.

Use :func:`load_planner_config` to read a YAML file; unknown or mistyped keys raise
:class:`~stipp_planner.errors.ConfigError` naming the key, what was expected and what was given.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stipp_contract.resources import DEFAULT_MAX_MEMORY_MB, check_memory
from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.planning.leg_sensing import check_sensing, readings_per_interval

if TYPE_CHECKING:
    from stipp_planner.gp.hyperparameters import GPHyperparameters

__all__ = [
    "STOP_RULES",
    "PlannerConfig",
    "default_config_path",
    "load_planner_config",
    "planner_config_from_mapping",
]

#: Names of the optional stopping rules (the iteration and wall-time caps always apply).
STOP_RULES: tuple[str, ...] = ("variance_threshold", "ric")
_BACKENDS: tuple[str, ...] = ("exact", "love")
_TEMPORAL_KERNELS: tuple[str, ...] = ("rbf", "matern", "none")
_SPATIAL_KERNELS: tuple[str, ...] = ("matern", "rbf")
_STEER_MODES: tuple[str, ...] = ("rig", "rrt")  # iig_tree.STEER_MODES (no import cycle)


@dataclass(frozen=True)
class PlannerConfig:
    """All parameters of the IIG-ST planner, the baselines and the receding-horizon executor.

    Attributes:
        max_speed: Maximum vehicle speed [map units / time unit] (paper: 100 per 5 = 20).
        sampling_interval: Time between two samples; every tree edge spans exactly this
            [time units] (paper: 5).
        replanning_interval: Time executed between two planning calls [time units]
            (paper: 10, i.e. 2 waypoints per plan).
        t_max: Mission end time [time units] (paper: 100).
        max_distance: Distance budget of the whole survey [map units] (paper: none, ``inf``).
        planning_horizon: How far ahead in time the tree plans [time units].
        variance_threshold: Predicted mean posterior variance at which planning stops, as a
            fraction of the prior variance (the outputscale; paper: 0.15 with outputscale 1,
            eq. 11).
        ric_threshold: IIG's relative-information-contribution threshold (Jadidi et al. 2019,
            eq. 15) below which planning stops.
        ric_window: Number of recent RIC values averaged by the RIC rule (IIG reference: 30).
        stop_rules: Optional stopping rules in effect, a subset of :data:`STOP_RULES`.
        max_iterations: Cap on tree iterations (samples drawn) per planning call.
        max_wall_time: Cap on the wall time of one planning call [s].
        max_nodes: Cap on the nodes of one planning tree, root included.
        batch_size: Tree iterations whose extensions are evaluated in one batched model call
            (1: the one-iteration-at-a-time tree, node for node; larger batches grow trees
            faster, see :mod:`~stipp_planner.planning.iig_tree`).
        steer: How the tree steers: ``"rig"`` (every move cut at the step) or ``"rrt"``
            (PythonRobotics RRT: ``x_feas`` within ``expand_distance`` of the nearest node,
            near nodes connected to it exactly or not at all); see
            :data:`~stipp_planner.planning.iig_tree.STEER_MODES`.
        expand_distance: Longest move of ``Steer(nearest, x_samp)`` [map units] (PythonRobotics'
            ``expand_dis``); the step (``max_speed * sampling_interval``) caps it, ``inf`` for
            the step itself.
        near_radius: Radius of the near-neighbour search in space [map units] (RIG's ``r``).
        max_near: Cap on the number of near nodes extended per iteration (nearest first).
        min_child_separation: A parent gets no second child closer than this to an existing
            one [map units]; stops the tree from re-adding the same observation.
        pruning: Whether branch-and-bound pruning is on.
        bound_lattice: Points per axis of the spatial lattice on which the branch-and-bound
            single-observation bound is evaluated.
        path_length_fraction: Path selection keeps root-to-leaf paths longer than this
            fraction of the longest one (IIG reference: 0.4).
        path_similarity: Similarity ratio above which two paths compete in the vote
            (IIG reference: 0.6).
        spatial_lengthscale: Spatial length scale l_s [map units].
        temporal_lengthscale: Temporal length scale l_t [time units].
        outputscale: Prior signal variance.
        noise_variance: Observation noise variance sigma_n^2.
        spatial_kernel: ``"matern"`` or ``"rbf"``.
        spatial_nu: Matérn smoothness (paper: 3/2).
        temporal_kernel: ``"rbf"``, ``"matern"`` or ``"none"``.
        grid_nx: Query grid points along x.
        grid_ny: Query grid points along y.
        grid_nt: Query grid points along t (over ``[0, t_max]``).
        backend: Information backend, ``"exact"`` or ``"love"``.
        adaptive_iterations: Optimiser iterations per refit in ``IIG-ST-adaptive``.
        adaptive_min_samples: Samples needed before ``IIG-ST-adaptive`` refits.
        max_planning_samples: Most past observations one replanning uses, the newest
            (:mod:`~stipp_planner.planning.sample_window`); bounds the cost of a plan on long
            missions (the paper's surveys have 21).
        planning_window_epsilon: ``0`` plans with observations of every time; in ``(0, 1)``,
            leaves out those whose temporal correlation with the newest is below it.
        coverage_observations: Observation budget of the coverage baselines (paper: 21).
        coverage_path_length: Path-length budget of the coverage baselines [map units]
            (paper: 1,610).
        start: Start position ``(x, y)`` of the informed planners [map units]; ``None`` for
            the centre of the domain.
        max_memory_mb: Limit on :meth:`memory_estimate` [MiB]: a query grid or tree whose
            arrays would need more is refused when the configuration is made.
        sensing: What a tree edge counts (:mod:`~stipp_planner.planning.leg_sensing`):
            ``"nodes"`` (one reading per waypoint, the paper) or ``"along_legs"`` (every
            reading the sensor takes on the leg).
        sample_interval: With ``"along_legs"``: time between two readings [time units]
            (``sampling_interval`` a whole multiple of it); ``0``: unset.
        sample_spacing: With ``"along_legs"``: distance between two readings [map units];
            ``0``: unset. Exactly one of the two is set with ``"along_legs"``.
    """

    max_speed: float = 20.0
    sampling_interval: float = 5.0
    replanning_interval: float = 10.0
    t_max: float = 100.0
    max_distance: float = math.inf
    planning_horizon: float = 30.0
    variance_threshold: float = 0.15
    ric_threshold: float = 1e-3
    ric_window: int = 30
    stop_rules: tuple[str, ...] = ("variance_threshold",)
    max_iterations: int = 120
    max_wall_time: float = 2.0
    max_nodes: int = 100_000
    batch_size: int = 1
    steer: str = "rig"
    expand_distance: float = math.inf
    near_radius: float = 100.0
    max_near: int = 4
    min_child_separation: float = 5.0
    pruning: bool = True
    bound_lattice: int = 7
    path_length_fraction: float = 0.4
    path_similarity: float = 0.6
    spatial_lengthscale: float = 30.0
    temporal_lengthscale: float = 20.0
    outputscale: float = 1.0
    noise_variance: float = 0.01
    spatial_kernel: str = "matern"
    spatial_nu: float = 1.5
    temporal_kernel: str = "rbf"
    grid_nx: int = 25
    grid_ny: int = 25
    grid_nt: int = 50
    backend: str = "exact"
    adaptive_iterations: int = 30
    adaptive_min_samples: int = 5
    max_planning_samples: int = 2000
    planning_window_epsilon: float = 0.0
    coverage_observations: int = 21
    coverage_path_length: float = 1610.0
    start: tuple[float, float] | None = field(default=None)
    max_memory_mb: float = DEFAULT_MAX_MEMORY_MB
    sensing: str = "nodes"
    sample_interval: float = 0.0
    sample_spacing: float = 0.0

    def __post_init__(self) -> None:
        """Validate types, ranges and cross-field rules.

        Raises:
            ConfigError: If any field is mistyped or out of range.
        """
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _coerce(f.name, getattr(self, f.name), f.default))
        positive = (
            "max_speed", "sampling_interval", "replanning_interval", "t_max", "max_distance",
            "planning_horizon", "ric_window", "max_iterations", "max_wall_time", "near_radius",
            "max_near", "spatial_lengthscale", "temporal_lengthscale", "outputscale",
            "noise_variance", "spatial_nu", "grid_nx", "grid_ny", "grid_nt",
            "coverage_observations", "coverage_path_length", "bound_lattice",
            "max_planning_samples", "max_memory_mb", "max_nodes", "batch_size",
            "expand_distance",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("variance_threshold", "ric_threshold", "min_child_separation",
                     "adaptive_iterations", "adaptive_min_samples"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.planning_window_epsilon < 1.0:
            raise ConfigError("planning_window_epsilon must be in [0, 1) (0: no window), got "
                              f"{self.planning_window_epsilon!r}")
        for name in ("path_length_fraction", "path_similarity"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ConfigError(f"{name} must be in [0, 1), got {getattr(self, name)!r}")
        _check_choice("backend", self.backend, _BACKENDS)
        _check_choice("temporal_kernel", self.temporal_kernel, _TEMPORAL_KERNELS)
        _check_choice("spatial_kernel", self.spatial_kernel, _SPATIAL_KERNELS)
        _check_choice("steer", self.steer, _STEER_MODES)
        for rule in self.stop_rules:
            _check_choice("stop_rules entry", rule, STOP_RULES)
        ratio = self.replanning_interval / self.sampling_interval
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(
                "replanning_interval must be a positive multiple of sampling_interval, got "
                f"replanning_interval={self.replanning_interval} and "
                f"sampling_interval={self.sampling_interval}"
            )
        if self.planning_horizon < self.sampling_interval:
            raise ConfigError(
                f"planning_horizon ({self.planning_horizon}) must be >= sampling_interval "
                f"({self.sampling_interval}) so the tree can take one step"
            )
        if self.grid_nt < 2:
            raise ConfigError(f"grid_nt must be >= 2, got {self.grid_nt}")
        try:
            check_sensing(self.sensing, self.sample_interval, self.sample_spacing)
            if self.sample_interval > 0:
                readings_per_interval(self.sampling_interval, self.sample_interval)
        except InvalidInputError as exc:
            raise ConfigError(str(exc)) from exc
        check_memory(self.memory_estimate(), self.max_memory_mb,
                     f"planning on a {self.grid_nx} x {self.grid_ny} x {self.grid_nt} query grid "
                     f"with up to {self.max_iterations} tree iterations",
                     "grid_nx, grid_ny, grid_nt, max_iterations or max_near")

    def memory_estimate(self) -> float:
        r"""Bytes the planner's largest arrays take for this configuration [B].

        The information model keeps, per tree node and past observation, a row of spatial
        factors over the ``n_s = grid_nx grid_ny`` grid cells and a row of ``grid_nt`` time
        factors, plus a few variance arrays over the ``n_s grid_nt`` query points:
        ``8 (n_s rows + rows grid_nt + 4 n_s grid_nt)`` with ``rows = min(max_iterations
        max_near, max_nodes) + 1 + n_obs``, ``n_obs = min(t_max / sampling_interval + 1,
        2 max_planning_samples)``.
        """
        # Along the legs every reading is a past sample, and a hidden tree state with rows.
        r = self.readings_per_leg
        n_obs = min(self.t_max * r / self.sampling_interval + 1,
                    2.0 * self.max_planning_samples)
        tree = min(float(self.max_iterations) * self.max_near, float(self.max_nodes)) * r
        rows = tree + 1 + n_obs
        n_s = float(self.grid_nx) * float(self.grid_ny)
        return 8.0 * (n_s * rows + rows * self.grid_nt + 4.0 * n_s * self.grid_nt)

    @property
    def step_length(self) -> float:
        """Longest distance between two consecutive waypoints [map units] (paper: 100)."""
        return self.max_speed * self.sampling_interval

    @property
    def readings_per_leg(self) -> int:
        """Most readings a tree edge counts (1 with ``"nodes"``)."""
        if self.sensing != "along_legs":
            return 1
        if self.sample_interval > 0:
            return readings_per_interval(self.sampling_interval, self.sample_interval)
        return max(1, math.ceil(self.step_length / self.sample_spacing - 1e-9))

    @property
    def steps_per_replan(self) -> int:
        """Waypoints executed between two planning calls (paper: 2)."""
        return int(round(self.replanning_interval / self.sampling_interval))

    def replace(self, **changes: Any) -> PlannerConfig:
        """Return a copy with ``changes`` applied (validated like the constructor).

        Raises:
            ConfigError: If a key is unknown or a value invalid.
        """
        _check_keys(changes)
        return dataclasses.replace(self, **changes)

    def hyperparameters(self) -> GPHyperparameters:
        """The GP hyperparameters these settings describe (planning kernel of IIG-ST)."""
        from stipp_planner.gp.hyperparameters import GPHyperparameters

        return GPHyperparameters(
            spatial_lengthscale=self.spatial_lengthscale,
            temporal_lengthscale=self.temporal_lengthscale,
            outputscale=self.outputscale,
            noise_variance=self.noise_variance,
            spatial_kernel=self.spatial_kernel,
            spatial_nu=self.spatial_nu,
            temporal_kernel=self.temporal_kernel,
        )

    def to_mapping(self) -> dict[str, Any]:
        """Plain-type dictionary of every field (YAML-serialisable; tuples become lists)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ConfigError(f"{name} must be one of {list(choices)}, got {value!r}")


def _coerce(name: str, value: Any, default: Any) -> Any:
    """Check ``value`` against the type of the field's default and normalise it."""
    if name == "start":
        if value is None:
            return None
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(_is_number(v) for v in value)):
            raise ConfigError(f"start must be null or a pair of numbers [x, y], got {value!r}")
        return (float(value[0]), float(value[1]))
    if name == "stop_rules":
        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"stop_rules must be a list of rule names, got {value!r}")
        if not all(isinstance(v, str) for v in value):
            raise ConfigError(f"stop_rules entries must be strings, got {value!r}")
        return tuple(value)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be a boolean, got {value!r} ({type(value).__name__})")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not (
            isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        ):
            raise ConfigError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
        return int(value)
    if isinstance(default, float):
        if isinstance(value, str) and value.strip().lower() in ("inf", ".inf", "infinity"):
            return math.inf
        if not _is_number(value):
            raise ConfigError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
        value = float(value)
        if math.isnan(value):
            raise ConfigError(f"{name} must not be NaN")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r} ({type(value).__name__})")
        return value
    raise ConfigError(f"{name}: unsupported value {value!r}")  # pragma: no cover


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_keys(mapping: Mapping[str, Any]) -> None:
    known = [f.name for f in dataclasses.fields(PlannerConfig)]
    for key in mapping:
        if not isinstance(key, str) or key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"unknown planner config key {key!r}{hint}")


def planner_config_from_mapping(mapping: Mapping[str, Any]) -> PlannerConfig:
    """Build a :class:`PlannerConfig` from a mapping of field names to values.

    Missing keys keep their paper defaults.

    Args:
        mapping: Field name to value; a single top-level key ``planner`` is unwrapped.

    Returns:
        The validated configuration.

    Raises:
        ConfigError: If the mapping is not a mapping, a key is unknown or a value invalid.
    """
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"planner config must be a mapping, got {type(mapping).__name__}")
    if set(mapping) == {"planner"}:
        mapping = mapping["planner"]
        if not isinstance(mapping, Mapping):
            raise ConfigError(
                f"planner config 'planner' must be a mapping, got {type(mapping).__name__}"
            )
    _check_keys(mapping)
    return PlannerConfig(**dict(mapping))


def load_planner_config(path: str | Path | None = None) -> PlannerConfig:
    """Load a YAML planner configuration.

    Args:
        path: YAML file; ``None`` reads the packaged ``config/planner_defaults.yaml``.

    Returns:
        The validated configuration.

    Raises:
        ConfigError: If the file is missing, is not valid YAML, or holds invalid settings.
    """
    import yaml

    path = default_config_path() if path is None else Path(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read planner config {str(path)!r}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"planner config {str(path)!r} is not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    try:
        return planner_config_from_mapping(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def default_config_path() -> Path:
    """Path of the packaged ``planner_defaults.yaml``.

    Looks in the source tree (``src/stipp_planner/config``) and then in the installed share
    directory (``share/stipp_planner/config``) next to the Python prefix.

    Raises:
        ConfigError: If neither location holds the file.
    """
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / "config" / "planner_defaults.yaml"]
    for parent in here.parents:
        candidates.append(parent / "share" / "stipp_planner" / "config" / "planner_defaults.yaml")
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(
        "planner_defaults.yaml not found; looked in "
        + ", ".join(str(c) for c in candidates[:2])
    )
