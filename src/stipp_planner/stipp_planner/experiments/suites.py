"""Named experiment suites: the settings of Booth & Carpin's Table 1 and Figures 2-4.

Sec. IV-A ("Experimental setting"), IV-B ("Consequences of the temporal prior") and IV-C
("Ocean particulate mapping scenario"):

* **advection** (Table 1 left, Figure 3): the two-parcel advection-diffusion field on a
  500 x 500 map-unit domain for ``t_max`` = 100 time units; the vehicle moves at most 100 map
  units every 5 time units, samples every 5, replans every 10. Fixed priors
  ``l_s in {30, 100}`` [map units] x ``l_t in {20, 100}`` [time units] (Table 1), plus
  ``l_t = 200`` for Figure 3's worst-case column. Coverage baseline: a circle.
* **ocean** (Table 1 right, Figure 4): a weekly sea-surface raster over a region of about
  1480 x 1050 km (:func:`stipp_field_sim.ocean.default_ocean_field`; the paper used MODIS
  reflectance, we use the OSTIA SST that ships with ``iris-sample-data``). Map units are **km**
  and time units **days**; the Wave Glider covers 330 km per week, samples once a week and
  replans every two weeks, for 182 days (half the year of rasters: 27 observations, 13
  replannings). Priors ``l_s in {5, 40, 100}`` km with ``l_t = 100`` days: the paper's
  numbers read literally in km. Coverage baseline: a lemniscate.

Every setting runs the informed planners (``IIG-ST``, ``IIG``, ``IIG-ST-adaptive``) for
``episodes`` episodes that differ by the planner's seed and the sensor noise (episode ``i``
uses the same seeds for every planner and setting, so comparisons are paired), and the
coverage pattern once with the median observation count and path length of the informed
planners of that setting. Before the episodes, the hyperparameters are fitted by marginal
likelihood (Adam) on the samples of the coverage pattern with the paper's default budget, and
reported; the priors stay fixed as in the paper.

``quick`` is the same pipeline on a reduced grid (10 x 10 x 10), shorter missions, one setting
per scenario and 2 episodes: a smoke run of everything in well under two minutes.

Protocols (:data:`PROTOCOLS`). The ``table1`` suites run the ``paper`` protocol by default: the
choices of :data:`PAPER_CHOICES`, each with the paper line or measured fact behind it, written
into ``suite.json`` (the suite's fingerprint). ``legacy`` is the protocol of the runs kept in
``docs/results_table1/`` before it (outputscale 1, RIG steer at the full step, 50 / 40
iterations, coverage at the informed median, informed planners 1/4 step off land).
``table1-quick`` is the ``paper`` Table 1 with 3 episodes per setting and planner.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from stipp_planner.errors import ConfigError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import INFORMED_PLANNERS

__all__ = [
    "COVERAGE_MATCHED",
    "COVERAGE_PLANNER",
    "INFORMED",
    "PAPER_CHOICES",
    "PROTOCOLS",
    "SCENARIOS",
    "SUITE_NAMES",
    "Scenario",
    "Setting",
    "Suite",
    "advection_scenario",
    "get_suite",
    "ocean_scenario",
]

#: Informed planners of the suites, in the order of the paper's table plus the adaptive row (a
#: suite may run any of :data:`~stipp_planner.planning.planners.INFORMED_PLANNERS`, e.g.
#: ``experiments run --planners``).
INFORMED: tuple[str, ...] = ("IIG-ST", "IIG", "IIG-ST-adaptive")
#: Label of the coverage baseline in tables and figures (the pattern is per scenario). Under
#: the ``paper`` protocol it runs the scenario's stated budget (advection: the paper's 21
#: observations over 1,610 map units); under ``legacy`` the informed planners' median.
COVERAGE_PLANNER = "coverage"
#: The second coverage row of the ``paper`` protocol: the informed planners' median budget.
COVERAGE_MATCHED = "coverage-matched"
#: Scenario names (field generators).
SCENARIOS: tuple[str, ...] = ("advection", "ocean")
#: Suite names accepted by :func:`get_suite`.
SUITE_NAMES: tuple[str, ...] = ("table1-advection", "table1-ocean", "table1", "table1-quick",
                                "quick")
#: Protocols of the suites, the default first (see the module docstring).
PROTOCOLS: tuple[str, ...] = ("paper", "legacy")

#: Prior variance of the ``paper`` protocol: ln 2, GPyTorch's ``ScaleKernel`` outputscale
#: before training (softplus(0)); the paper's planners ran on GPyTorch.
PAPER_OUTPUTSCALE = math.log(2.0)
#: Tree of the ``paper`` protocol, calibrated once at (l_s, l_t) = (30, 20) to the paper's
#: stated observables only (mean path 1,236 map units with 21.0 observations; V t_max 0.686),
#: then held fixed (docs/results_table1/paper-protocol/calibration.md). ``Steer`` move as a
#: fraction of the vehicle's step (advection: 100 map units; ocean: the Wave Glider's 330 km a
#: week): the chosen branches' legs saturate at it, so the mean path is about 20 times it. The
#: near radius equals it, as PythonRobotics' RRT* caps its near radius at ``expand_dis``.
PAPER_EXPAND_FRACTION = 0.62
#: The tree budget (iterations per planning call): the stated observables do not depend on it
#: (calibration.md), so it is the largest that keeps Table 1 near 30 min on two cores; the
#: tree-budget study (``experiments tree-budget``) measures what it changes. Batches of 16
#: iterations per model call for throughput (iig_tree.py).
PAPER_ITERATIONS = 200
PAPER_BATCH_SIZE = 16
#: Wall-time cap per call of the ``paper`` protocol [s]: a safety net that must not bind.
PAPER_WALL = 60.0
#: Planning horizon of the ``paper`` protocol's advection scenario [time units], which the
#: paper does not state: frozen from the V calibration (``experiments calibrate-planner``,
#: docs/results_table1/planner-calibration: the best of 60 candidates, worst relative error
#: of the 16 V values 11.6 % against 15.7 % at the earlier 30; start and votes unchanged).
PAPER_ADVECTION_HORIZON = 50.0

#: What the ``paper`` protocol chooses and why (written into ``suite.json``).
PAPER_CHOICES: dict[str, str] = {
    "outputscale = ln 2 = 0.6931": (
        "reading of the paper's V values: GPyTorch ScaleKernel's untrained outputscale "
        "(softplus(0)); the coverage circle at 1,610 units, 21 samples, (30, 20), noise 0.01 "
        "gives V t_max / t_all 0.670 / 0.657 against the paper's 0.671 / 0.658 (issue 13, "
        "fact 1); 1.0 under the legacy protocol"),
    "steer = rrt": (
        "Sec. IV-A: 'single-threaded Python implementations for RRT sampling from "
        "[PythonRobotics]': x_feas = the sample when within the expand distance of the nearest "
        "node, else the point at that distance; near nodes connect to x_feas exactly or not at "
        "all (RRTStar.choose_parent)"),
    f"expand_distance = near_radius = {PAPER_EXPAND_FRACTION:g} step": (
        "the paper's planner parameters are only in its video; calibrated at (30, 20) to the "
        "stated observables: mean path 1,236 (SD 36) map units with 21.0 observations "
        "(Sec. IV-A), V t_max 0.686 (Table 1); near radius = expand distance as in "
        "PythonRobotics' RRT* (find_near_nodes caps r at expand_dis)"),
    f"max_iterations = {PAPER_ITERATIONS}, batch_size = {PAPER_BATCH_SIZE}": (
        "the paper stops a plan at predicted V = 0.15, never reached with 21 samples, so its "
        "trees ended on a cap it does not state; the stated observables do not move with it, "
        "so the largest budget that keeps Table 1 near 30 min on 2 cores; batches of 16 for "
        "throughput (iig_tree.py)"),
    f"max_wall_time = {PAPER_WALL:g} s": (
        "a safety net only: the iteration budget ends the plans (stop_reasons in episodes.csv "
        "say which rule did), so results do not depend on the machine's load"),
    "coverage = stated budget, plus coverage-matched = informed median": (
        "Sec. IV-A: 'The coverage baseline is given a proportional budget (21 observations, "
        "1610 map units traveled)'; the ocean has no stated budget and keeps the scenario's "
        "(27 observations, 0.8 x 26 weeks of Wave Glider travel)"),
    "land check = the shared segment check, no informed-only buffer": (
        "the lemniscate has no buffer either; planner and vehicle call the one "
        "stipp_field_sim segment check (field_region), at the raster's quarter cell"),
}

#: Tree iterations per planning call (advection, 10 calls per survey; ocean, 13 calls), the
#: always-on wall-time cap per call [s] (a safety net: the iteration cap should bind, so that
#: results do not depend on the machine's load) and Adam steps per refit of IIG-ST-adaptive.
#: Chosen so that the full ``table1`` suite (540 informed surveys) fits in 30 minutes on two
#: cores; the paper's variance threshold (0.15) is never reached before these caps.
_ITERATIONS = 50
_OCEAN_ITERATIONS = 40
_WALL = 1.0
_ADAPTIVE_ITERATIONS = 10


@dataclass(frozen=True)
class Setting:
    """One fixed prior: a pair of length scales for planning and for every final map.

    Attributes:
        spatial_lengthscale: l_s [map units: map units (advection) or km (ocean)].
        temporal_lengthscale: l_t [time units: time units (advection) or days (ocean)].
        in_table: Whether the setting is a Table 1 row (False: Figure 3 only, l_t = 200).
    """

    spatial_lengthscale: float
    temporal_lengthscale: float
    in_table: bool = True

    @property
    def key(self) -> str:
        """Stable identifier, e.g. ``"ls30-lt20"``."""
        return f"ls{self.spatial_lengthscale:g}-lt{self.temporal_lengthscale:g}"


@dataclass(frozen=True)
class Scenario:
    """A field, the vehicle and planner parameters on it, and its settings.

    Attributes:
        name: ``"advection"`` or ``"ocean"``.
        config: Planner, vehicle and grid parameters (length scales are set per setting).
        coverage: Coverage pattern of the baseline (``"circle"`` or ``"lemniscate"``).
        settings: The fixed priors.
        length_unit: Unit of the map coordinates and ``l_s``.
        time_unit: Unit of time and ``l_t``.
        source: A user's raster (:class:`~stipp_field_sim.worlds.RasterSource`,
            from a suite file) instead of the named built-in field; None for the built-ins.
        coverage_rows: ``("matched",)``: one coverage row, :data:`COVERAGE_PLANNER`, at the
            informed median; ``("stated", "matched")``: :data:`COVERAGE_PLANNER` at the
            config's coverage budget and :data:`COVERAGE_MATCHED` at the median.
        land_check: ``"buffer"``: informed planners keep 1/4 step off land
            (:class:`~stipp_planner.experiments.runner.SafeWater`); ``"segment"``: planner and
            vehicle apply the one shared segment check, no buffer.
        world: The advection world's settings
            (:class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`, e.g. the
            calibrated world of ``experiments calibrate-world``); ``None``: the paper's
            defaults.
        world_seeds: Seeds of the advection worlds (issue 30): episode ``i`` runs on world
            ``world_seeds[i % len(world_seeds)]``, every planner of episode ``i`` on the same
            one, and the coverage pattern once per world; empty: the one unseeded world.
    """

    name: str
    config: PlannerConfig
    coverage: str
    settings: tuple[Setting, ...]
    length_unit: str
    time_unit: str
    source: Any = None
    coverage_rows: tuple[str, ...] = ("matched",)
    land_check: str = "buffer"
    world: Any = None
    world_seeds: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        """Validate the coverage rows, the land check and the world seeds.

        Raises:
            ConfigError: On an unknown value, world settings or seeds outside the advection
                scenario, or a negative or repeated world seed.
        """
        if (self.world is not None or self.world_seeds) and self.name != "advection":
            raise ConfigError(f"world settings and world seeds are for the advection scenario, "
                              f"not {self.name!r}")
        seeds = self.world_seeds
        if (not isinstance(seeds, tuple) or len(set(seeds)) != len(seeds) or any(
                isinstance(w, bool) or not isinstance(w, int) or w < 0 for w in seeds)):
            raise ConfigError(f"world_seeds must be a tuple of distinct non-negative integers, "
                              f"got {seeds!r}")
        if self.coverage_rows not in (("matched",), ("stated", "matched")):
            raise ConfigError(f"coverage_rows must be ('matched',) or ('stated', 'matched'), "
                              f"got {self.coverage_rows!r}")
        if self.land_check not in ("buffer", "segment"):
            raise ConfigError(f"land_check must be 'buffer' or 'segment', got "
                              f"{self.land_check!r}")

    @property
    def coverage_planners(self) -> dict[str, str]:
        """Coverage row label -> budget (``"stated"``: the config's; ``"matched"``: median)."""
        if self.coverage_rows == ("matched",):
            return {COVERAGE_PLANNER: "matched"}
        return {COVERAGE_PLANNER: "stated", COVERAGE_MATCHED: "matched"}

    def episode_world_seed(self, episode: int) -> int | None:
        """The world seed of informed episode ``episode`` (``None``: the unseeded world)."""
        if not self.world_seeds:
            return None
        return self.world_seeds[episode % len(self.world_seeds)]

    def config_for(self, setting: Setting) -> PlannerConfig:
        """The scenario's config with the setting's length scales."""
        return self.config.replace(
            spatial_lengthscale=setting.spatial_lengthscale,
            temporal_lengthscale=setting.temporal_lengthscale,
        )

    def setting(self, key: str) -> Setting:
        """The setting with :attr:`Setting.key` ``key``.

        Raises:
            ConfigError: If no setting has that key.
        """
        for s in self.settings:
            if s.key == key:
                return s
        raise ConfigError(
            f"scenario {self.name!r} has no setting {key!r}; known: "
            f"{[s.key for s in self.settings]}"
        )


@dataclass(frozen=True)
class Suite:
    """A named set of scenarios, planners and episodes.

    Attributes:
        name: Suite name.
        scenarios: The scenarios.
        planners: Informed planners run per setting (the coverage baseline is always added).
        episodes: Episodes per setting and informed planner.
        seed: Base seed; episode ``i`` draws from ``SeedSequence(seed, spawn_key=(i,))``.
        fit_iterations: Adam iterations of the offline hyperparameter fit.
        fit_dense_points: Size of the dense random design of the reference fit.
        protocol: One of :data:`PROTOCOLS` (its choices are in the scenarios' configs).
    """

    name: str
    scenarios: tuple[Scenario, ...]
    planners: tuple[str, ...] = INFORMED
    episodes: int = 20
    seed: int = 2024
    fit_iterations: int = 200
    fit_dense_points: int = 500
    protocol: str = "legacy"

    def __post_init__(self) -> None:
        """Validate.

        Raises:
            ConfigError: On no scenarios, an unknown planner or a non-positive episode count.
        """
        if not self.scenarios:
            raise ConfigError(f"suite {self.name!r} has no scenarios")
        unknown = [p for p in self.planners if p not in INFORMED_PLANNERS]
        if unknown or not self.planners:
            raise ConfigError(
                f"suite planners must be a non-empty subset of {list(INFORMED_PLANNERS)}, got "
                f"{list(self.planners)}"
            )
        if isinstance(self.episodes, bool) or not isinstance(self.episodes, int) or (
                self.episodes < 1):
            raise ConfigError(f"episodes must be a positive integer, got {self.episodes!r}")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol must be one of {list(PROTOCOLS)}, got "
                              f"{self.protocol!r}")

    def with_episodes(self, episodes: int) -> Suite:
        """Copy with another episode count (validated)."""
        return dataclasses.replace(self, episodes=episodes)

    def with_max_wall_time(self, seconds: float) -> Suite:
        """Copy whose planning calls have another wall-time cap [s] (every scenario).

        The suites' 1 s cap is a safety net that should not bind; on a loaded or slow machine it
        can, and then results depend on the load. A larger cap leaves only the iteration caps,
        so the run reproduces on any machine (slower where the cap used to cut a plan short).
        It is part of :meth:`fingerprint`: a run directory holds results of one cap only.

        Raises:
            ConfigError: If ``seconds`` is not a positive finite number.
        """
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not (
                math.isfinite(seconds) and seconds > 0):
            raise ConfigError(f"max_wall_time must be a positive number of seconds, got "
                              f"{seconds!r}")
        scenarios = tuple(dataclasses.replace(sc, config=sc.config.replace(
            max_wall_time=float(seconds))) for sc in self.scenarios)
        return dataclasses.replace(self, scenarios=scenarios)

    def with_world(self, world: Any = None, world_seeds: tuple[int, ...] = ()) -> Suite:
        """Copy whose advection scenario runs on ``world`` over the worlds ``world_seeds``.

        The opt-in of issue 30: e.g. the calibrated world of ``experiments calibrate-world``
        (:func:`~stipp_planner.experiments.world_calibration.calibrated_world`) over five world
        seeds; the default suites keep the paper's one world.

        Args:
            world: :class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`, or
                ``None`` for the paper's defaults.
            world_seeds: Seeds of the worlds (empty: the one unseeded world).

        Raises:
            ConfigError: If the suite has no advection scenario, or the seeds are invalid.
        """
        if not any(sc.name == "advection" for sc in self.scenarios):
            raise ConfigError(f"suite {self.name!r} has no advection scenario to set a world of")
        scenarios = tuple(
            dataclasses.replace(sc, world=world, world_seeds=tuple(world_seeds))
            if sc.name == "advection" else sc for sc in self.scenarios)
        return dataclasses.replace(self, scenarios=scenarios)

    def scenario(self, name: str) -> Scenario:
        """The scenario called ``name``.

        Raises:
            ConfigError: If the suite has no such scenario.
        """
        for sc in self.scenarios:
            if sc.name == name:
                return sc
        raise ConfigError(
            f"suite {self.name!r} has no scenario {name!r}; known: "
            f"{[s.name for s in self.scenarios]}"
        )

    def fingerprint(self) -> dict[str, Any]:
        """Everything that determines an episode's result except the episode count.

        Two runs into one directory must agree on this (resume); the episode count may grow.
        """
        doc: dict[str, Any] = {
            "name": self.name,
            "planners": list(self.planners),
            "seed": self.seed,
            "fit_iterations": self.fit_iterations,
            "fit_dense_points": self.fit_dense_points,
            "scenarios": [
                {
                    "name": sc.name,
                    "coverage": sc.coverage,
                    "length_unit": sc.length_unit,
                    "time_unit": sc.time_unit,
                    "config": _fingerprint_config(sc.config),
                    "settings": [dataclasses.asdict(s) for s in sc.settings],
                    # Only user rasters carry a source: built-in fingerprints stay as they were.
                    **({} if sc.source is None else {"source": dataclasses.asdict(sc.source)}),
                    # Likewise the paper protocol's coverage rows and land check.
                    **({} if sc.coverage_rows == ("matched",) else {
                        "coverage_rows": dict(sc.coverage_planners)}),
                    **({} if sc.land_check == "buffer" else {"land_check": sc.land_check}),
                    # And the seeded / calibrated worlds of issue 30.
                    **({} if sc.world is None else {"world": dataclasses.asdict(sc.world)}),
                    **({} if not sc.world_seeds else {"world_seeds": list(sc.world_seeds)}),
                }
                for sc in self.scenarios
            ],
        }
        if self.protocol != "legacy":
            doc["protocol"] = {"name": self.protocol, "choices": dict(PAPER_CHOICES)}
        return doc


#: Planner fields added after runs were recorded, left out of a fingerprint at their defaults
#: so the runs of built-in suites still resume (issue 29's continuous sensing).
_LATER_FIELDS: dict[str, Any] = {"sensing": "nodes", "sample_interval": 0.0,
                                 "sample_spacing": 0.0}


def _fingerprint_config(config: PlannerConfig) -> dict[str, Any]:
    doc = config.to_mapping()
    for key, default in _LATER_FIELDS.items():
        if doc.get(key) == default:
            del doc[key]
    return doc


def _paper_tree(step: float) -> dict[str, Any]:
    """The ``paper`` protocol's planner fields for a vehicle step of ``step`` [map units]."""
    return dict(outputscale=PAPER_OUTPUTSCALE, steer="rrt",
                expand_distance=PAPER_EXPAND_FRACTION * step,
                near_radius=PAPER_EXPAND_FRACTION * step, batch_size=PAPER_BATCH_SIZE,
                max_iterations=PAPER_ITERATIONS, max_wall_time=PAPER_WALL)


def _check_protocol(protocol: str) -> None:
    if protocol not in PROTOCOLS:
        raise ConfigError(f"protocol must be one of {list(PROTOCOLS)}, got {protocol!r}")


def advection_scenario(*, quick: bool = False, protocol: str = "legacy") -> Scenario:
    """The advection-diffusion half of Table 1 (and Figure 3).

    Args:
        quick: Reduced grid, mission and tree budget, one setting.
        protocol: One of :data:`PROTOCOLS`.

    Returns:
        The scenario.

    Raises:
        ConfigError: On an unknown protocol.
    """
    _check_protocol(protocol)
    base = PlannerConfig(max_iterations=_ITERATIONS, max_wall_time=_WALL,
                         adaptive_iterations=_ADAPTIVE_ITERATIONS)
    extra: dict[str, Any] = {}
    if protocol == "paper":
        base = base.replace(**_paper_tree(base.step_length),
                            planning_horizon=PAPER_ADVECTION_HORIZON)
        extra = dict(coverage_rows=("stated", "matched"))
    settings = tuple(
        Setting(float(ls), float(lt), in_table=lt != 200)
        for ls in (30, 100) for lt in (20, 100, 200)
    )
    if quick:
        base = base.replace(t_max=40.0, grid_nx=10, grid_ny=10, grid_nt=10,
                            max_iterations=25, max_wall_time=0.5, adaptive_iterations=5,
                            coverage_observations=9, coverage_path_length=640.0)
        if protocol == "paper":
            base = base.replace(max_wall_time=PAPER_WALL)
        settings = (Setting(30.0, 20.0),)
    return Scenario(name="advection", config=base, coverage="circle", settings=settings,
                    length_unit="map units", time_unit="time units", **extra)


def ocean_scenario(*, quick: bool = False, protocol: str = "legacy") -> Scenario:
    """The ocean half of Table 1 (and Figure 4): km and days, Wave Glider speed.

    Args:
        quick: Reduced grid, mission and tree budget, one setting.
        protocol: One of :data:`PROTOCOLS`.

    Returns:
        The scenario.

    Raises:
        ConfigError: On an unknown protocol.
    """
    _check_protocol(protocol)
    from stipp_field_sim.ocean import WAVE_GLIDER_KM_PER_WEEK, WAVE_GLIDER_SPEED_KM_PER_DAY

    week = 7.0
    t_max = 26 * week
    n_obs = int(round(t_max / week)) + 1
    base = PlannerConfig(
        max_speed=WAVE_GLIDER_SPEED_KM_PER_DAY, sampling_interval=week,
        replanning_interval=2 * week, t_max=t_max,
        planning_horizon=6 * week, near_radius=WAVE_GLIDER_KM_PER_WEEK,
        min_child_separation=0.05 * WAVE_GLIDER_KM_PER_WEEK,
        max_iterations=_OCEAN_ITERATIONS, max_wall_time=_WALL,
        adaptive_iterations=_ADAPTIVE_ITERATIONS,
        spatial_lengthscale=100.0, temporal_lengthscale=100.0,
        coverage_observations=n_obs,
        coverage_path_length=0.8 * (n_obs - 1) * WAVE_GLIDER_KM_PER_WEEK,
    )
    settings = tuple(Setting(float(ls), 100.0) for ls in (5, 40, 100))
    extra: dict[str, Any] = {}
    if protocol == "paper":
        base = base.replace(**_paper_tree(base.step_length))
        extra = dict(coverage_rows=("stated", "matched"), land_check="segment")
    if quick:
        base = base.replace(t_max=8 * week, grid_nx=10, grid_ny=10, grid_nt=10,
                            max_iterations=25, max_wall_time=0.5, adaptive_iterations=5,
                            coverage_observations=9,
                            coverage_path_length=0.8 * 8 * WAVE_GLIDER_KM_PER_WEEK)
        if protocol == "paper":
            base = base.replace(max_wall_time=PAPER_WALL)
        settings = (Setting(100.0, 100.0),)
    return Scenario(name="ocean", config=base, coverage="lemniscate", settings=settings,
                    length_unit="km", time_unit="days", **extra)


def get_suite(name: str, protocol: str | None = None) -> Suite:
    """The suite called ``name`` (one of :data:`SUITE_NAMES`).

    Args:
        name: Suite name.
        protocol: One of :data:`PROTOCOLS`; ``None`` for the suite's default (``paper`` for
            the ``table1`` suites, ``legacy`` for ``quick``, the smoke run of the pipeline).

    Raises:
        ConfigError: If the name or the protocol is unknown.
    """
    if name not in SUITE_NAMES:
        raise ConfigError(f"unknown suite {name!r}; expected one of {list(SUITE_NAMES)}")
    if protocol is None:
        protocol = "legacy" if name == "quick" else "paper"
    _check_protocol(protocol)
    adv, ocean = advection_scenario(protocol=protocol), ocean_scenario(protocol=protocol)
    if name == "table1-advection":
        return Suite(name, (adv,), protocol=protocol)
    if name == "table1-ocean":
        return Suite(name, (ocean,), protocol=protocol)
    if name == "table1":
        return Suite(name, (adv, ocean), protocol=protocol)
    if name == "table1-quick":
        return Suite(name, (adv, ocean), episodes=3, protocol=protocol)
    return Suite(name, (advection_scenario(quick=True, protocol=protocol),
                        ocean_scenario(quick=True, protocol=protocol)),
                 episodes=2, fit_iterations=20, fit_dense_points=100, protocol=protocol)
