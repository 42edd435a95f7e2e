"""The main job: a full simulated survey through the ROS 2 node graph, recorded and evaluated.

Starts ``field_sim``, ``mapper``, ``planner`` and ``recorder`` as separate OS processes (as
``survey.launch.py`` does on a normal ROS 2 install) over DDS on loopback, in lockstep with
simulated time, waits for the survey to complete, closes the bag, runs ``evaluate`` on it, and
prints the metrics. Exits 0 when all of that worked, non-zero with a clear message otherwise,
and leaves no process running.

``--robots N`` (N > 1): a fleet (``docs/graph.md``, "Multi-robot surveys"): field_sim with N
vehicles in ``/robot_0 .. /robot_{N-1}``, one mapper for the fleet, a planner per vehicle in its
namespace (``--coordination sequential|independent``), the recorder on every vehicle's topics,
and ``evaluate`` on the merged samples.

Usage (through the stipp environment): ``tools/run.sh python tools/survey_demo.py [--help]``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from stipp_contract import ros_io
from stipp_planner.nodes.fleet_layout import (
    fleet_mapper_parameters,
    fleet_planner_parameters,
    robot_namespaces,
)

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "install"
#: Streams of the planner and the mapper, which the recorder must have before they are stopped.
LIVE_STREAMS = ("/waypoints", "/goal_pose", "/planner/status", "/posterior",
                "/gp/hyperparameters")
#: The same for a fleet: each vehicle's planner streams (under /robot_i) and the mapper's.
VEHICLE_LIVE_STREAMS = ("/waypoints", "/goal_pose", "/planner/status")
SHARED_LIVE_STREAMS = ("/posterior", "/gp/hyperparameters")


def as_arguments(values: dict[str, object]) -> list[str]:
    """Parameters as ``-p name:=value`` command-line arguments."""
    return [a for k, v in values.items() for a in ("-p", f"{k}:={v}")]


def exe(package: str, name: str) -> Path:
    """Where ``ros2 run <package> <name>`` finds the executable."""
    return INSTALL / package / "lib" / package / name


def params(package: str, name: str) -> Path:
    """An installed default params file."""
    return INSTALL / package / "share" / package / "config" / name


class Graph:
    """The survey's processes: started with logs under ``log_dir``, all stopped on exit."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._logs: list = []

    def start(self, name: str, argv: list[str | Path]) -> None:
        """Start one process in its own session, output to ``<log_dir>/<name>.log``."""
        log = open(self.log_dir / f"{name}.log", "wb")  # noqa: SIM115 - closed in stop_all
        self._logs.append(log)
        self.procs[name] = subprocess.Popen([str(a) for a in argv], stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)

    def check_alive(self, *names: str) -> None:
        """Raise if any of these processes has exited."""
        for name in names:
            code = self.procs[name].poll()
            if code is not None:
                raise RuntimeError(f"{name} exited early with code {code}; see "
                                   f"{self.log_dir / (name + '.log')}")

    def wait_recorded(self, topics: tuple[str, ...], timeout: float) -> None:
        """Wait until the recorder logged the first message of each topic (warn on timeout)."""
        log = self.log_dir / "recorder.log"
        end = time.monotonic() + timeout
        while True:
            text = log.read_text(errors="replace")
            missing = [t for t in topics if f"first message on {t}" not in text]
            if not missing:
                return
            self.check_alive("recorder")
            if time.monotonic() > end:
                print(f"[survey] warning: after {timeout:.0f} s the recorder still has no "
                      f"message on {', '.join(missing)}", file=sys.stderr)
                return
            time.sleep(0.2)

    def stop(self, name: str, timeout: float = 20.0) -> int:
        """Ctrl-C one process and wait; SIGKILL its group if it hangs. Returns its exit code."""
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)
        return proc.returncode

    def stop_all(self) -> None:
        """Stop every process, newest first, and close the logs."""
        for name in reversed(list(self.procs)):
            self.stop(name)
        for log in self._logs:
            log.close()


def main(argv: list[str] | None = None) -> int:
    """Run the survey; return the process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--planner", default="IIG-ST",
                        choices=["IIG-ST", "IIG", "IIG-ST-adaptive"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--bag-dir", type=Path, default=ROOT / "bags")
    parser.add_argument("--timeout", type=float, default=900.0,
                        help="wall-time limit for the survey [s]")
    parser.add_argument("--extra-planner-param", action="append", default=[],
                        metavar="NAME:=VALUE", help="extra -p override for the planner(s)")
    parser.add_argument("--robots", type=int, default=1,
                        help="vehicles: 1, or N > 1 for a fleet in namespaces /robot_i")
    parser.add_argument("--coordination", default="sequential",
                        choices=["sequential", "independent"],
                        help="fleet planners: plans exchanged in order, or independent")
    parser.add_argument("--vehicle-input", default="waypoints",
                        choices=["waypoints", "navigate_through_poses", "follow_waypoints"],
                        help="what the simulated vehicle follows: the waypoints topic or a Nav2 "
                             "action (field_sim serves it, the planners send goals)")
    args = parser.parse_args(argv)
    if args.robots < 1:
        parser.error(f"--robots must be >= 1, got {args.robots}")

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    fleet = args.robots > 1
    names = robot_namespaces("", args.robots) if fleet else []
    bag_name = (f"survey-{args.planner}-{args.robots}robots-seed{args.seed}-{stamp}" if fleet
                else f"survey-{args.planner}-seed{args.seed}-{stamp}")
    log_dir = ROOT / "log" / "survey" / stamp
    log_dir.mkdir(parents=True, exist_ok=True)
    args.bag_dir.mkdir(parents=True, exist_ok=True)
    report_dir = args.bag_dir / bag_name / "report"
    print(f"[survey] ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} "
          f"discovery={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}; logs in {log_dir}")
    sim_time = ["-p", "use_sim_time:=true"]
    # The nodes' sample and pose subscriptions default to a robot's best effort + volatile;
    # our graph asks field_sim for reliable, durable delivery (lockstep = headless).
    graph_qos = ros_io.graph_qos_arguments()
    graph = Graph(log_dir)
    start = time.monotonic()
    planners = [f"planner_{i}" for i in range(args.robots)] if fleet else ["planner"]
    try:
        graph.start("recorder", [exe("stipp_planner", "recorder"), "--ros-args", *sim_time,
                                 "-p", f"bag_dir:={args.bag_dir}", "-p", f"bag_name:={bag_name}",
                                 *(["-p", f"fleet:={' '.join(names)}"] if fleet else [])])
        mapper_args = (as_arguments(fleet_mapper_parameters("", args.robots)) if fleet
                       else graph_qos)
        graph.start("mapper", [exe("stipp_planner", "mapper"), "--ros-args",
                               "--params-file", params("stipp_planner", "mapper.yaml"), *sim_time,
                               *mapper_args])
        planner_overrides = [a for p in args.extra_planner_param for a in ("-p", p)]
        if args.vehicle_input != "waypoints":
            planner_overrides += ["-p", f"output:={args.vehicle_input}"]
        for i, name in enumerate(planners):
            own = (["-r", f"__ns:={names[i]}", *as_arguments(fleet_planner_parameters(
                "", args.robots, i, args.seed, args.coordination))] if fleet
                else [*graph_qos, "-p", f"seed:={args.seed}"])
            graph.start(name, [exe("stipp_planner", "planner"), "--ros-args",
                               "--params-file", params("stipp_planner", "planner.yaml"),
                               *sim_time, "-p", f"planner:={args.planner}", *own,
                               *planner_overrides])
        # field_sim last: it owns the clock and waits (lockstep) for the planners' answers.
        graph.start("field_sim", [exe("stipp_field_sim", "field_sim"), "--ros-args",
                                  "--params-file", params("stipp_field_sim", "field_sim.yaml"),
                                  "-p", f"seed:={args.seed}", "-p", "exit_when_done:=true",
                                  "-p", f"robots:={args.robots}",
                                  "-p", f"vehicle_input:={args.vehicle_input}"])
        print(f"[survey] graph started: {', '.join(graph.procs)}; surveying (lockstep)...")
        while graph.procs["field_sim"].poll() is None:
            graph.check_alive("recorder", "mapper", *planners)
            if time.monotonic() - start > args.timeout:
                raise RuntimeError(f"survey did not finish within {args.timeout:.0f} s")
            time.sleep(0.5)
        if graph.procs["field_sim"].returncode != 0:
            raise RuntimeError(f"field_sim failed (code {graph.procs['field_sim'].returncode}); "
                               f"see {log_dir / 'field_sim.log'}")
        survey_s = time.monotonic() - start
        # The planner's and mapper's streams are durable: stop them only once the recorder has
        # them (it logs each topic's first message), however late discovery matched them.
        live = LIVE_STREAMS if not fleet else tuple(
            [f"{ns}{t}" for ns in names for t in VEHICLE_LIVE_STREAMS] + list(SHARED_LIVE_STREAMS))
        graph.wait_recorded(live, timeout=30.0)
        for name in (*planners, "mapper", "recorder"):
            code = graph.stop(name)
            if code not in (0, None):
                raise RuntimeError(f"{name} exited with code {code}; "
                                   f"see {log_dir / (name + '.log')}")
        print(f"[survey] survey complete in {survey_s:.0f} s; bag {args.bag_dir / bag_name}")
        report_dir.mkdir(parents=True, exist_ok=True)
        result = subprocess.run(
            [exe("stipp_planner", "evaluate"), str(args.bag_dir / bag_name), "--quiet",
             "--json", str(report_dir / "metrics.json"), "--png", str(report_dir / "report.png")],
            capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"evaluate failed: {result.stderr.strip()}")
        metrics = json.loads((report_dir / "metrics.json").read_text())["metrics"]
        print("[survey] metrics (final map with the survey's kernel, 25 x 25 x 50 grid):")
        for key in ("n_samples", "rmse_t_max", "rmse_all", "mean_variance_t_max",
                    "mean_variance_all", "nlpd_t_max", "nlpd_all"):
            print(f"  {key:>20}: {metrics[key]:.4g}")
        print(f"[survey] report: {report_dir / 'report.png'}; "
              f"total {time.monotonic() - start:.0f} s")
        return 0
    except (RuntimeError, OSError, json.JSONDecodeError) as err:
        print(f"[survey] error: {err}", file=sys.stderr)
        return 1
    finally:
        graph.stop_all()


if __name__ == "__main__":
    sys.exit(main())
