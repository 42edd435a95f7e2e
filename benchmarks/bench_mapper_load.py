"""Load on a live ``mapper``: 1,000 samples/s from a publisher process, bounded policy on vs off.

Issue 8, item 3. Three OS processes over DDS on loopback: a publisher (this script with
``--publish``) sending ``--rate`` samples/s (default 1,000) in 10 ms batches for ``--duration``
s (default 60) along a lawnmower at 20 units/s, stamped in ROS (wall) time; an installed
``mapper`` (``bounded:=true`` or the exact GP); and this script, which reads the mapper's
``/diagnostics`` (accepted samples, samples in the GP, queue length, update latency p50/p99 =
arrival to being in the GP, compute time per sample) and the mapper's RSS from ``/proc`` every
second. The exact run stops early once the mapper falls more than ``--max-lag`` s of samples
behind or its RSS passes ``--max-rss-mb`` (it cannot keep up: O(n^2) per sample, O(n^2) memory).

    tools/run.sh python benchmarks/bench_mapper_load.py [--duration 60] [--rate 1000]
        [--modes bounded,exact]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MAPPER = ROOT / "install" / "stipp_planner" / "lib" / "stipp_planner" / "mapper"


def track(t: np.ndarray, speed: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """A lawnmower over [25, 475]^2 (legs 50 apart), position at times ``t`` [s]."""
    s = speed * t
    k, r = np.divmod(s, 500.0)
    x = np.where(r < 450.0, np.where(k % 2 == 0, 25.0 + r, 475.0 - r),
                 np.where(k % 2 == 0, 475.0, 25.0))
    y = 25.0 + 50.0 * k + np.where(r < 450.0, 0.0, r - 450.0)
    return x, np.abs((y - 25.0) % 900.0 - 450.0) + 25.0


def publish(ns: str, rate: float, duration: float, t0: float) -> None:
    """The publisher process: ``rate`` samples/s for ``duration`` s, in 10 ms batches."""
    import rclpy

    from stipp_field_sim import ros_io
    from stipp_msgs.msg import Sample as SampleMsg

    ros_io.ensure_loopback_discovery()
    rclpy.init()
    node = rclpy.create_node("load_publisher")
    pub = node.create_publisher(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print("ready", flush=True)
    start = time.monotonic()
    sent, batch = 0, max(1, int(rate / 100))
    while sent < rate * duration:
        now_ros = node.get_clock().now().nanoseconds * 1e-9
        ts = np.linspace(now_ros - 0.01, now_ros, batch, endpoint=False) + 0.01 / batch
        x, y = track(ts - t0)
        for xi, yi, ti in zip(x, y, ts, strict=True):
            m = SampleMsg(x=float(xi), y=float(yi), noise_variance=0.01, sensor_id="load",
                          value=float(math.sin(xi / 60.0) * math.cos(yi / 80.0)))
            m.header.stamp = ros_io.seconds_to_stamp(ti)
            m.header.frame_id = "map"
            pub.publish(m)
        sent += batch
        wait = start + sent / rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)
    print(f"sent {sent} in {time.monotonic() - start:.2f} s", flush=True)
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return math.nan


def run_mode(mode: str, args: argparse.Namespace, probe: object, tmp: Path) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    ns = f"load_{mode}"
    t0 = float(math.floor(time.time()))
    params = tmp / f"{ns}.yaml"
    params.write_text(f"/**/mapper:\n  ros__parameters:\n    mission_start: {t0}\n"
                      f"    bounded: {'true' if mode == 'bounded' else 'false'}\n"
                      "    training_set_period: 5.0\n"
                      f"    update_period: {args.update_period}\n")
    log = open(tmp / f"{ns}.log", "w")  # noqa: SIM115
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads),
           "OPENBLAS_NUM_THREADS": str(args.threads)}
    mapper = subprocess.Popen([str(MAPPER), "--ros-args", "-r", f"__ns:=/{ns}", "--params-file",
                               str(params)], stdout=log, stderr=subprocess.STDOUT, env=env)
    diag: list = []
    sub = probe.create_subscription(DiagnosticArray, "/diagnostics", diag.append, 50)
    pub = subprocess.Popen([sys.executable, __file__, "--publish", ns, "--rate", str(args.rate),
                            "--duration", str(args.duration), "--t0", str(t0)],
                           stdout=subprocess.PIPE, text=True)
    assert pub.stdout is not None
    assert pub.stdout.readline().strip() == "ready", "publisher did not start"
    start = time.monotonic()
    rows, stopped = [], ""

    def counters() -> dict[str, str]:
        for array in reversed(diag):
            for st in array.status:
                if st.name == f"/{ns}/mapper: samples":
                    return {kv.key: kv.value for kv in st.values}
        return {}
    next_t = start + 1.0
    while True:
        rclpy.spin_once(probe, timeout_sec=0.05)
        if time.monotonic() < next_t:
            continue
        next_t += 1.0
        el = time.monotonic() - start
        c = counters()
        sent = min(args.rate * el, args.rate * args.duration)
        in_gp = int(c.get("samples_in_gp", 0))
        rows.append(dict(t=el, sent=sent, in_gp=in_gp, rss=rss_mb(mapper.pid),
                         pending=int(c.get("pending", 0)),
                         p50=float(c.get("update_latency_ms_p50", "nan")),
                         p99=float(c.get("update_latency_ms_p99", "nan")),
                         cpu=float(c.get("update_compute_ms_per_sample_p50", "nan")),
                         kept=int(c.get("gp_observations", 0))))
        r = rows[-1]
        print(f"  [{mode}] t={el:5.1f}s sent~{sent:7.0f} in_gp={in_gp:7d} kept={r['kept']:6d} "
              f"lag={(sent - in_gp) / args.rate:6.2f}s rss={r['rss']:7.1f}MB "
              f"p50={r['p50']:8.2f}ms p99={r['p99']:8.2f}ms", flush=True)
        if pub.poll() is not None and in_gp >= args.rate * args.duration:
            break
        if (sent - in_gp) / args.rate > args.max_lag:
            stopped = f"fell behind by more than {args.max_lag:g} s of samples at t = {el:.0f} s"
            break
        if r["rss"] > args.max_rss_mb:
            stopped = f"RSS passed {args.max_rss_mb:g} MB at t = {el:.0f} s"
            break
        if el > args.duration + 60:
            stopped = "did not finish within duration + 60 s"
            break
    pub.kill()
    pub.wait()
    mapper.send_signal(2)
    try:
        mapper.wait(15)
    except subprocess.TimeoutExpired:
        mapper.kill()
        mapper.wait()
    probe.destroy_subscription(sub)
    log.close()
    return dict(rows=rows, stopped=stopped)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="publishing time [s]")
    p.add_argument("--rate", type=float, default=1000.0, help="samples per second")
    p.add_argument("--modes", default="bounded,exact", help="bounded,exact (in this order)")
    p.add_argument("--threads", type=int, default=1, help="BLAS threads of the mapper")
    p.add_argument("--update-period", type=float, default=0.01,
                   help="the mapper's update_period: samples are batched this long [s]")
    p.add_argument("--max-lag", type=float, default=10.0, help="stop when this far behind [s]")
    p.add_argument("--max-rss-mb", type=float, default=3000.0, help="stop above this RSS [MB]")
    p.add_argument("--publish", default=None, help=argparse.SUPPRESS)
    p.add_argument("--t0", type=float, default=0.0, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.publish:
        publish(args.publish, args.rate, args.duration, args.t0)
        return
    import rclpy

    from stipp_field_sim import ros_io

    ros_io.ensure_loopback_discovery()
    rclpy.init()
    probe = rclpy.create_node("load_probe")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in args.modes.split(","):
            print(f"{mode}: {args.rate:g} samples/s for {args.duration:g} s", flush=True)
            results[mode] = run_mode(mode, args, probe, Path(tmp))
    probe.destroy_node()
    rclpy.try_shutdown()
    print(f"\nmapper under load: {args.rate:g} samples/s for {args.duration:g} s, "
          f"{args.threads} BLAS thread(s)")
    print(f"  {'mode':8} {'keeps up':>9} {'in GP':>8} {'kept':>6} {'lat p50':>9} {'lat p99':>9} "
          f"{'cpu/sample':>11} {'RSS start':>10} {'RSS end':>9} {'RSS max':>8}")
    summary = {}
    for mode, res in results.items():
        rows = res["rows"]
        steady = [r for r in rows if r["t"] > 5] or rows
        last = rows[-1]
        ok = not res["stopped"]
        summary[mode] = dict(p50=np.median([r["p50"] for r in steady]),
                             p99=np.median([r["p99"] for r in steady]),
                             rss=max(r["rss"] for r in rows))
        print(f"  {mode:8} {'yes' if ok else 'NO':>9} {last['in_gp']:8d} {last['kept']:6d} "
              f"{summary[mode]['p50']:8.2f}ms {summary[mode]['p99']:8.2f}ms "
              f"{np.median([r['cpu'] for r in steady]):10.3f}ms {rows[0]['rss']:9.0f}M "
              f"{last['rss']:8.0f}M {summary[mode]['rss']:7.0f}M")
        if res["stopped"]:
            print(f"           stopped: {res['stopped']}")
    print("  (latencies: medians over the run of the mapper's rolling p50/p99 of the last 10,000 "
          f"samples; arrival -> in the GP, includes the {args.update_period * 1e3:g} ms "
          "batching period)")
    if "bounded" in summary and "exact" in summary:
        b, e = summary["bounded"], summary["exact"]
        print(f"  ratios bounded/exact: latency p50 {b['p50'] / e['p50']:.3f}, p99 "
              f"{b['p99'] / e['p99']:.3f}, max RSS {b['rss'] / e['rss']:.3f}")


if __name__ == "__main__":
    main()
