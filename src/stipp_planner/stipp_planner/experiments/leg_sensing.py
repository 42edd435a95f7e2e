"""Continuous-sensing study (issue 29, item 4): does planning for the readings along legs pay?

Every arm's vehicle senses along its legs at the same rate (``--rate``, readings per survey time
unit: per time unit on the advection world, per day on the ocean raster); only the planner's
model differs:

- ``IIG-ST along_legs``: the tree counts every reading of every leg, each at its ``(x, y, t)``
  (:mod:`~stipp_planner.planning.leg_sensing`);
- ``IIG-ST nodes``: the paper's tree, one reading per waypoint (the vehicle still reads along
  its legs, and the planner conditions on every reading taken so far);
- ``IIG along_legs``: the time-blind tree counting every reading.

Scenarios: the legacy suites' advection world (prior l_s = 30, l_t = 20) and ocean raster
(l_s = 100 km, l_t = 100 days), their tree budgets (50 and 40 iterations per plan), with the
wall-time cap lifted (``--max-wall-time``, default 60 s) so that only the iteration caps bind and
a loaded machine does not cut the costlier along-legs trees short. Episode ``i`` of every arm
draws its planner and sensor generators from the same seed
(:func:`~stipp_planner.experiments.runner.episode_rngs`), so the arms are paired.

Output in ``OUT/``: ``episodes.csv`` (the suites' columns; ``planner`` holds the arm label,
``detail`` the path of the episode's JSON detail relative to ``OUT``), a JSON detail per
episode, and ``summary.md``: per arm the medians of the final-map errors, the readings and the
planning time, and the paired tests (mean difference, Student-t and bootstrap
95 % intervals, Wilcoxon p; :mod:`~stipp_planner.experiments.statistics`) of IIG-ST along_legs
against each other arm. A rerun into the same directory resumes (episodes already in the CSV
are kept), so the episode count can grow.

Usage: ``tools/run.sh python -m stipp_planner.experiments leg-sensing --out DIR
[--episodes 20] [--scenarios advection ocean] [--rate 1] [--quick]``
"""

from __future__ import annotations

import dataclasses
import math
import statistics as stats
from collections.abc import Callable, Sequence
from pathlib import Path

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.runner import (
    EpisodeTask,
    _append_row,
    _write_detail,
    compute_episode,
    read_episodes,
)
from stipp_planner.experiments.statistics import compare_planners, comparisons_markdown
from stipp_planner.experiments.suites import Scenario, Setting, advection_scenario, ocean_scenario

__all__ = ["ARMS", "PAIRS", "arm_task", "run_leg_study", "study_scenarios", "summarise"]

#: Arm label -> (planner, what its tree counts).
ARMS: dict[str, tuple[str, str]] = {
    "IIG-ST along_legs": ("IIG-ST", "along_legs"),
    "IIG-ST nodes": ("IIG-ST", "nodes"),
    "IIG along_legs": ("IIG", "along_legs"),
}
#: Paired comparisons reported (a - b).
PAIRS: tuple[tuple[str, str], ...] = (("IIG-ST along_legs", "IIG-ST nodes"),
                                      ("IIG-ST along_legs", "IIG along_legs"))
#: The scenarios' priors (l_s, l_t).
SETTINGS: dict[str, Setting] = {"advection": Setting(30.0, 20.0),
                                "ocean": Setting(100.0, 100.0)}
_METRICS = ("rmse_t_max", "rmse_all")
_SUITE = "leg-sensing"


def study_scenarios(names: Sequence[str], *, quick: bool = False,
                    max_wall_time: float = 60.0) -> list[Scenario]:
    """The study's scenarios (legacy suites' configs, wall-time cap replaced).

    Raises:
        ConfigError: On an unknown scenario name.
    """
    makers = {"advection": advection_scenario, "ocean": ocean_scenario}
    out = []
    for name in names:
        if name not in makers:
            raise ConfigError(f"unknown scenario {name!r}; expected one of {list(makers)}")
        sc = makers[name](quick=quick)
        out.append(dataclasses.replace(sc, config=sc.config.replace(
            max_wall_time=float(max_wall_time))))
    return out


def _setting(sc: Scenario, quick: bool) -> Setting:
    return sc.settings[0] if quick else SETTINGS[sc.name]


def arm_task(sc: Scenario, setting: Setting, arm: str, episode: int, rate: float, seed: int,
             detail_dir: Path) -> EpisodeTask:
    """The episode of one arm: its planner's sensing model, the shared vehicle rate.

    Args:
        sc: Scenario.
        setting: Prior.
        arm: A key of :data:`ARMS`.
        episode: Episode index.
        rate: Readings per survey time unit of every arm's vehicle (> 0).
        seed: Study seed.
        detail_dir: Where the JSON details go.

    Raises:
        ConfigError: On an unknown arm, a bad rate, or a sampling interval that is not a
            whole number of readings.
    """
    if arm not in ARMS:
        raise ConfigError(f"unknown arm {arm!r}; expected one of {list(ARMS)}")
    if not (isinstance(rate, (int, float)) and 0 < rate < math.inf):
        raise ConfigError(f"rate must be a positive number of readings per time unit, got "
                          f"{rate!r}")
    planner, sensing = ARMS[arm]
    interval = 1.0 / float(rate)
    cfg = sc.config.replace(sensing=sensing,
                            sample_interval=interval if sensing == "along_legs" else 0.0)
    label = arm.replace(" ", "_")
    path = detail_dir / sc.name / setting.key / label / f"{episode:04d}.json"
    return EpisodeTask(suite=_SUITE, scenario=dataclasses.replace(sc, config=cfg),
                       setting=setting, planner=planner, episode=episode, seed=seed,
                       detail_path=path.as_posix(), sample_interval=interval)


def run_leg_study(
    out: Path | str, *, episodes: int = 20, scenarios: Sequence[str] = ("advection", "ocean"),
    rate: float = 1.0, quick: bool = False, seed: int = 2024, max_wall_time: float = 60.0,
    log: Callable[[str], None] = print,
) -> Path:
    """Run (or resume) the study and write its summary.

    Episodes run one after another in this process (one torch thread), episode by episode
    and arm by arm within it, so an interrupted study has whole pairs.

    Args:
        out: Output directory.
        episodes: Episodes per arm and scenario.
        scenarios: ``"advection"`` and/or ``"ocean"``.
        rate: Readings per survey time unit of every vehicle.
        quick: The suites' reduced scenarios (small grid, short mission), for smoke runs.
        seed: Study seed.
        max_wall_time: Wall-time cap of a planning call [s].
        log: Where progress lines go.

    Returns:
        Path of ``summary.md``.

    Raises:
        ConfigError: On a bad episode count, scenario, rate or configuration.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ConfigError(f"episodes must be a positive integer, got {episodes!r}")
    import torch

    # One process on one thread, as the suites' workers (experiments.engines): BLAS threads
    # of their own would fight over the cores.
    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "episodes.csv"
    rows = read_episodes(csv_path, repair=True) if csv_path.is_file() else []
    done = {(r["scenario"], r["planner"], int(r["episode"])) for r in rows}
    for sc in study_scenarios(scenarios, quick=quick, max_wall_time=max_wall_time):
        setting = _setting(sc, quick)
        for ep in range(episodes):
            for arm in ARMS:
                if (sc.name, arm, ep) in done:
                    continue
                task = arm_task(sc, setting, arm, ep, rate, seed, out / "episodes")
                row, detail = compute_episode(task)
                row["planner"] = arm
                row["detail"] = Path(task.detail_path).relative_to(out).as_posix()
                _write_detail(Path(task.detail_path), detail)
                _append_row(csv_path, row)
                rows.append({k: str(v) for k, v in row.items()})
                log(f"{sc.name} episode {ep} {arm}: rmse_t_max {row['rmse_t_max']} rmse_all "
                    f"{row['rmse_all']} readings {row['n_observations']} plan median "
                    f"{row['plan_wall_median']} s")
    summary = out / "summary.md"
    summary.write_text(summarise(rows, rate=rate), encoding="utf-8")
    return summary


def summarise(rows: Sequence[dict[str, str]], *, rate: float = 1.0) -> str:
    """Markdown: per-arm medians and the paired tests of :data:`PAIRS`.

    Args:
        rows: Episode rows (``planner`` = arm label).
        rate: Readings per survey time unit (stated in the text).
    """
    lines = [f"All vehicles read {rate:g} times per survey time unit along their legs; only "
             "the planner's model differs.", "",
             "| scenario | arm | episodes | rmse_t_max (median) | rmse_all (median) | "
             "readings (median) | plan wall median [s] (median) | tree nodes (median) |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for scenario in sorted({r["scenario"] for r in rows}):
        for arm in ARMS:
            sel = [r for r in rows if r["scenario"] == scenario and r["planner"] == arm]
            if not sel:
                continue

            def med(col: str, sel: list[dict[str, str]] = sel) -> float:
                vals = [float(r[col]) for r in sel if r[col] not in ("", None)]
                return stats.median(vals) if vals else math.nan
            lines.append(f"| {scenario} | {arm} | {len(sel)} | {med('rmse_t_max'):.4f} | "
                         f"{med('rmse_all'):.4f} | {med('n_observations'):.0f} | "
                         f"{med('plan_wall_median'):.3f} | {med('tree_size_median'):.0f} |")
    lines += ["", "Paired differences a - b (lower RMSE is better; 95 % intervals):", ""]
    comparisons = []
    for a, b in PAIRS:
        comparisons += compare_planners(rows, a, b, metrics=_METRICS)
    lines.append(comparisons_markdown(comparisons).rstrip("\n"))
    return "\n".join(lines) + "\n"
