"""Fleet experiment: 1, 2 and 4 vehicles, coordinated vs independent IIG-ST vs split coverage.

Multi-robot extension of Booth & Carpin's Sec. "Experimental setting" (issue 17, "Experiments"):
the advection-diffusion scenario under the (30, 20) prior, every vehicle with the single
vehicle's speed, sampling interval and budgets. The planners run the Table 1 protocol
(:func:`~stipp_planner.experiments.suites.advection_scenario`, ``paper`` by default: outputscale
ln 2, ``rrt`` steer, 200 iterations per call in batches of 16), so a one-vehicle row is a Table 1
IIG-ST episode in all but the start. Methods per fleet size N:

* ``IIG-ST seq``: sequential greedy coordination (the other vehicles' plans as pending
  observations, 5 % of the side as separation; :mod:`~stipp_planner.simulation.fleet`);
* ``IIG-ST ind``: independent planners on the shared map (the baseline; N > 1 only);
* ``circle split``: the circle pattern with the single vehicle's budgets, vehicle ``i`` started
  ``i / N`` of a tour further along (:mod:`~stipp_planner.planning.fleet_coverage`).

Episodes are paired: episode ``e`` uses seed ``e`` for every method and N. Metrics on the
paper's 25 x 25 x 50 evaluation grid with the protocol's kernel
(:func:`~stipp_planner.simulation.raster_survey.map_metrics`): RMSE at t_max and over all times,
mean variance at t_max, and the duplication measure (mean distance between simultaneous
samples of different vehicles, :mod:`~stipp_planner.evaluation.duplication`; larger means
less duplication).

Outputs under ``--out``: ``rows.jsonl`` (one line per finished survey, so a rerun resumes),
``episodes.csv``, ``table.md`` (means with 95 % Student-t intervals), ``statistics.md``
(paired differences with Wilcoxon p: coordinated minus independent at each N, and each
method's N vehicles minus its one vehicle) and ``fleet.png``.

Usage::

    experiments fleet --quick [--out DIR]                  # 1 episode, small trees (smoke run)
    experiments fleet [--episodes 20] [--workers 2] [--out DIR]   # the full suite

``--quick`` plans on an 8 x 8 x 11 grid with 20 iterations per tree (a smoke run of the whole
pipeline, not a result). The wall-time cap is the protocol's safety net, which does not bind:
the iteration cap sets the trees, so the results do not depend on the machine's load.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["METHODS", "fleet_configs", "main", "run_suite", "summarise"]

#: (label, planner, coordination).
METHODS: tuple[tuple[str, str, str], ...] = (
    ("IIG-ST seq", "IIG-ST", "sequential"),
    ("IIG-ST ind", "IIG-ST", "independent"),
    ("circle split", "circle", "sequential"),
)
#: Columns of ``episodes.csv``.
COLUMNS: tuple[str, ...] = ("robots", "method", "episode", "rmse_t_max", "rmse_all",
                            "mean_variance_t_max", "duplication", "n_samples", "path_length",
                            "mean_plan_wall_s", "wall_s")
_METRICS: tuple[tuple[str, str], ...] = (("rmse_t_max", "RMSE t_max"), ("rmse_all", "RMSE t_all"),
                                         ("duplication", "simultaneous distance [map units]"))


def fleet_configs(protocol: str, *, quick: bool) -> tuple[Any, Any]:
    """The planning and the evaluation configs (the protocol's advection scenario at (30, 20)).

    Returns:
        ``(plan_config, evaluation_config)``; they differ only under ``quick`` (a smaller
        planning grid and tree).
    """
    from stipp_planner.experiments.suites import Setting, advection_scenario

    scenario = advection_scenario(protocol=protocol)
    evaluation = scenario.config_for(Setting(30.0, 20.0))
    plan = evaluation
    if quick:
        plan = plan.replace(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=20,
                            bound_lattice=4)
    return plan, evaluation


def _jobs(episodes: int, robots: Sequence[int]) -> list[tuple[int, str, str, str, int]]:
    out = []
    for n in robots:
        for label, planner, coordination in METHODS:
            if n == 1 and coordination == "independent":
                continue  # one vehicle: nothing to coordinate
            out.extend((n, label, planner, coordination, e) for e in range(episodes))
    return out


_FIELD: list[Any] = []  # the ground truth, simulated once per process


def _one(job: tuple[int, str, str, str, int], protocol: str, quick: bool) -> dict[str, Any]:
    """One survey of the fleet and its row."""
    from stipp_field_sim.advection_diffusion import simulate
    from stipp_planner.simulation.fleet_survey import run_fleet
    from stipp_planner.simulation.raster_survey import map_metrics

    n, label, planner, coordination, e = job
    if not _FIELD:
        _FIELD.append(simulate())
    field_ = _FIELD[0]
    plan_cfg, evaluation = fleet_configs(protocol, quick=quick)
    tic = time.perf_counter()
    res, metrics = run_fleet(planner, plan_cfg, e, n, coordination=coordination, field_=field_)
    m = map_metrics(res.as_survey_result(), field_, evaluation)
    walls = [w for r in res.rounds for w in r.vehicle_wall_times if np.isfinite(w)]
    dup = metrics["mean_simultaneous_distance"]
    return {
        "robots": n, "method": label, "episode": e,
        "rmse_t_max": m["rmse_t_max"], "rmse_all": m["rmse_all"],
        "mean_variance_t_max": m["mean_variance_t_max"],
        "duplication": None if dup is None or not math.isfinite(dup) else float(dup),
        "n_samples": res.n_observations, "path_length": res.path_length,
        "mean_plan_wall_s": float(np.mean(walls)) if walls else None,
        "wall_s": time.perf_counter() - tic,
    }


def _key(row: dict[str, Any]) -> tuple[int, str, int]:
    return int(row["robots"]), str(row["method"]), int(row["episode"])


def read_rows(out: Path) -> list[dict[str, Any]]:
    """The finished surveys of ``out/rows.jsonl`` (the last row of a key wins)."""
    path = out / "rows.jsonl"
    if not path.exists():
        return []
    rows: dict[tuple[int, str, int], dict[str, Any]] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            row = json.loads(line)
            rows[_key(row)] = row
    return list(rows.values())


def run_suite(out: Path, episodes: int, robots: Sequence[int], *, protocol: str = "paper",
              quick: bool = False, workers: int = 1) -> list[dict[str, Any]]:
    """Run every (N, method, episode) not yet in ``out/rows.jsonl``; return all rows.

    Args:
        out: Output directory (created).
        episodes: Paired episodes per (N, method).
        robots: Fleet sizes.
        protocol: ``paper`` or ``legacy`` (:data:`~stipp_planner.experiments.suites.PROTOCOLS`).
        quick: Small planning grid and trees (smoke run).
        workers: Worker processes (1: in this process).
    """
    out.mkdir(parents=True, exist_ok=True)
    done = {_key(r) for r in read_rows(out)}
    todo = [j for j in _jobs(episodes, robots) if (j[0], j[1], j[4]) not in done]
    with (out / "rows.jsonl").open("a", encoding="utf-8") as sink:
        def keep(row: dict[str, Any]) -> None:
            sink.write(json.dumps(row) + "\n")
            sink.flush()
            print(f"  N={row['robots']} {row['method']} episode {row['episode']}: RMSE t_max "
                  f"{row['rmse_t_max']:.4f} ({row['wall_s']:.0f} s)", flush=True)

        if workers <= 1:
            for job in todo:
                keep(_one(job, protocol, quick))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(_one, job, protocol, quick) for job in todo]
                for f in as_completed(futures):
                    keep(f.result())
    return sorted(read_rows(out), key=lambda r: (r["robots"], _method_index(r["method"]),
                                                 r["episode"]))


def _method_index(label: str) -> int:
    return [m[0] for m in METHODS].index(label)


def _values(rows: list[dict[str, Any]], n: int, method: str, key: str) -> dict[int, float]:
    return {int(r["episode"]): float(r[key]) for r in rows
            if r["robots"] == n and r["method"] == method and r[key] is not None}


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % Student-t interval (nan for fewer than 2)."""
    from stipp_planner.experiments.statistics import t_half_width

    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    return float(x.mean()), t_half_width(x)


def _cells(rows: list[dict[str, Any]]) -> list[tuple[int, str]]:
    return sorted({(int(r["robots"]), str(r["method"])) for r in rows},
                  key=lambda k: (k[0], _method_index(k[1])))


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of means (95 % intervals) per (N, method)."""
    out = ["| N | method | episodes | RMSE t_max | RMSE t_all | mean var t_max | "
           "simultaneous distance [map units] (larger: less duplication) | samples (fleet) | "
           "path length per vehicle | plan wall [s] |",
           "|---|---|---|---|---|---|---|---|---|---|"]

    def cell(vals: Sequence[float], spec: str) -> str:
        mean, half = _mean_ci(vals)
        if math.isnan(mean):
            return "–"
        return f"{mean:{spec}}" + ("" if math.isnan(half) else f" ± {half:{spec}}")

    for n, method in _cells(rows):
        rs = [r for r in rows if r["robots"] == n and r["method"] == method]

        def col(key: str, rs: list[dict[str, Any]] = rs) -> list[float]:
            return [float(r[key]) for r in rs if r[key] is not None]

        per_vehicle = [v / n for v in col("path_length")]
        out.append(f"| {n} | {method} | {len(rs)} | {cell(col('rmse_t_max'), '.4f')} | "
                   f"{cell(col('rmse_all'), '.4f')} | {cell(col('mean_variance_t_max'), '.4f')}"
                   f" | {cell(col('duplication'), '.1f')} | {cell(col('n_samples'), '.1f')} | "
                   f"{cell(per_vehicle, '.0f')} | {cell(col('mean_plan_wall_s'), '.2f')} |")
    return "\n".join(out)


def _paired(rows: list[dict[str, Any]], a: tuple[int, str], b: tuple[int, str],
            key: str) -> dict[str, Any] | None:
    from stipp_planner.experiments.statistics import paired_test

    va, vb = _values(rows, *a, key), _values(rows, *b, key)
    common = sorted(set(va) & set(vb))
    if len(common) < 2:
        return None
    r = paired_test([va[e] for e in common], [vb[e] for e in common],
                    rng=np.random.default_rng(0))
    return {"a": a, "b": b, "metric": key, "n": r.n, "mean_diff": r.mean_diff,
            "low": r.t_low, "high": r.t_high, "p": r.p_value, "a_better": r.a_better}


def comparisons(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Paired differences: seq - ind at each N > 1; each method's N - its N = 1 row."""
    cells = set(_cells(rows))
    pairs = []
    for n in sorted({c[0] for c in cells}):
        if (n, "IIG-ST seq") in cells and (n, "IIG-ST ind") in cells:
            pairs.append(((n, "IIG-ST seq"), (n, "IIG-ST ind")))
    for n, method in sorted(cells):
        base = "IIG-ST seq" if method == "IIG-ST ind" else method
        if n > 1 and (1, base) in cells:
            pairs.append(((n, method), (1, base)))
    out = []
    for a, b in pairs:
        for key, _ in _METRICS:
            r = _paired(rows, a, b, key)
            if r is not None:
                out.append(r)
    return out


def statistics_markdown(stats: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`comparisons`."""
    out = ["| a | b | metric | pairs | mean a - b | 95 % interval | Wilcoxon p | a lower |",
           "|---|---|---|---|---|---|---|---|"]
    labels = dict(_METRICS)
    for s in stats:
        out.append(f"| N={s['a'][0]} {s['a'][1]} | N={s['b'][0]} {s['b'][1]} | "
                   f"{labels[s['metric']]} | {s['n']} | {s['mean_diff']:+.4f} | "
                   f"[{s['low']:+.4f}, {s['high']:+.4f}] | {s['p']:.3g} | "
                   f"{s['a_better']}/{s['n']} |")
    return "\n".join(out)


def figure(rows: list[dict[str, Any]], path: Path) -> Path:
    """RMSE t_max, RMSE t_all and duplication against N, one line per method (95 % bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, (key, label) in zip(axes, _METRICS, strict=True):
        for method, _, _ in METHODS:
            ns = sorted({int(r["robots"]) for r in rows if r["method"] == method})
            stats = [_mean_ci(list(_values(rows, n, method, key).values())) for n in ns]
            keep = [(n, m, h) for n, (m, h) in zip(ns, stats, strict=True) if not math.isnan(m)]
            if not keep:
                continue
            xs, ms, hs = zip(*keep, strict=True)
            ax.errorbar(xs, ms, yerr=[0.0 if math.isnan(h) else h for h in hs], marker="o",
                        capsize=3, label=method)
        ax.set_xlabel("vehicles N")
        ax.set_ylabel(label)
        ax.set_xticks(sorted({int(r["robots"]) for r in rows}))
    axes[0].legend()
    fig.suptitle("Fleet surveys of the advection field, (l_s, l_t) = (30, 20): mean, 95 % "
                 "interval")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def summarise(out: Path, rows: list[dict[str, Any]], *, figures: bool = True) -> str:
    """Write ``episodes.csv``, ``table.md``, ``statistics.md`` and ``fleet.png``.

    Returns:
        The table and the statistics as markdown.
    """
    with (out / "episodes.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in COLUMNS})
    text = table(rows)
    stats = statistics_markdown(comparisons(rows))
    (out / "table.md").write_text(text + "\n", encoding="utf-8")
    (out / "statistics.md").write_text(stats + "\n", encoding="utf-8")
    if figures:
        figure(rows, out / "fleet.png")
    return text + "\n\n" + stats


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (``experiments fleet`` and ``python -m ...fleet_suite``)."""
    import argparse

    from stipp_planner.errors import StippError

    p = argparse.ArgumentParser(prog="experiments fleet", description=__doc__.splitlines()[0])
    add_arguments(p)
    try:
        return run_from_args(p.parse_args(argv))
    except StippError as exc:
        print(f"experiments fleet: error: {exc}", file=sys.stderr)
        return 2


def add_arguments(p: Any) -> None:
    """The fleet suite's options (shared by ``main`` and the ``experiments`` CLI)."""
    from stipp_planner.experiments.suites import PROTOCOLS

    p.add_argument("--episodes", type=int, default=None,
                   help="paired episodes per (N, method) (default 20; quick 1)")
    p.add_argument("--robots", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--protocol", choices=PROTOCOLS, default="paper",
                   help="planner protocol (default paper, as Table 1)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--quick", action="store_true",
                   help="8 x 8 x 11 planning grid, 20 iterations, 1 episode unless "
                        "--episodes (smoke run)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default results/fleet[-quick])")


def run_from_args(args: Any) -> int:
    """Run the suite from parsed :func:`add_arguments` options and print its tables."""
    from stipp_planner.errors import InvalidInputError

    episodes = args.episodes if args.episodes is not None else (1 if args.quick else 20)
    if episodes < 1 or args.workers < 1 or any(n < 1 for n in args.robots):
        raise InvalidInputError("--episodes, --workers and --robots must be >= 1")
    out = args.out or Path("results/fleet-quick" if args.quick else "results/fleet")
    tic = time.perf_counter()
    rows = run_suite(out, episodes, args.robots, protocol=args.protocol, quick=args.quick,
                     workers=args.workers)
    text = summarise(out, rows, figures=not args.no_figures)
    sys.stdout.write(text + f"\n\n{len(rows)} surveys; {time.perf_counter() - tic:.0f} s; "
                     f"written to {out}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
