r"""Calibrate the advection-diffusion world on the coverage baseline (issue 30, item 1).

Booth & Carpin, Sec. IV-A and Table 1: the coverage circle (21 observations over 1,610 map
units) scores RMSE :math:`t_{max}` / :math:`t_{all}` of 0.777 / 1.132, 0.697 / 1.099,
0.718 / 1.173 and 0.721 / 1.19 at the priors :math:`(\ell_s, \ell_t)` = (30, 20), (30, 100),
(100, 20), (100, 100). The paper does not state its world's parameters beyond "two fluid
parcels ... at opposite corners of a 500 x 500-unit gridded environment", so this search
chooses the free ones (parcel radius and distance from the corners, the initial impulse that
is the world's only forcing, viscosity, diffusivity, and the time scale of simulation to
survey time) so that the circle's eight numbers match the paper's within
:data:`TOLERANCE` each, and the prior dependence shows: RMSE :math:`t_{max}` at (30, 100) at
least :data:`MIN_PRIOR_GAP` below (30, 20). Only the coverage baseline is looked at, never the
planners. Each candidate is scored on the seeded worlds of :data:`CALIBRATION_WORLD_SEEDS`
(the mean over them: the planners will be compared over seeded worlds too).

The search is coarse to fine and resumable. Stage ``coarse`` is the product grid of
:data:`COARSE_GRID`; each ``fine-k`` stage takes the :data:`FINE_TOP` best candidates so far and
moves one parameter at a time by the grid's factor to the power ``1 / 2**k``. Every scored
candidate is appended to ``calibration.jsonl`` as it finishes; a rerun reads that file and
scores only what is missing, so an interrupted or time-capped search (``max_minutes``) resumes
where it stopped and, with the file complete, recomputes nothing. ``calibration.json`` holds
the targets, the grid, the stages, the best candidate and whether it meets the targets;
``calibration.md`` is the table a reader looks at.

Note on the time scale: the Navier-Stokes equations are invariant under :math:`t \to t/s`,
:math:`\mathbf u \to s\mathbf u`, :math:`\nu \to s\nu`, :math:`\kappa \to s\kappa`, so
a time scale :math:`s` is the same world as impulse, viscosity and diffusivity all times
:math:`s` (up to the solver's step count). The grid searches it anyway, as the issue asks,
and the file says so. The ``span`` (how long the world is simulated and standardised over) is a
free parameter too: the paper states neither its simulation's length nor any standardisation,
and with a span of exactly ``t_max`` the circle's RMSE t_all stayed at or below 0.96 in all
eight probes we ran (the paper's is 1.10 to 1.19; docs/results.md, section 9).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.jsonl_log import append_record, read_records
from stipp_planner.experiments.search_pool import score_in_turn

__all__ = [
    "CALIBRATION_WORLD_SEEDS",
    "CONFIRM_WORLD_SEEDS",
    "COARSE_GRID",
    "PAPER_COVERAGE",
    "PRIORS",
    "QUICK_GRID",
    "Candidate",
    "calibrated_world",
    "candidate_world",
    "run_calibration",
    "score_candidate",
    "stable_substeps",
]

#: The paper's coverage row (Table 1): (l_s, l_t) -> (RMSE t_max, RMSE t_all).
PAPER_COVERAGE: dict[tuple[float, float], tuple[float, float]] = {
    (30.0, 20.0): (0.777, 1.132), (30.0, 100.0): (0.697, 1.099),
    (100.0, 20.0): (0.718, 1.173), (100.0, 100.0): (0.721, 1.19)}
PRIORS: tuple[tuple[float, float], ...] = tuple(PAPER_COVERAGE)
#: Largest relative error of each of the eight numbers.
TOLERANCE = 0.10
#: RMSE t_max at (30, 20) minus at (30, 100) must be at least this (paper: 0.080).
MIN_PRIOR_GAP = 0.05
#: Seeded worlds each candidate is scored on (the mean over them).
CALIBRATION_WORLD_SEEDS: tuple[int, ...] = (1, 2)
#: Parameters searched and the coarse grid's values.
COARSE_GRID: dict[str, tuple[float, ...]] = {
    "parcel_radius": (15.0, 30.0, 50.0),
    "parcel_speed": (5.0, 10.0, 20.0),
    "viscosity": (0.2, 2.0),
    "diffusivity": (0.2, 2.0),
    "time_scale": (0.5, 1.0),
    "span": (150.0, 250.0, 400.0),
}
#: The tiny grid of ``--quick`` (a smoke run of the command, a minute or two).
QUICK_GRID: dict[str, tuple[float, ...]] = {
    "parcel_radius": (30.0,), "parcel_speed": (5.0,), "viscosity": (0.2,),
    "diffusivity": (0.2, 2.0), "time_scale": (0.5,), "span": (200.0,)}
#: The search's best candidates scored again on the worlds of Table 1 (stage ``confirm``).
CONFIRM_TOP = 3
CONFIRM_WORLD_SEEDS: tuple[int, ...] = (1, 2, 3, 4, 5)
#: Candidates refined per fine stage, and the stages after the coarse one.
FINE_TOP = 3
FINE_STAGES = 2
#: Fixed settings of a calibrated world: 5-unit cells (the search must fit in an hour on two
#: shared cores; the paper's 500 x 500 grid is eight times the cost of the default 2-unit one
#: and 64 times this), frames every time unit, stored on a 50 x 50 raster (10-unit cells;
#: the final maps are scored on 25 x 25).
FIXED: dict[str, Any] = {"resolution": 100, "output_resolution": 50, "parcel_offset": 100.0}
#: Largest CFL number a calibrated world's solver step is sized for (the simulator's
#: automatic step count; part of the record's identity).
CFL_TARGET = 0.7


@dataclass(frozen=True)
class Candidate:
    """One point of the search: the world's free parameters.

    Attributes:
        parcel_radius: Gaussian radius of each parcel [map units].
        parcel_speed: Initial impulse: parcel A's speed [map units / sim. time unit].
        viscosity: Kinematic viscosity [map units^2 / sim. time unit].
        diffusivity: Scalar diffusivity [map units^2 / sim. time unit].
        time_scale: Simulated time per survey time unit.
        span: Survey time the world is simulated for, and standardised over (mean 0, std 1
            over all its frames) [time units]; the survey sees its first ``t_max`` = 100.
    """

    parcel_radius: float
    parcel_speed: float
    viscosity: float
    diffusivity: float
    time_scale: float
    span: float = 100.0

    def key(self) -> str:
        """Stable identifier of the parameters (rounded to 6 significant digits)."""
        return ",".join(f"{k}={v:.6g}" for k, v in dataclasses.asdict(self).items())

    def moved(self, name: str, factor: float) -> Candidate:
        """A copy with ``name`` multiplied by ``factor`` (rounded to 4 significant digits).

        The span is rounded to whole time units: the world stores a frame every time unit,
        and a span that is not a whole number of frames is refused.
        """
        value = float(f"{getattr(self, name) * factor:.4g}")
        if name == "span":
            value = float(round(value))
        return dataclasses.replace(self, **{name: value})


def stable_substeps(config: Any) -> int:
    """Solver steps per frame of a calibrated world: the simulator's automatic count.

    :func:`~stipp_field_sim.advection_diffusion.resolved_substeps` of ``config`` with
    ``substeps=0`` (initial CFL number times 1.5 below 0.7); each seeded world gets its own.

    Args:
        config: An :class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`.

    Returns:
        ``substeps`` (at least 1).
    """
    from stipp_field_sim.advection_diffusion import resolved_substeps

    return resolved_substeps(dataclasses.replace(config, substeps=0))


def candidate_world(candidate: Candidate, world_seed: int | None = None) -> Any:
    """The simulator configuration of ``candidate``, its step count automatic (``substeps=0``).

    Every world of the candidate, whatever its seed, then gets the stable step the
    calibration scored it with, also when a suite runs it (``experiments run --world``).

    Args:
        candidate: The free parameters.
        world_seed: The seeded layout; ``None``: the paper's fixed layout.

    Returns:
        An :class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`.
    """
    from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig

    params = dataclasses.asdict(candidate)
    span = params.pop("span")
    return AdvectionDiffusionConfig(**FIXED, **params, t_end=span, world_seed=world_seed,
                                    substeps=0)


def _coverage_rmse(field_: Any) -> dict[str, list[float]]:
    """RMSE t_max and t_all of the paper's coverage circle at every prior of :data:`PRIORS`."""
    from stipp_planner.evaluation.metrics import evaluate_samples
    from stipp_planner.experiments.runner import episode_rngs
    from stipp_planner.experiments.suites import Setting, advection_scenario
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.planning.planners import CoveragePlanner
    from stipp_planner.simulation.simulated_survey import run_survey

    sc = advection_scenario(protocol="paper")
    bounds = tuple(float(b) for b in field_.bounds)
    out: dict[str, list[float]] = {"rmse_t_max": [], "rmse_all": []}
    samples = noise = None
    for ls, lt in PRIORS:
        cfg = sc.config_for(Setting(ls, lt))
        if samples is None:  # the circle and its readings do not depend on the prior
            grid = QueryGrid.regular(bounds, (0.0, cfg.t_max), cfg.grid_nx, cfg.grid_ny,
                                     cfg.grid_nt)
            truth = np.asarray(field_.snapshots(np.linspace(0.0, cfg.t_max, cfg.grid_nt),
                                                cfg.grid_nx, cfg.grid_ny), dtype=float)
            cov = CoveragePlanner.from_budget(
                sc.coverage, bounds, cfg, n_observations=cfg.coverage_observations,
                path_length=cfg.coverage_path_length)
            _, sensor_rng = episode_rngs(2024, 0)  # the suites' coverage run's seeds
            result = run_survey(cov, field_, cfg, start=cov.start, rng=sensor_rng)
            samples = np.column_stack([result.samples_X, result.samples_y])
            noise = result.noise_variance
        m = evaluate_samples(samples, noise, cfg.hyperparameters(), truth, grid)
        out["rmse_t_max"].append(float(m.rmse_t_max))
        out["rmse_all"].append(float(m.rmse_all))
    return out


def score_candidate(candidate: Candidate,
                    world_seeds: Sequence[int] = CALIBRATION_WORLD_SEEDS) -> dict[str, Any]:
    """Simulate ``candidate``'s seeded worlds and score the coverage circle on them.

    Args:
        candidate: The free parameters.
        world_seeds: The worlds (the score is the mean over them).

    Returns:
        A record: the parameters, the simulator settings, per-seed and mean RMSE per prior,
        the relative errors against :data:`PAPER_COVERAGE`, the prior gap, ``objective``
        (worst relative error plus the gap's shortfall below :data:`MIN_PRIOR_GAP`; lower is
        better), ``meets`` and the wall time. A world that diverges is recorded with
        ``error`` and an infinite objective, as is one the simulator refuses.
    """
    from stipp_field_sim.advection_diffusion import simulate

    tic = time.perf_counter()
    rec: dict[str, Any] = {"key": candidate.key(), "params": dataclasses.asdict(candidate),
                           "world_seeds": list(world_seeds)}
    per_seed = []
    try:
        for ws in world_seeds:
            cfg = candidate_world(candidate, ws)
            per_seed.append(_coverage_rmse(simulate(cfg, cache_dir=None)))
    except ConfigError as exc:  # refused (e.g. a span of no whole frames) or diverged
        rec.update(error=str(exc), objective=math.inf, meets=False,
                   wall_s=round(time.perf_counter() - tic, 2))
        return rec
    rec["world"] = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "world_seed"}
    rec["per_seed"] = per_seed
    tmax = [float(np.mean([p["rmse_t_max"][i] for p in per_seed])) for i in range(len(PRIORS))]
    tall = [float(np.mean([p["rmse_all"][i] for p in per_seed])) for i in range(len(PRIORS))]
    rel = []
    for i, prior in enumerate(PRIORS):
        paper = PAPER_COVERAGE[prior]
        rel += [(tmax[i] - paper[0]) / paper[0], (tall[i] - paper[1]) / paper[1]]
    gap = tmax[0] - tmax[1]
    worst = max(abs(r) for r in rel)
    rec.update(rmse_t_max=tmax, rmse_all=tall, relative_error=rel, worst_relative_error=worst,
               prior_gap=gap, objective=worst + max(0.0, MIN_PRIOR_GAP - gap),
               meets=bool(worst <= TOLERANCE and gap >= MIN_PRIOR_GAP),
               wall_s=round(time.perf_counter() - tic, 2))
    return rec


def _coarse(grid: dict[str, Sequence[float]]) -> list[Candidate]:
    names = [f.name for f in dataclasses.fields(Candidate)]
    return [Candidate(**dict(zip(names, values, strict=True)))
            for values in itertools.product(*(grid[n] for n in names))]


def _ranked(records: list[dict[str, Any]], stages: Sequence[str]) -> list[dict[str, Any]]:
    """The finite records of ``stages``, best (lowest objective) first."""
    return sorted((r for r in records if math.isfinite(r["objective"]) and r["stage"] in stages),
                  key=lambda r: (r["objective"], r["key"]))


def _fine(records: list[dict[str, Any]], grid: dict[str, Sequence[float]],
          stage: int, top: int) -> list[Candidate]:
    """One-at-a-time moves around the ``top`` best so far, by the grid's ratio ** (1/2**k)."""
    ok = _ranked(records, ["coarse", *(f"fine-{k}" for k in range(1, stage))])
    out: list[Candidate] = []
    for rec in ok[:top]:
        base = Candidate(**rec["params"])
        for name, values in grid.items():
            vals = sorted(values)
            ratio = (vals[-1] / vals[0]) ** (1.0 / max(1, len(vals) - 1)) if vals[0] > 0 else 2.0
            factor = ratio ** (1.0 / 2 ** stage)
            for f in (factor, 1.0 / factor):
                cand = base.moved(name, f)
                if cand not in out:
                    out.append(cand)
    return out


def _grid_id(grid: dict[str, Sequence[float]], seeds: Sequence[int]) -> str:
    from stipp_field_sim.advection_diffusion import SCHEME_VERSION

    doc = {"grid": {k: list(v) for k, v in grid.items()}, "seeds": list(seeds),
           "fixed": FIXED, "cfl": CFL_TARGET, "scheme": SCHEME_VERSION,
           "targets": {f"{k[0]:g},{k[1]:g}": v for k, v in PAPER_COVERAGE.items()}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def run_calibration(
    out_dir: Path | str,
    *,
    grid: dict[str, Sequence[float]] | None = None,
    world_seeds: Sequence[int] = CALIBRATION_WORLD_SEEDS,
    fine_stages: int = FINE_STAGES,
    fine_top: int = FINE_TOP,
    confirm_top: int = CONFIRM_TOP,
    confirm_seeds: Sequence[int] = CONFIRM_WORLD_SEEDS,
    max_minutes: float | None = None,
    workers: int = 1,
    scorer: Callable[[Candidate, Sequence[int]], dict[str, Any]] | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the coarse-to-fine search into ``out_dir``.

    Args:
        out_dir: Directory of ``calibration.jsonl``, ``calibration.json`` and
            ``calibration.md`` (created).
        grid: Parameter -> coarse values (every field of :class:`Candidate`); ``None``:
            :data:`COARSE_GRID`.
        world_seeds: Worlds each candidate is scored on.
        fine_stages: Refinement stages after the coarse grid.
        fine_top: Candidates refined per stage.
        confirm_top: The best candidates of the search scored again on ``confirm_seeds``
            (stage ``confirm``); the choice is the best of these. 0: no confirmation, the
            choice is the search's best.
        confirm_seeds: The worlds of the confirmation (those of Table 1).
        max_minutes: Stop submitting candidates after this wall time [min] (what is scored is
            kept; a rerun resumes); ``None``: no cap.
        workers: Candidates scored at once (processes; 1 = this process).
        scorer: Scores a candidate (tests pass a cheap one); ``None``: :func:`score_candidate`.
        log: Progress lines (e.g. ``print``); ``None``: silent.

    Returns:
        The summary written to ``calibration.json``: ``complete`` says whether every stage was
        scored.

    Raises:
        ConfigError: If the grid misses a parameter or has a non-positive value.
    """
    from stipp_planner.experiments.provenance import run_metadata

    tic = time.perf_counter()
    grid = dict(COARSE_GRID if grid is None else grid)
    names = [f.name for f in dataclasses.fields(Candidate)]
    if sorted(grid) != sorted(names) or any(
            not vals or any(not (v > 0) for v in vals) for vals in grid.values()):
        raise ConfigError(f"grid must give positive values for each of {names}, got {grid}")
    score = scorer or score_candidate
    say = log or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "calibration.jsonl"
    gid = _grid_id(grid, world_seeds)
    records = read_records(path, "grid_id", gid)
    done = {(r["key"], tuple(r["world_seeds"])) for r in records}
    meta = run_metadata()
    computed = 0
    complete = True
    stages = ["coarse", *(f"fine-{k}" for k in range(1, fine_stages + 1))]
    if confirm_top > 0:
        stages.append("confirm")
    for name in stages:
        seeds = tuple(confirm_seeds if name == "confirm" else world_seeds)
        if name == "coarse":
            cands = _coarse(grid)
        elif name == "confirm":
            cands = [Candidate(**r["params"]) for r in _ranked(records, stages[:-1])]
            cands = cands[:confirm_top]
        else:
            cands = _fine(records, grid, int(name.split("-")[1]), fine_top)
        todo = [c for c in cands if (c.key(), seeds) not in done]
        say(f"{name}: {len(todo)} candidates to score on world seeds {list(seeds)} "
            f"({len(records)} scored before)")
        if not todo:
            continue
        scored = 0
        for cand, rec in score_in_turn(
                todo, score, (seeds,), workers=workers,
                out_of_time=lambda: max_minutes is not None and (
                    time.perf_counter() - tic) / 60.0 >= max_minutes):
            rec = {**rec, "stage": name, "grid_id": gid, **meta,
                   "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
            append_record(path, rec)
            records.append(rec)
            done.add((cand.key(), seeds))
            computed += 1
            scored += 1
            say(f"  {name} {cand.key()}: objective {rec['objective']:.3f} "
                f"({rec['wall_s']:.0f} s)")
        if scored < len(todo):
            complete = False
        if not complete:
            break
    summary = _summary(records, grid, world_seeds, confirm_seeds, gid, complete, computed,
                       meta, time.perf_counter() - tic)
    (out / "calibration.json").write_text(json.dumps(summary, indent=1) + "\n",
                                          encoding="utf-8")
    (out / "calibration.md").write_text(_markdown(summary, records), encoding="utf-8")
    return summary


def _summary(records: list[dict[str, Any]], grid: dict[str, Sequence[float]],
             seeds: Sequence[int], confirm_seeds: Sequence[int], gid: str, complete: bool,
             computed: int, meta: dict[str, Any], wall: float) -> dict[str, Any]:
    confirmed = _ranked(records, ["confirm"])
    search = _ranked(records, sorted({r["stage"] for r in records} - {"confirm"}))
    ok = confirmed or search
    best = ok[0] if ok else None
    return {
        "grid_id": gid,
        "targets": {"coverage_rmse": {f"{k[0]:g},{k[1]:g}": list(v)
                                      for k, v in PAPER_COVERAGE.items()},
                    "tolerance": TOLERANCE, "min_prior_gap": MIN_PRIOR_GAP},
        "grid": {k: list(v) for k, v in grid.items()}, "fixed": FIXED, "cfl_target": CFL_TARGET,
        "world_seeds": list(seeds), "confirm_seeds": list(confirm_seeds),
        "chosen_from": "confirm" if confirmed else "search", "confirmed": len(confirmed),
        "search_best": search[0] if search else None, "scored": len(records),
        "failed": sum(1 for r in records if not math.isfinite(r["objective"])),
        "complete": complete, "computed_now": computed, "wall_s_now": round(wall, 1),
        "best": best, "meets": bool(best and best["meets"]),
        "tradeoff": _tradeoff(search),
        # Older records name the last world's step count; the choice sizes each world's.
        "choice": (None if best is None else {"params": best["params"],
                                              "world": {**best["world"], "substeps": 0},
                                              "meets": best["meets"]}),
        "last_run": meta,
    }


def _tradeoff(ranked: list[dict[str, Any]]) -> dict[str, Any]:
    """Why the targets are (not) met: the best of each target alone, from the search's records.

    ``fit_only``: the least worst relative error whatever the prior gap; ``gap_only``: the
    least worst relative error among candidates whose gap reaches :data:`MIN_PRIOR_GAP`.
    When the two are different candidates far apart, the two targets pull the world apart.
    """
    def brief(r: dict[str, Any] | None) -> dict[str, Any] | None:
        return None if r is None else {
            "key": r["key"], "stage": r["stage"], "worst_relative_error":
            r["worst_relative_error"], "prior_gap": r["prior_gap"],
            "rmse_t_max": r["rmse_t_max"], "rmse_all": r["rmse_all"]}

    ranked = [r for r in ranked if "worst_relative_error" in r]  # scored, not diverged
    fit = min(ranked, key=lambda r: r["worst_relative_error"], default=None)
    gapped = [r for r in ranked if r["prior_gap"] >= MIN_PRIOR_GAP]
    return {"fit_only": brief(fit),
            "gap_only": brief(min(gapped, key=lambda r: r["worst_relative_error"],
                                  default=None)),
            "n_with_gap": len(gapped), "n_within_tolerance": sum(
                1 for r in ranked if r["worst_relative_error"] <= TOLERANCE)}


def calibrated_world(path: Path | str) -> Any:
    """The chosen world of a calibration file (``calibration.json``), unseeded.

    Args:
        path: The file.

    Returns:
        The :class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`.

    Raises:
        ConfigError: If the file has no choice.
    """
    from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig

    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    if not doc.get("choice"):
        raise ConfigError(f"{path} has no chosen world (the search scored nothing)")
    return AdvectionDiffusionConfig(**doc["choice"]["world"])


def _tradeoff_lines(t: dict[str, Any]) -> list[str]:
    def say(r: dict[str, Any] | None) -> str:
        if r is None:
            return "none"
        return (f"{r['key']} ({r['stage']}): worst relative error "
                f"{r['worst_relative_error']:.1%}, prior gap {r['prior_gap']:+.3f}, RMSE t_max "
                + " / ".join(f"{v:.3f}" for v in r["rmse_t_max"]) + ", t_all "
                + " / ".join(f"{v:.3f}" for v in r["rmse_all"]))

    return [
        "**The two targets alone** (search records, world seeds of the search). "
        f"{t['n_within_tolerance']} candidates have every number within the tolerance and "
        f"{t['n_with_gap']} reach the prior gap.", "",
        f"- Best fit whatever the gap: {say(t['fit_only'])}.",
        f"- Best fit among those with the gap: {say(t['gap_only'])}.", ""]


def _markdown(summary: dict[str, Any], records: list[dict[str, Any]]) -> str:
    hdr = " | ".join(f"({k}) t_max / t_all" for k in summary["targets"]["coverage_rmse"])
    lines = [
        "# World calibration on the coverage circle (issue 30, item 1)", "",
        f"Targets (paper, Table 1, coverage row): {hdr}: "
        + ", ".join(f"{v[0]:.3f} / {v[1]:.3f}" for v in
                    summary["targets"]["coverage_rmse"].values())
        + f"; each within {summary['targets']['tolerance']:.0%}, and RMSE t_max (30, 20) - "
        f"(30, 100) >= {summary['targets']['min_prior_gap']:g}.", "",
        f"Scored {summary['scored']} candidates ({summary['failed']} refused by the simulator "
        f"or diverged, their error in calibration.jsonl); the search on "
        f"world seeds {summary['world_seeds']}, its best {summary['confirmed']} again on "
        f"{summary['confirm_seeds']} (stage confirm; the choice is the best of those, or of the "
        f"search while none is confirmed: now from the {summary['chosen_from']}). All stages "
        f"complete: {summary['complete']}; targets met by the choice: {summary['meets']}.", "",
        *_tradeoff_lines(summary["tradeoff"]),
        "| stage | radius | impulse | viscosity | diffusivity | time scale | span | "
        "t_max (30,20) | (30,100) | (100,20) | (100,100) | t_all (30,20) | (30,100) | "
        "(100,20) | (100,100) | gap | worst rel. | objective |",
        "|---|" + "---:|" * 17,
    ]
    ok = sorted(records, key=lambda r: (r["stage"] != "confirm", r["objective"], r["key"]))
    for r in ok[:25]:
        p = r["params"]
        head = (f"| {r['stage']} | {p['parcel_radius']:g} | {p['parcel_speed']:g} | "
                f"{p['viscosity']:g} | {p['diffusivity']:g} | {p['time_scale']:g} | "
                f"{p['span']:g} | ")
        if "rmse_t_max" not in r:  # refused or diverged
            lines.append(head + " | ".join(["-"] * 10) + " | failed |")
            continue
        cells = [f"{v:.3f}" for v in r["rmse_t_max"] + r["rmse_all"]]
        lines.append(head + " | ".join(cells) + f" | {r['prior_gap']:.3f} | "
                     f"{r['worst_relative_error']:.1%} | {r['objective']:.3f} |")
    if len(ok) > 25:
        lines.append(f"\n({len(ok) - 25} more in calibration.jsonl.)")
    return "\n".join(lines) + "\n"
