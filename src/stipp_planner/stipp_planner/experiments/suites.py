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
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from stipp_planner.errors import ConfigError
from stipp_planner.planning.config import PlannerConfig

__all__ = [
    "COVERAGE_PLANNER",
    "INFORMED",
    "SCENARIOS",
    "SUITE_NAMES",
    "Scenario",
    "Setting",
    "Suite",
    "advection_scenario",
    "get_suite",
    "ocean_scenario",
]

#: Informed planners, in the order of the paper's table plus the adaptive row.
INFORMED: tuple[str, ...] = ("IIG-ST", "IIG", "IIG-ST-adaptive")
#: Label of the coverage baseline in tables and figures (the pattern is per scenario).
COVERAGE_PLANNER = "coverage"
#: Scenario names (field generators).
SCENARIOS: tuple[str, ...] = ("advection", "ocean")
#: Suite names accepted by :func:`get_suite`.
SUITE_NAMES: tuple[str, ...] = ("table1-advection", "table1-ocean", "table1", "quick")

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
        source: A user's raster (:class:`~stipp_planner.planning.raster_survey.RasterSource`,
            from a suite file) instead of the named built-in field; None for the built-ins.
    """

    name: str
    config: PlannerConfig
    coverage: str
    settings: tuple[Setting, ...]
    length_unit: str
    time_unit: str
    source: Any = None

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
    """

    name: str
    scenarios: tuple[Scenario, ...]
    planners: tuple[str, ...] = INFORMED
    episodes: int = 20
    seed: int = 2024
    fit_iterations: int = 200
    fit_dense_points: int = 500

    def __post_init__(self) -> None:
        """Validate.

        Raises:
            ConfigError: On no scenarios, an unknown planner or a non-positive episode count.
        """
        if not self.scenarios:
            raise ConfigError(f"suite {self.name!r} has no scenarios")
        unknown = [p for p in self.planners if p not in INFORMED]
        if unknown or not self.planners:
            raise ConfigError(
                f"suite planners must be a non-empty subset of {list(INFORMED)}, got "
                f"{list(self.planners)}"
            )
        if isinstance(self.episodes, bool) or not isinstance(self.episodes, int) or (
                self.episodes < 1):
            raise ConfigError(f"episodes must be a positive integer, got {self.episodes!r}")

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
        return {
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
                    "config": sc.config.to_mapping(),
                    "settings": [dataclasses.asdict(s) for s in sc.settings],
                    # Only user rasters carry a source: built-in fingerprints stay as they were.
                    **({} if sc.source is None else {"source": dataclasses.asdict(sc.source)}),
                }
                for sc in self.scenarios
            ],
        }


def advection_scenario(*, quick: bool = False) -> Scenario:
    """The advection-diffusion half of Table 1 (and Figure 3).

    Args:
        quick: Reduced grid, mission and tree budget, one setting.

    Returns:
        The scenario.
    """
    base = PlannerConfig(max_iterations=_ITERATIONS, max_wall_time=_WALL,
                         adaptive_iterations=_ADAPTIVE_ITERATIONS)
    settings = tuple(
        Setting(float(ls), float(lt), in_table=lt != 200)
        for ls in (30, 100) for lt in (20, 100, 200)
    )
    if quick:
        base = base.replace(t_max=40.0, grid_nx=10, grid_ny=10, grid_nt=10,
                            max_iterations=25, max_wall_time=0.5, adaptive_iterations=5,
                            coverage_observations=9, coverage_path_length=640.0)
        settings = (Setting(30.0, 20.0),)
    return Scenario(name="advection", config=base, coverage="circle", settings=settings,
                    length_unit="map units", time_unit="time units")


def ocean_scenario(*, quick: bool = False) -> Scenario:
    """The ocean half of Table 1 (and Figure 4): km and days, Wave Glider speed.

    Args:
        quick: Reduced grid, mission and tree budget, one setting.

    Returns:
        The scenario.
    """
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
    if quick:
        base = base.replace(t_max=8 * week, grid_nx=10, grid_ny=10, grid_nt=10,
                            max_iterations=25, max_wall_time=0.5, adaptive_iterations=5,
                            coverage_observations=9,
                            coverage_path_length=0.8 * 8 * WAVE_GLIDER_KM_PER_WEEK)
        settings = (Setting(100.0, 100.0),)
    return Scenario(name="ocean", config=base, coverage="lemniscate", settings=settings,
                    length_unit="km", time_unit="days")


def get_suite(name: str) -> Suite:
    """The suite called ``name`` (one of :data:`SUITE_NAMES`).

    Raises:
        ConfigError: If the name is unknown.
    """
    if name == "table1-advection":
        return Suite(name, (advection_scenario(),))
    if name == "table1-ocean":
        return Suite(name, (ocean_scenario(),))
    if name == "table1":
        return Suite(name, (advection_scenario(), ocean_scenario()))
    if name == "quick":
        return Suite(name, (advection_scenario(quick=True), ocean_scenario(quick=True)),
                     episodes=2, fit_iterations=20, fit_dense_points=100)
    raise ConfigError(f"unknown suite {name!r}; expected one of {list(SUITE_NAMES)}")
