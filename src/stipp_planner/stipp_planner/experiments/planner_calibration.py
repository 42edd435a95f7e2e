r"""Calibrate the informed planners' unstated geometry on the paper's V values (issue 30, item 2).

Booth & Carpin, Table 1: the mean posterior variance V at :math:`t_{max}` and over all times
of IIG and IIG-ST at the four advection priors (16 numbers). With fixed hyperparameters a
GP's posterior variance depends only on where the samples were taken, not on what they read,
and the informed planners' trees grow on that variance alone, so these 16 numbers depend on
the planners' geometry and not on the world. The paper states the vehicle's step, the
sampling and replanning intervals and the V stopping threshold (Sec. IV-A: "planning within
each increment stops when estimated V = 0.15"); the rest of "the full table of parameters"
is "in the accompanying video". This sweep chooses the unstated ones:

- ``planning_horizon``: how far ahead in time a tree plans [time units];
- ``start``: where the informed vehicles start: the ``"centre"`` of the domain, a ``"corner"``
  (10 % of each side in from the lower-left corner) or an ``"edge"`` (10 % in from the
  left side, half way up);
- ``votes``: the path-selection vote of Jadidi et al. (2019), ``path_length_fraction`` /
  ``path_similarity`` as one pair;
- ``v_rule``: how the V threshold 0.15 is read: ``"outputscale"`` (0.15 of the prior
  variance, ln 2 under the ``paper`` protocol: 0.104) or ``"absolute"`` (0.15 itself).

One set is shared by both planners. Every other setting is the ``paper`` protocol's
(:func:`~stipp_planner.experiments.suites.advection_scenario`), the episodes are those of the
suites (seed 2024, episodes ``0 .. n-1``: the planners' and sensors' generators of Table 1)
on the paper's one world (the field does not enter V).

The objective is the **worst** relative error of the 16 numbers against the paper's (the
mean relative error breaks ties, then the fewest changes from the ``paper`` protocol's
current choices, since some axes leave the samples exactly unchanged). The worst, not the
mean: the gap is concentrated in a few cells (at l_s = 100 our V t_max is 7-16 % below the
paper's, at (30, 20) about 2 %), and a mean over 16 cells would let a choice leave such a
cell off while improving the many that already agree; it is also the measure of the world
calibration (:mod:`~stipp_planner.experiments.world_calibration`).

The sweep is resumable in the pattern of ``calibrate-world``: every scored candidate is
appended to ``planner_calibration.jsonl`` as it finishes, with the run's commit, dirty flag,
CPU and kernel build (:func:`~stipp_planner.experiments.provenance.run_metadata`); a rerun
scores only what is missing, and a complete file recomputes nothing. Records are keyed by the
candidate and a ``setup_id`` (the base configuration, the episodes, the seed and the targets),
not by the grid, so a wider grid reuses what a smaller one scored. ``planner_calibration.json``
holds the grid, the targets, every score, the best, and whether the grid is complete: a choice
is **frozen** only when every candidate of the grid is scored.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.engines import worker_init
from stipp_planner.experiments.jsonl_log import append_record, read_records
from stipp_planner.experiments.search_pool import score_in_turn

__all__ = [
    "GRID",
    "PAPER_V",
    "PLANNERS",
    "PRIORS",
    "QUICK_GRID",
    "START_CHOICES",
    "V_RULES",
    "GeometryCandidate",
    "candidate_config",
    "grid_candidates",
    "paper_protocol_candidate",
    "run_planner_calibration",
    "score_candidate",
]

#: The informed planners of the paper's table, one geometry shared by both.
PLANNERS: tuple[str, ...] = ("IIG", "IIG-ST")
#: The advection priors (l_s, l_t) of Table 1.
PRIORS: tuple[tuple[float, float], ...] = ((30.0, 20.0), (30.0, 100.0), (100.0, 20.0),
                                           (100.0, 100.0))
#: Names of the informed start.
START_CHOICES: tuple[str, ...] = ("centre", "corner", "edge")
#: Readings of the paper's V threshold (0.15).
V_RULES: tuple[str, ...] = ("outputscale", "absolute")
#: The V threshold the paper states (Sec. IV-A).
PAPER_V_THRESHOLD = 0.15
#: Suite seed and episodes scored per planner and prior (those of Table 1's first episodes).
SEED = 2024
EPISODES = 3
#: The sweep's grid. The ``paper`` protocol's current values come first in each axis, so a
#: partial run scores them first. A horizon of 100 is the whole mission (a tree never plans
#: past t_max). The V rule is not an axis: it cannot change a plan here. Both thresholds
#: (0.104 and 0.15) lie far below the lowest V any candidate reached (0.351), every tree of
#: every scored candidate stopped on max_iterations, and the 14 ``absolute`` candidates scored
#: before the axis was dropped equal their ``outputscale`` twins in all 16 cells
#: (``planner_calibration.jsonl`` keeps them; the summary lists them as well).
GRID: dict[str, tuple[Any, ...]] = {
    "v_rule": ("outputscale",),
    "planning_horizon": (30.0, 20.0, 50.0, 70.0, 100.0),
    "start": START_CHOICES,
    "votes": ((0.4, 0.6), (0.0, 0.6), (0.8, 0.6), (0.4, 0.9)),
}
#: A two-candidate grid (``--quick``: a smoke run of the command).
QUICK_GRID: dict[str, tuple[Any, ...]] = {
    "v_rule": ("outputscale",), "planning_horizon": (30.0,), "start": ("centre", "corner"),
    "votes": ((0.4, 0.6),)}


def _paper_v() -> dict[tuple[str, float, float], tuple[float, float]]:
    from stipp_planner.experiments.paper import PAPER_TABLE1

    return {(p, ls, lt): (PAPER_TABLE1[("advection", p, ls, lt)]["variance_t_max"][0],
                          PAPER_TABLE1[("advection", p, ls, lt)]["variance_all"][0])
            for p in PLANNERS for ls, lt in PRIORS}


#: The 16 targets: (planner, l_s, l_t) -> (V t_max, V t_all), from Table 1.
PAPER_V: dict[tuple[str, float, float], tuple[float, float]] = _paper_v()


@dataclass(frozen=True)
class GeometryCandidate:
    """One point of the sweep: the planners' unstated choices.

    Attributes:
        v_rule: One of :data:`V_RULES`.
        planning_horizon: How far ahead in time the tree plans [time units].
        start: One of :data:`START_CHOICES`.
        votes: ``(path_length_fraction, path_similarity)``, each in ``[0, 1)``.
    """

    v_rule: str
    planning_horizon: float
    start: str
    votes: tuple[float, float]

    def __post_init__(self) -> None:
        """Validate the names and ranges.

        Raises:
            ConfigError: On an unknown rule or start, or votes outside ``[0, 1)``.
        """
        if self.v_rule not in V_RULES:
            raise ConfigError(f"v_rule must be one of {list(V_RULES)}, got {self.v_rule!r}")
        if self.start not in START_CHOICES:
            raise ConfigError(f"start must be one of {list(START_CHOICES)}, got "
                              f"{self.start!r}")
        if len(self.votes) != 2 or any(not 0.0 <= float(v) < 1.0 for v in self.votes):
            raise ConfigError(f"votes must be (path_length_fraction, path_similarity) in "
                              f"[0, 1), got {self.votes!r}")
        if not self.planning_horizon > 0:
            raise ConfigError(f"planning_horizon must be > 0, got {self.planning_horizon!r}")

    def key(self) -> str:
        """Stable identifier, e.g. ``v_rule=outputscale,planning_horizon=30,...``."""
        return (f"v_rule={self.v_rule},planning_horizon={self.planning_horizon:g},"
                f"start={self.start},votes={self.votes[0]:g}/{self.votes[1]:g}")

    def to_mapping(self) -> dict[str, Any]:
        """JSON form (``votes`` as a list)."""
        return {"v_rule": self.v_rule, "planning_horizon": self.planning_horizon,
                "start": self.start, "votes": list(self.votes)}

    @classmethod
    def from_mapping(cls, doc: dict[str, Any]) -> GeometryCandidate:
        """Inverse of :meth:`to_mapping`."""
        return cls(v_rule=str(doc["v_rule"]), planning_horizon=float(doc["planning_horizon"]),
                   start=str(doc["start"]),
                   votes=(float(doc["votes"][0]), float(doc["votes"][1])))


def _base_scenario() -> Any:
    from stipp_planner.experiments.suites import advection_scenario

    return advection_scenario(protocol="paper")


def candidate_config(candidate: GeometryCandidate, base: Any,
                     bounds: Sequence[float]) -> Any:
    """``base`` with the candidate's choices.

    Args:
        candidate: The choices.
        base: A :class:`~stipp_planner.planning.config.PlannerConfig` (the ``paper``
            protocol's).
        bounds: ``(x_min, x_max, y_min, y_max)`` of the domain [map units].

    Returns:
        The :class:`~stipp_planner.planning.config.PlannerConfig`.
    """
    x0, x1, y0, y1 = (float(b) for b in bounds)
    start = {"centre": None, "corner": (x0 + 0.1 * (x1 - x0), y0 + 0.1 * (y1 - y0)),
             "edge": (x0 + 0.1 * (x1 - x0), 0.5 * (y0 + y1))}[candidate.start]
    # The trees stop at variance_threshold x outputscale (planners.py): "absolute" reads the
    # paper's 0.15 as a variance, so the fraction is 0.15 / outputscale.
    threshold = (PAPER_V_THRESHOLD if candidate.v_rule == "outputscale"
                 else PAPER_V_THRESHOLD / base.outputscale)
    return base.replace(planning_horizon=float(candidate.planning_horizon), start=start,
                        path_length_fraction=float(candidate.votes[0]),
                        path_similarity=float(candidate.votes[1]),
                        variance_threshold=threshold)


def score_candidate(candidate: GeometryCandidate, episodes: int = EPISODES) -> dict[str, Any]:
    """Run IIG and IIG-ST at the four priors with ``candidate`` and score V against the paper.

    Each (planner, prior) runs episodes ``0 .. episodes-1`` of the suites' seed through
    :func:`~stipp_planner.experiments.runner.compute_episode` (the code Table 1 runs).

    Args:
        candidate: The choices.
        episodes: Episodes per planner and prior (the score is their mean).

    Returns:
        A record: the candidate, per (planner, prior) mean V t_max / t_all and per-episode
        values, the 16 relative errors (order: planner, prior, t_max then t_all),
        ``worst_relative_error``, ``mean_relative_error``, ``objective`` (the worst),
        the trees' stop reasons, mean observations and path length, and the wall time.
    """
    from stipp_planner.experiments.runner import EpisodeTask, compute_episode, scenario_world
    from stipp_planner.experiments.suites import Setting

    tic = time.perf_counter()
    sc = _base_scenario()
    bounds = tuple(float(b) for b in scenario_world(sc.name).bounds)
    sc = dataclasses.replace(sc, config=candidate_config(candidate, sc.config, bounds))
    cells: list[dict[str, Any]] = []
    rel: list[float] = []
    reasons: dict[str, int] = {}
    n_obs: list[float] = []
    lengths: list[float] = []
    for planner in PLANNERS:
        for ls, lt in PRIORS:
            vt, va = [], []
            for ep in range(episodes):
                task = EpisodeTask(suite="planner-calibration", scenario=sc,
                                   setting=Setting(ls, lt), planner=planner, episode=ep,
                                   seed=SEED, detail_path="")
                row, _ = compute_episode(task)
                vt.append(float(row["variance_t_max"]))
                va.append(float(row["variance_all"]))
                n_obs.append(float(row["n_observations"]))
                lengths.append(float(row["path_length"]))
                for item in filter(None, str(row["stop_reasons"]).split(";")):
                    name, count = item.rsplit(":", 1)
                    reasons[name] = reasons.get(name, 0) + int(count)
            mt, ma = sum(vt) / len(vt), sum(va) / len(va)
            paper = PAPER_V[(planner, ls, lt)]
            r = [(mt - paper[0]) / paper[0], (ma - paper[1]) / paper[1]]
            rel += r
            cells.append({"planner": planner, "prior": [ls, lt], "v_t_max": mt, "v_all": ma,
                          "paper": list(paper), "relative_error": r,
                          "episodes_v_t_max": vt, "episodes_v_all": va})
    worst = max(abs(r) for r in rel)
    mean = sum(abs(r) for r in rel) / len(rel)
    return {"key": candidate.key(), "candidate": candidate.to_mapping(), "episodes": episodes,
            "cells": cells, "relative_error": rel, "worst_relative_error": worst,
            "mean_relative_error": mean, "objective": worst, "stop_reasons": reasons,
            "mean_observations": sum(n_obs) / len(n_obs),
            "mean_path_length": sum(lengths) / len(lengths),
            "wall_s": round(time.perf_counter() - tic, 2)}


def grid_candidates(grid: dict[str, Sequence[Any]]) -> list[GeometryCandidate]:
    """The product of ``grid`` in its axes' order (the last axis varies fastest).

    Raises:
        ConfigError: If the grid misses an axis, names an unknown one, or has an empty axis.
    """
    names = [f.name for f in dataclasses.fields(GeometryCandidate)]
    if sorted(grid) != sorted(names) or any(not list(v) for v in grid.values()):
        raise ConfigError(f"grid must give values for each of {names}, got {grid}")
    order = list(grid)
    out = []
    for values in itertools.product(*(grid[a] for a in order)):
        doc = dict(zip(order, values, strict=True))
        doc["votes"] = tuple(float(v) for v in doc["votes"])
        out.append(GeometryCandidate(**doc))
    return out


def _setup_id(episodes: int) -> str:
    from stipp_planner.experiments.suites import _fingerprint_config

    # The fields a candidate sets are fixed here, so freezing a choice into the protocol
    # (which changes them in the base) keeps the records scored before it.
    base = _base_scenario().config.replace(
        planning_horizon=30.0, start=None, path_length_fraction=0.4, path_similarity=0.6,
        variance_threshold=PAPER_V_THRESHOLD)
    doc = {"base": _fingerprint_config(base), "episodes": episodes,
           "seed": SEED, "planners": list(PLANNERS),
           "targets": {f"{k[0]},{k[1]:g},{k[2]:g}": list(v) for k, v in PAPER_V.items()}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_planner_calibration(
    out_dir: Path | str,
    *,
    grid: dict[str, Sequence[Any]] | None = None,
    episodes: int = EPISODES,
    max_minutes: float | None = None,
    workers: int = 1,
    scorer: Callable[[GeometryCandidate, int], dict[str, Any]] | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Score (or resume scoring) every candidate of ``grid`` into ``out_dir``.

    Args:
        out_dir: Directory of ``planner_calibration.jsonl``, ``.json`` and ``.md`` (created).
        grid: Axis -> values (every field of :class:`GeometryCandidate`); ``None``:
            :data:`GRID`.
        episodes: Episodes per planner and prior.
        max_minutes: Start no candidate after this wall time [min] (what is scored is kept;
            a rerun resumes); ``None``: no cap.
        workers: Candidates scored at once (processes; 1 = this process, its torch limited
            to one thread when the real scorer runs).
        scorer: Scores a candidate (tests pass a cheap one); ``None``: :func:`score_candidate`.
        log: Progress lines (e.g. ``print``); ``None``: silent.

    Returns:
        The summary written to ``planner_calibration.json``; ``complete`` says whether every
        candidate of the grid is scored, and only then is ``choice`` set (``frozen``).

    Raises:
        ConfigError: On a bad grid, ``episodes < 1`` or ``workers < 1``.
    """
    from stipp_planner.experiments.provenance import run_metadata

    tic = time.perf_counter()
    if episodes < 1 or workers < 1:
        raise ConfigError(f"episodes and workers must be >= 1, got {episodes}, {workers}")
    grid = dict(GRID if grid is None else grid)
    cands = grid_candidates(grid)
    say = log or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "planner_calibration.jsonl"
    sid = _setup_id(episodes)
    records = read_records(path, "setup_id", sid)
    done = {r["key"] for r in records}
    todo = [c for c in cands if c.key() not in done]
    say(f"{len(todo)} of {len(cands)} candidates to score ({len(records)} records reused)")
    meta = run_metadata()
    score = scorer or score_candidate
    if scorer is None and workers == 1 and todo:
        worker_init()
    computed = 0
    for cand, rec in score_in_turn(
            todo, score, (episodes,), workers=workers,
            out_of_time=lambda: max_minutes is not None and (
                time.perf_counter() - tic) / 60.0 >= max_minutes):
        rec = {**rec, "setup_id": sid, **meta, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        append_record(path, rec)
        records.append(rec)
        done.add(cand.key())
        computed += 1
        say(f"  {cand.key()}: worst {rec['worst_relative_error']:.1%}, mean "
            f"{rec['mean_relative_error']:.1%} ({rec['wall_s']:.0f} s)")
    summary = _summary(records, cands, grid, episodes, sid, computed, meta,
                       time.perf_counter() - tic)
    (out / "planner_calibration.json").write_text(json.dumps(summary, indent=1) + "\n",
                                                  encoding="utf-8")
    (out / "planner_calibration.md").write_text(_markdown(summary, records),
                                                encoding="utf-8")
    return summary


def paper_protocol_candidate() -> GeometryCandidate:
    """The ``paper`` protocol's current choices as a candidate."""
    cfg = _base_scenario().config
    return GeometryCandidate(
        v_rule="outputscale", planning_horizon=cfg.planning_horizon,
        start="centre" if cfg.start is None else "corner",
        votes=(cfg.path_length_fraction, cfg.path_similarity))


def _rank(r: dict[str, Any], current: dict[str, Any]) -> tuple[float, float, int, str]:
    # Equal scores (several axes leave the samples exactly unchanged) go to the candidate
    # with the fewest changes from the protocol's current choices.
    changed = sum(r["candidate"][k] != v for k, v in current.items())
    return (r["worst_relative_error"], r["mean_relative_error"], changed, r["key"])


def _summary(records: list[dict[str, Any]], cands: list[GeometryCandidate],
             grid: dict[str, Sequence[Any]], episodes: int, sid: str, computed: int,
             meta: dict[str, Any], wall: float) -> dict[str, Any]:
    keys = {c.key() for c in cands}
    current = paper_protocol_candidate()
    now = current.to_mapping()
    mine = sorted((r for r in records if r["key"] in keys), key=lambda r: _rank(r, now))
    complete = len({r["key"] for r in mine}) == len(keys)
    best = mine[0] if mine else None
    return {
        "setup_id": sid, "objective": "worst relative error of the 16 V values (ties: the "
        "mean relative error, then the fewest changes from the paper protocol's choices)",
        "targets": {f"{k[0]} ({k[1]:g}, {k[2]:g})": list(v) for k, v in PAPER_V.items()},
        "grid": {k: [list(v) if isinstance(v, tuple) else v for v in vals]
                 for k, vals in grid.items()},
        "episodes": episodes, "seed": SEED, "candidates": len(keys), "scored": len(mine),
        "complete": complete, "computed_now": computed, "wall_s_now": round(wall, 1),
        "paper_protocol_now": current.key(),
        "paper_protocol_score": next((r for r in mine if r["key"] == current.key()), None),
        "best": best, "frozen": complete,
        "choice": best["candidate"] if complete and best else None,
        "ranking": [{"key": r["key"], "worst_relative_error": r["worst_relative_error"],
                     "mean_relative_error": r["mean_relative_error"]} for r in mine],
        "outside_grid": sorted({r["key"] for r in records} - keys),
        "last_run": meta,
    }


def _markdown_row(r: dict[str, Any]) -> str:
    c = r["candidate"]
    cells = [f"{x['v_t_max']:.3f} / {x['v_all']:.3f}" for x in r["cells"]]
    stops = ", ".join(f"{k} {v}" for k, v in sorted(r["stop_reasons"].items()))
    return (f"| {c['v_rule']} | {c['planning_horizon']:g} | {c['start']} | "
            f"{c['votes'][0]:g} / {c['votes'][1]:g} | "
            f"{r['worst_relative_error']:.1%} | {r['mean_relative_error']:.1%} | "
            + " | ".join(cells) + f" | {stops} | {r['wall_s']:.0f} |")


def _markdown(summary: dict[str, Any], records: list[dict[str, Any]]) -> str:
    head = ("complete: the choice is frozen" if summary["complete"] else
            f"PARTIAL: {summary['scored']} of {summary['candidates']} candidates scored; "
            "no choice is frozen until the whole grid is")
    header = [
        "| v_rule | horizon | start | votes | worst rel. | mean rel. | "
        + " | ".join(f"{p} ({ls:g},{lt:g})" for p in PLANNERS for ls, lt in PRIORS)
        + " | stops | wall [s] |",
        "|---|---:|---|---|---:|---:|" + "---:|" * (len(PLANNERS) * len(PRIORS)) + "---|---:|",
    ]
    lines = [
        "# Planner geometry calibrated on V (issue 30, item 2)", "",
        f"**{head}.** Objective: {summary['objective']}, against the paper's Table 1 "
        f"(IIG and IIG-ST, four priors, V t_max and t_all); {summary['episodes']} episodes "
        f"per planner and prior (seed {summary['seed']}), the `paper` protocol otherwise.", "",
        "Grid: " + "; ".join(f"{k} {v}" for k, v in summary["grid"].items())
        + f". The `paper` protocol now: `{summary['paper_protocol_now']}`.", "",
        *header,
    ]
    scored = {r["key"]: r for r in records}
    lines += [_markdown_row(scored[item["key"]]) for item in summary["ranking"]]
    outside = summary.get("outside_grid", [])
    if outside:
        lines += ["", f"Scored by an earlier, wider grid and kept ({len(outside)}; not ranked):",
                  "", *header, *(_markdown_row(scored[k]) for k in outside)]
    lines += ["", "Paper: " + ", ".join(f"{k} {v[0]:.3f} / {v[1]:.3f}"
                                        for k, v in summary["targets"].items()) + "."]
    return "\n".join(lines) + "\n"

