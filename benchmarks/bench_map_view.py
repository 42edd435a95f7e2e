"""Cost of the mapper's map_view/* messages against the posterior they are built from.

Issue 28: the standard-message views (OccupancyGrid mean and std, 32FC1 images, the samples
PointCloud2, the mean variance) are on by default only if building them costs at most 5 % of
the mapper's update time. The mapper's update time here is what one ``posterior`` cycle costs
(:meth:`MapperNode._publish_posterior`): the posterior grid at the current time
(``predict_grid``) and its ``FieldGrid``; the views add :meth:`AcceptedSamples.arrays` and
:meth:`MapView.publish_offered`'s message building (publishing itself is DDS's, not counted on
either side). Samples are random points of a 500 x 500 x 100 survey; median of ``--repeat``
calls each, one BLAS thread.

``--process`` also measures the whole installed ``mapper`` process (defaults: 25 x 25 grid,
posterior and views every 1 s): its CPU time [s per s of wall time] from ``/proc`` over
``--duration`` s while this script sends it ``--rate`` samples/s (wall-clock stamps), with
``map_view:=true`` and ``false`` alternated ``--rounds`` times; the views' share is the
difference of the medians over the ``false`` median.

    tools/run.sh python benchmarks/bench_map_view.py [--grid 25] [--repeat 30]
        [--process --duration 20 --rounds 2 --rate 5]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stipp_contract import ros_io  # noqa: E402
from stipp_msgs.msg import Sample as SampleMsg  # noqa: E402
from stipp_planner.gp.grid import QueryGrid  # noqa: E402
from stipp_planner.gp.hyperparameters import GPHyperparameters  # noqa: E402
from stipp_planner.gp.posterior import SpatioTemporalGP  # noqa: E402
from stipp_planner.nodes import map_view as mv  # noqa: E402
from stipp_planner.nodes.accepted_samples import AcceptedSamples  # noqa: E402

BOUNDS = (0.0, 500.0, 0.0, 500.0)
T = 100.0  # survey time of the posterior [s]
MAPPER = Path(__file__).resolve().parents[1] / "install" / "stipp_planner" / "lib" / \
    "stipp_planner" / "mapper"


def median_time(fn, repeat: int) -> float:  # noqa: ANN001
    """Median wall time of ``fn()`` over ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        tic = time.perf_counter()
        fn()
        times.append(time.perf_counter() - tic)
    return float(np.median(times))


def main() -> None:
    """Print one row per sample count: posterior cycle, views, ratio."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grid", type=int, default=25, help="grid_nx = grid_ny (mapper: 25)")
    p.add_argument("--repeat", type=int, default=30)
    p.add_argument("--samples", type=int, nargs="+", default=[21, 100, 500, 2000])
    p.add_argument("--process", action="store_true", help="also measure the mapper process")
    p.add_argument("--duration", type=float, default=20.0, help="--process: window [s]")
    p.add_argument("--rounds", type=int, default=2, help="--process: on/off alternations")
    p.add_argument("--rate", type=float, default=5.0, help="--process: samples per s")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0,
                              outputscale=1.0, noise_variance=0.01)
    print(f"grid {args.grid} x {args.grid}, median of {args.repeat}")
    print(f"{'samples':>8} {'posterior [ms]':>15} {'views [ms]':>11} {'ratio':>7}")
    for n in args.samples:
        X = np.column_stack([rng.uniform(0, 500, n), rng.uniform(0, 500, n),  # noqa: N806
                             np.sort(rng.uniform(0, 100, n))])
        y = rng.normal(size=n)
        gp = SpatioTemporalGP(hyper)
        gp.add_observations(X, y, np.full(n, 0.01))
        accepted = AcceptedSamples()
        msgs = []
        for row, v in zip(X, y, strict=True):
            m = SampleMsg(x=float(row[0]), y=float(row[1]), value=float(v), noise_variance=0.01)
            m.header.stamp = ros_io.seconds_to_stamp(float(row[2]))
            m.header.frame_id = "map"
            msgs.append(m)
        accepted.extend(msgs)
        grid = QueryGrid.regular(BOUNDS, (T, T), nx=args.grid, ny=args.grid, nt=1)
        mean, var = gp.predict_grid(grid)

        def posterior(grid: QueryGrid = grid, gp: SpatioTemporalGP = gp) -> None:
            m, v = gp.predict_grid(grid)
            ros_io.field_grid_msg(m[0], v[0], BOUNDS, T, "map", stamp=T)

        def views(mean: np.ndarray = mean[0], var: np.ndarray = var[0],
                  accepted: AcceptedSamples = accepted) -> None:
            sx, sy, _ = accepted.arrays(0.0)
            std = np.sqrt(np.maximum(var, 0.0))
            mv.occupancy_msg(mean, BOUNDS, (-2.0, 2.0), "map", T)
            mv.occupancy_msg(std, BOUNDS, (0.0, 1.0), "map", T)
            mv.image_msg(mean, "map", T)
            mv.image_msg(std, "map", T)
            mv.cloud_msg(mv.cloud_array(sx, sy, 100_000), "map", T)
            mv.mean_variance(var)

        a, b = median_time(posterior, args.repeat), median_time(views, args.repeat)
        print(f"{n:>8} {a * 1e3:>15.3f} {b * 1e3:>11.3f} {b / a:>7.1%}")
    if args.process:
        process_cpu(args.duration, args.rounds, args.rate)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (``/proc/<pid>/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def process_cpu(duration: float, rounds: int, rate: float) -> None:
    """The installed mapper's CPU per wall second with the views on and off (alternated)."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node("bench_map_view")
    pub = node.create_publisher(SampleMsg, "/bench_map_view/samples", ros_io.QOS_SAMPLES)
    rng = np.random.default_rng(1)
    got: dict[bool, list[float]] = {True: [], False: []}
    try:
        for _ in range(rounds):
            for on in (True, False):
                with tempfile.TemporaryFile() as log:
                    proc = subprocess.Popen(
                        [str(MAPPER), "--ros-args", "-r", "__ns:=/bench_map_view", "-p",
                         f"map_view:={str(on).lower()}", *ros_io.graph_qos_arguments(
                             "bench_map_view")], stdout=log, stderr=subprocess.STDOUT)
                    try:
                        deadline = time.monotonic() + 60
                        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                            rclpy.spin_once(node, timeout_sec=0.1)
                        start = c0 = None
                        end = time.monotonic() + 5.0 + duration  # 5 s warm-up
                        while time.monotonic() < end:
                            m = SampleMsg(x=float(rng.uniform(0, 500)),
                                          y=float(rng.uniform(0, 500)),
                                          value=float(rng.normal()), noise_variance=0.01)
                            m.header.stamp = node.get_clock().now().to_msg()
                            m.header.frame_id = "map"
                            pub.publish(m)
                            if start is None and time.monotonic() >= end - duration:
                                start, c0 = time.monotonic(), cpu_seconds(proc.pid)
                            time.sleep(1.0 / rate)
                        got[on].append((cpu_seconds(proc.pid) - c0) / (time.monotonic() - start))
                    finally:
                        proc.terminate()
                        proc.wait(30)
                print(f"map_view {'on ' if on else 'off'}: {got[on][-1]:.4f} CPU s per s")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    on, off = float(np.median(got[True])), float(np.median(got[False]))
    print(f"median CPU s per s: on {on:.4f}, off {off:.4f}; views' share {(on - off) / off:+.1%}")


if __name__ == "__main__":
    main()
