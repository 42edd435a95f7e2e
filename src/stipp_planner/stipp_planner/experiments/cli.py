"""``experiments``: run a named suite of Booth & Carpin's Sec. IV and report it.

Usage::

    experiments run SUITE [--protocol {paper,legacy}] [--episodes N] [--workers N]
                          [--max-wall-time S] [--out DIR]
                          [--world CALIBRATION.json] [--world-seeds S ...]
                          [--engine {process,dask}] [--address ADDR] [--no-report]
                          [--no-progress]
    experiments report DIR [--no-figures]
    experiments tree-budget [--quick] [--episodes N] [--budgets B ...] [--settings LS:LT ...]
    experiments time-awareness [--axes A ...] [--episodes N] [--workers N] [--out DIR]
    experiments gain-vs-error DIR SUITE [--world CALIBRATION.json] [--world-seeds S ...]
                            [--workers N] [--out DIR]
    experiments mean-sensitivity --run DIR [--out DIR]
    experiments fleet [--quick] [--episodes N] [--robots N ...] [--protocol P] [--workers N]
                      [--out DIR]
    experiments calibrate-world [--out DIR] [--max-minutes M] [--workers N] [--quick]
    experiments calibrate-planner [--out DIR] [--max-minutes M] [--workers N] [--episodes N]
                                  [--quick]
    experiments list

``SUITE`` is ``table1-advection``, ``table1-ocean``, ``table1`` (both halves), ``table1-quick``
(both halves, 3 episodes), ``quick``, or a suite file (YAML) that names a NetCDF raster
(:mod:`stipp_planner.experiments.suite_file`). A run writes one CSV row per episode to
``DIR/episodes.csv`` as episodes finish, resumes from it when restarted (Ctrl-C stops it
cleanly: exit 130), and then writes the tables (mean (std)), the paired statistics and the
figures (see :mod:`stipp_planner.experiments.report`). The default ``DIR`` is
``results/SUITE``. ``--engine dask --address ADDR`` runs the episodes on the workers of a
running Dask scheduler instead of a local process pool (``docs/guide.md``, "Running a suite on a
cluster"). ``tree-budget`` runs the tree-budget sensitivity study
(:mod:`stipp_planner.experiments.tree_budget`); ``time-awareness`` moves the field's speed, the
mission's length and the domain's size (:mod:`stipp_planner.experiments.time_awareness`).
``mean-sensitivity`` rescores a finished run's
final maps with a constant prior mean from each episode's samples
(:mod:`stipp_planner.experiments.mean_sensitivity`). ``fleet`` compares fleets of 1, 2 and 4
vehicles (:mod:`stipp_planner.experiments.fleet_suite`). ``calibrate-world`` searches the
advection world's free parameters against the paper's coverage row, resumably
(:mod:`stipp_planner.experiments.world_calibration`). ``calibrate-planner`` sweeps the informed
planners' unstated geometry against the paper's 16 V values, resumably
(:mod:`stipp_planner.experiments.planner_calibration`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from stipp_planner.errors import ConfigError as StippConfigError
from stipp_planner.errors import StippError
from stipp_planner.experiments import fleet_suite
from stipp_planner.experiments.suites import PROTOCOLS, SUITE_NAMES, get_suite

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="experiments",
        description="Reproduce Table 1 and Figures 2-4 of Booth & Carpin (IIG-ST).",
    )
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run (or resume) a suite, then write its report")
    run.add_argument("suite", help=f"suite name ({', '.join(SUITE_NAMES)}) or a suite file "
                     "(YAML) naming your own NetCDF raster (see experiments.suite_file)")
    run.add_argument("--protocol", choices=PROTOCOLS, default=None,
                     help="protocol of a named suite (default: paper for the table1 suites, "
                          "legacy for quick; see experiments.suites)")
    run.add_argument("--episodes", type=int, default=None,
                     help="episodes per setting and informed planner (default: the suite's)")
    run.add_argument("--workers", type=int, default=None,
                     help="worker processes of the process engine (default: the available cores; "
                          "1 = in-process)")
    run.add_argument("--max-wall-time", type=float, default=None, metavar="S",
                     help="wall-time cap per planning call [s] (default: the suite's, 1 s); a "
                          "large one leaves only the iteration caps, so results do not depend "
                          "on the machine's load")
    run.add_argument("--out", type=Path, default=None,
                     help="output directory (default: results/SUITE)")
    run.add_argument("--engine", choices=("process", "dask"), default="process",
                     help="where episodes run: 'process' (this machine, default) or 'dask' (the "
                          "workers of a running Dask scheduler, see --address)")
    run.add_argument("--address", default=None, metavar="ADDR",
                     help="Dask scheduler address for --engine dask, e.g. tcp://10.0.0.5:8786")
    run.add_argument("--world", type=Path, default=None, metavar="CALIBRATION.json",
                     help="run the advection scenario on the world chosen in this calibration "
                          "file (experiments calibrate-world); default: the paper's world")
    run.add_argument("--world-seeds", type=int, nargs="+", default=None, metavar="S",
                     help="seeds of the advection worlds: episode i runs on world "
                          "S[i %% len(S)], every planner of it on the same one")
    run.add_argument("--planners", nargs="+", default=None, metavar="P",
                     help="informed planners to run (default: the suite's; any of "
                          "IIG-ST, IIG, IIG-ST-adaptive, IIG-adaptive)")
    run.add_argument("--no-report", action="store_true", help="skip tables and figures")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep = sub.add_parser("report", help="write tables, statistics and figures of a run")
    rep.add_argument("dir", type=Path, help="run directory (with episodes.csv)")
    rep.add_argument("--no-figures", action="store_true", help="tables and statistics only")
    ta = sub.add_parser("time-awareness", help="IIG-ST vs IIG as the field changes faster, "
                        "the mission lasts longer and the domain grows (calibrated world; see "
                        "experiments.time_awareness)")
    ta.add_argument("--axes", nargs="+", default=None, choices=["temporal", "mission", "domain"],
                    help="axes to run (default all three)")
    ta.add_argument("--episodes", type=int, default=20,
                    help="paired episodes per point (default 20: 5 worlds x 4)")
    ta.add_argument("--world", type=Path,
                    default=Path("docs") / "results_table1" / "world-calibration" /
                    "calibration.json", help="the world calibration file (default: "
                    "docs/results_table1/world-calibration/calibration.json)")
    ta.add_argument("--workers", type=int, default=None,
                    help="worker processes (default: the available cores)")
    ta.add_argument("--out", type=Path,
                    default=Path("docs") / "results_table1" / "time-awareness",
                    help="output directory (default: docs/results_table1/time-awareness)")
    ta.add_argument("--no-progress", action="store_true", help="no progress bar")
    gv = sub.add_parser("gain-vs-error", help="each plan's information gain against the map "
                        "improvement it realised, from a finished run (see "
                        "experiments.gain_vs_error)")
    gv.add_argument("dir", type=Path, help="the run directory")
    gv.add_argument("suite", help="the suite it ran (as given to 'run')")
    gv.add_argument("--world", type=Path, default=None, metavar="CALIBRATION.json",
                    help="the world file the run was given")
    gv.add_argument("--world-seeds", type=int, nargs="+", default=None, metavar="S",
                    help="the world seeds the run was given")
    gv.add_argument("--settings", nargs="+", default=None, metavar="KEY",
                    help="setting keys to include, e.g. ls30-lt20 (default all)")
    tb = sub.add_parser("tree-budget", help="IIG-ST vs IIG against the tree budget "
                        "(paper protocol; see experiments.tree_budget)")
    tb.add_argument("--quick", action="store_true",
                    help="budgets 50, 200, 1000 at (30, 20) only, 3 episodes")
    tb.add_argument("--episodes", type=int, default=None,
                    help="paired episodes per budget, setting and planner (default 20; quick 3)")
    tb.add_argument("--budgets", type=int, nargs="+", default=None, metavar="B",
                    help="tree budgets [iterations per planning call] (default 50 200 1000 "
                         "4000)")
    tb.add_argument("--settings", nargs="+", default=None, metavar="LS:LT",
                    help="(l_s, l_t) settings, e.g. 30:20 (default 30:20 30:100 100:20; "
                         "quick 30:20)")
    tb.add_argument("--workers", type=int, default=None,
                    help="worker processes (default: the available cores)")
    tb.add_argument("--out", type=Path, default=None,
                    help="output directory (default: results/tree-budget[-quick])")
    tb.add_argument("--no-progress", action="store_true", help="no progress bar")
    ms = sub.add_parser("mean-sensitivity", help="rescore a run's final maps with zero and "
                        "sample-mean prior means (see experiments.mean_sensitivity)")
    ms.add_argument("--run", type=Path, required=True,
                    help="run directory (suite.json, episodes.csv, episodes/)")
    ms.add_argument("--out", type=Path, default=None,
                    help="output directory (default: the run directory)")
    fl = sub.add_parser("fleet", help="1, 2 and 4 vehicles: coordinated vs independent IIG-ST vs "
                        "split coverage (see experiments.fleet_suite)")
    fleet_suite.add_arguments(fl)
    ls = sub.add_parser("leg-sensing", help="vehicles sensing along their legs: IIG-ST "
                        "along_legs vs IIG-ST nodes vs IIG along_legs (see "
                        "experiments.leg_sensing)")
    ls.add_argument("--out", type=Path, default=Path("results") / "leg-sensing",
                    help="output directory (default: results/leg-sensing)")
    ls.add_argument("--episodes", type=int, default=20, help="paired episodes per arm")
    ls.add_argument("--scenarios", nargs="+", default=["advection", "ocean"],
                    choices=("advection", "ocean"))
    ls.add_argument("--rate", type=float, default=1.0,
                    help="readings per survey time unit of every vehicle (default 1)")
    ls.add_argument("--max-wall-time", type=float, default=60.0,
                    help="wall-time cap of a planning call [s] (default 60: not binding)")
    ls.add_argument("--quick", action="store_true", help="the suites' reduced scenarios")
    cw = _search_parser(sub, "calibrate-world", "world-calibration",
                        "fit the advection world's free parameters to the paper's coverage row, "
                        "coarse to fine, resumable (see experiments.world_calibration)")
    cw.add_argument("--fine-stages", type=int, default=None,
                    help="refinement stages after the coarse grid (default 2; quick 1)")
    cw.add_argument("--confirm-top", type=int, default=None,
                    help="the search's best candidates scored again on the five worlds of "
                         "Table 1 (default 3; quick 1)")
    cp = _search_parser(sub, "calibrate-planner", "planner-calibration",
                        "sweep the informed planners' unstated geometry against the paper's V "
                        "values, resumable (see experiments.planner_calibration)")
    cp.add_argument("--episodes", type=int, default=None,
                    help="episodes per planner and prior (default 3)")
    sub.add_parser("list", help="list the suites and their settings")
    return p


def _search_parser(sub: Any, name: str, out_dir: str, about: str) -> argparse.ArgumentParser:
    """A resumable search's subcommand with the options every search shares."""
    sp = sub.add_parser(name, help=about)
    default = Path("docs") / "results_table1" / out_dir
    sp.add_argument("--out", type=Path, default=default,
                    help=f"directory of the calibration file (default: {default})")
    sp.add_argument("--max-minutes", type=float, default=55.0,
                    help="start no candidate after this wall time [min] (default 55); run "
                         "again to resume")
    sp.add_argument("--workers", type=int, default=1, help="candidates scored at once")
    sp.add_argument("--quick", action="store_true", help="a two-candidate grid (smoke run)")
    return sp


def _resumable(args: argparse.Namespace, search: Callable[[], dict[str, Any]]) -> \
        dict[str, Any] | None:
    """Run ``search``; on Ctrl-C say how to resume and return None."""
    if args.workers < 1:
        raise StippConfigError(f"--workers must be >= 1, got {args.workers}")
    try:
        return search()
    except KeyboardInterrupt:
        print(f"experiments: interrupted; run the same command again to resume ({args.out})",
              file=sys.stderr)
        return None


def _calibrate_world(args: argparse.Namespace) -> int:
    from stipp_planner.experiments import world_calibration as wc

    summary = _resumable(args, lambda: wc.run_calibration(
        args.out, grid=wc.QUICK_GRID if args.quick else None,
        fine_stages=(args.fine_stages if args.fine_stages is not None
                     else 1 if args.quick else wc.FINE_STAGES),
        confirm_top=(args.confirm_top if args.confirm_top is not None
                     else 1 if args.quick else wc.CONFIRM_TOP),
        max_minutes=args.max_minutes, workers=args.workers, log=print))
    if summary is None:
        return 130
    best = summary["best"]
    print(f"scored {summary['scored']} candidates; complete: {summary['complete']}; "
          f"best objective {best['objective'] if best else float('nan'):.3f}, "
          f"targets met: {summary['meets']}; see {args.out / 'calibration.md'}")
    return 0


def _list() -> None:
    for name in SUITE_NAMES:
        suite = get_suite(name)
        print(f"{name}: {suite.episodes} episodes x {list(suite.planners)} + coverage "
              f"({suite.protocol} protocol)")
        for sc in suite.scenarios:
            cfg = sc.config
            print(f"  {sc.name} ({sc.coverage}; {sc.length_unit}, {sc.time_unit}; "
                  f"t_max={cfg.t_max:g}, grid {cfg.grid_nx}x{cfg.grid_ny}x{cfg.grid_nt}, "
                  f"max_iterations={cfg.max_iterations}, max_nodes={cfg.max_nodes}, "
                  f"steer={cfg.steer}): "
                  + ", ".join(s.key for s in sc.settings))


def _calibrate_planner(args: argparse.Namespace) -> int:
    from stipp_planner.experiments import planner_calibration as pc

    summary = _resumable(args, lambda: pc.run_planner_calibration(
        args.out, grid=pc.QUICK_GRID if args.quick else None,
        episodes=pc.EPISODES if args.episodes is None else args.episodes,
        max_minutes=args.max_minutes, workers=args.workers, log=print))
    if summary is None:
        return 130
    best = summary["best"]
    print(f"scored {summary['scored']} of {summary['candidates']} candidates; complete: "
          f"{summary['complete']}; best worst relative error "
          f"{best['worst_relative_error'] if best else float('nan'):.1%}; see "
          f"{args.out / 'planner_calibration.md'}")
    return 0


def _time_awareness(args: argparse.Namespace) -> int:
    from stipp_planner.experiments.time_awareness import run_time_awareness

    if args.episodes < 1:
        raise StippConfigError(f"--episodes must be >= 1, got {args.episodes}")
    try:
        files = run_time_awareness(args.out, args.world, axes=args.axes,
                                   episodes=args.episodes, workers=args.workers,
                                   progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"experiments: interrupted; run the same command again to resume ({args.out})",
              file=sys.stderr)
        return 130
    print(f"wrote {len(files)} files; see {args.out / 'summary.md'}")
    return 0


def _gain_vs_error(args: argparse.Namespace) -> int:
    from stipp_planner.experiments.gain_vs_error import plan_outcomes, write_gain_vs_error

    suite = get_suite(args.suite, protocol="paper")
    if args.world is not None or args.world_seeds:
        from stipp_planner.experiments.world_calibration import calibrated_world

        suite = suite.with_world(None if args.world is None else calibrated_world(args.world),
                                 tuple(args.world_seeds or ()))
    rows = plan_outcomes(suite, args.dir, settings=args.settings)
    files = write_gain_vs_error(rows, args.dir)
    print(f"{len(rows)} plans; see {files[1]}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``experiments`` console script.

    Returns:
        0 on success, 1 if episodes failed or are missing, 2 on invalid input, 130 when a run
        is interrupted (Ctrl-C; run the same command again to resume).
    """
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            _list()
            return 0
        if args.command == "report":
            from stipp_planner.experiments.report import write_report

            files = write_report(args.dir, figures=not args.no_figures)
            print(f"wrote {len(files)} files; see {args.dir / 'summary.md'}")
            return 0
        from stipp_planner.simulation.simulated_survey import simulator_missing

        missing = simulator_missing(f"experiments {args.command}")
        if missing:
            print(f"experiments: error: {missing}", file=sys.stderr)
            return 2
        if args.command == "calibrate-world":
            return _calibrate_world(args)
        if args.command == "calibrate-planner":
            return _calibrate_planner(args)
        if args.command == "mean-sensitivity":
            from stipp_planner.experiments.mean_sensitivity import run_mean_sensitivity

            files = run_mean_sensitivity(args.run, args.out)
            print(f"wrote {len(files)} files; see {files[-1]}")
            return 0
        if args.command == "fleet":
            try:
                return fleet_suite.run_from_args(args)
            except KeyboardInterrupt:
                print("experiments: interrupted; run the same command again to resume",
                      file=sys.stderr)
                return 130
        if args.command == "leg-sensing":
            from stipp_planner.experiments.leg_sensing import run_leg_study

            try:
                summary = run_leg_study(args.out, episodes=args.episodes,
                                        scenarios=args.scenarios, rate=args.rate,
                                        quick=args.quick, max_wall_time=args.max_wall_time)
            except KeyboardInterrupt:
                print(f"experiments: interrupted; run the same command again to resume "
                      f"({args.out})", file=sys.stderr)
                return 130
            print(f"see {summary}")
            return 0
        if args.command == "gain-vs-error":
            return _gain_vs_error(args)
        if args.command == "time-awareness":
            return _time_awareness(args)
        if args.command == "tree-budget":
            from stipp_planner.experiments import tree_budget as tb

            budgets = args.budgets or (tb.QUICK_BUDGETS if args.quick else tb.BUDGETS)
            settings = tb.SETTINGS[:1] if args.quick else tb.SETTINGS
            if args.settings:
                settings = tuple(tb.parse_setting(v) for v in args.settings)
            episodes = args.episodes or (3 if args.quick else 20)
            out = args.out or Path("results") / ("tree-budget-quick" if args.quick
                                                  else "tree-budget")
            try:
                files = tb.run_tree_budget(out, budgets=budgets, settings=settings,
                                           episodes=episodes, workers=args.workers,
                                           progress=not args.no_progress)
            except KeyboardInterrupt:
                print(f"experiments: interrupted; run the same command again to resume "
                      f"({out})", file=sys.stderr)
                return 130
            print(f"wrote {len(files)} files; see {out / 'summary.md'}")
            return 0
        from stipp_planner.experiments.runner import run_suite
        from stipp_planner.experiments.suite_file import suite_from_argument

        suite = suite_from_argument(args.suite, protocol=args.protocol)
        if args.episodes is not None:
            suite = suite.with_episodes(args.episodes)
        if args.max_wall_time is not None:
            suite = suite.with_max_wall_time(args.max_wall_time)
        if args.planners:
            import dataclasses

            suite = dataclasses.replace(suite, planners=tuple(args.planners))
        if args.world is not None or args.world_seeds:
            from stipp_planner.experiments.world_calibration import calibrated_world

            suite = suite.with_world(
                None if args.world is None else calibrated_world(args.world),
                tuple(args.world_seeds or ()))
        out = args.out if args.out is not None else Path("results") / suite.name
        try:
            report = run_suite(suite, out, workers=args.workers, progress=not args.no_progress,
                               engine=args.engine, address=args.address)
        except KeyboardInterrupt:
            print(f"experiments: interrupted; finished episodes are in {out / 'episodes.csv'}: "
                  "run the same command again to resume", file=sys.stderr)
            return 130
        retried = f", {report.retried} retried" if report.retried else ""
        print(f"{suite.name}: {report.computed} computed, {report.skipped} already done, "
              f"{report.failed} failed, {report.missing} missing{retried}; {report.workers} "
              f"workers ({report.engine}); wall time {report.wall_time:.1f} s")
        if not args.no_report and (report.computed or report.skipped):
            from stipp_planner.experiments.report import write_report

            write_report(out)
            print(f"report: {out / 'summary.md'}")
        if report.failed or report.missing:
            print(f"see {out / 'errors.log'}", file=sys.stderr)
            return 1
        return 0
    except StippError as exc:
        print(f"experiments: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
