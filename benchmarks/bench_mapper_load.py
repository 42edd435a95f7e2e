"""Load on a live ``mapper``: 1,000 Sample messages/s, 10,000 samples/s in batches, and a ramp.

Issue 8 item 3, issue 19 item 4. Three OS processes over DDS on loopback: a publisher (this
script with ``--publish``) sending samples along a lawnmower at 20 units/s, stamped in ROS
(wall) time, either as single ``stipp_msgs/Sample`` messages on ``samples`` (in 10 ms bursts)
or as ``stipp_msgs/SampleArray`` batches on ``sample_batches`` (``--batch-size`` samples per
message); an installed ``mapper`` with its default parameters plus ``bounded:=true`` (or the
exact GP, mode ``exact``, for comparison); and this script, which reads the publisher's own
count of what it sent, the mapper's ``/diagnostics`` (samples received, samples in the GP, queue
length, rolling update latency p50/p99 over the last 10,000 samples = arrival to being in the
GP, compute time per sample) and the mapper's RSS from ``/proc`` every second.

Modes (``--modes``, in order): ``bounded`` (single messages at ``--rate``), ``batch`` (bounded,
``--batch-rate`` samples/s as batches of ``--batch-size``), ``exact`` (single messages, exact
GP; no target, it cannot keep up: O(n^2) per sample). ``--ramp R1,R2,...`` then runs the
bounded mapper at each single-message rate for ``--ramp-duration`` s and reports the highest
rate it kept up with (lag, publisher rate, RSS; the latency is printed, not judged; stops at the
first miss).

Targets (exit status 1 if one is missed): ``bounded`` and ``batch`` keep up (lag <=
``--max-end-lag`` s when publishing ends: the age of the newest sample in the GP, from the
mapper's last ``/diagnostics`` before the publisher's last message), ``bounded``'s rolling
p99 latency stays <= ``--max-p99-ms``, RSS <= ``--max-rss-mb`` throughout. The QoS of both
endpoints is read from the ROS graph and printed (reliable: a lost sample would look like
keeping up).

    tools/run.sh python benchmarks/bench_mapper_load.py [--duration 60] [--modes bounded,batch]
        [--ramp 1000,2000,4000] [--ramp-duration 10] [--robot-qos]

``--robot-qos`` measures what a robot's driver meets: the mapper's default best-effort
subscription, with the samples DDS dropped counted (sent - received) rather than prevented.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from host import rss_mb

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


def publish(ns: str, rate: float, duration: float, t0: float, batch_size: int) -> None:
    """The publisher process: ``rate`` samples/s for ``duration`` s; prints what it sent.

    ``batch_size`` 0: single Sample messages in 10 ms bursts; else SampleArray messages of
    ``batch_size`` samples, one every ``batch_size / rate`` s.
    """
    import rclpy

    from stipp_contract import ros_io
    from stipp_msgs.msg import Sample as SampleMsg
    from stipp_msgs.msg import SampleArray

    ros_io.ensure_loopback_discovery()
    rclpy.init()
    node = rclpy.create_node("load_publisher")
    if batch_size:
        pub = node.create_publisher(SampleArray, f"/{ns}/{ros_io.TOPIC_SAMPLE_BATCHES}",
                                    ros_io.QOS_SAMPLES)
    else:
        pub = node.create_publisher(SampleMsg, f"/{ns}/{ros_io.TOPIC_SAMPLES}",
                                    ros_io.QOS_SAMPLES)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print("ready", flush=True)
    start = time.monotonic()
    sent, burst = 0, batch_size or max(1, int(rate / 100))
    next_report = start + 1.0
    total = int(round(rate * duration))
    # Sample i is stamped start + i / rate (integer nanoseconds: unique, never a duplicate).
    start_ns = node.get_clock().now().nanoseconds
    while sent < total:
        ns = start_ns + (np.arange(sent, sent + burst) * (1e9 / rate)).astype(np.int64)
        x, y = track(ns * 1e-9 - t0)
        msgs = []
        for xi, yi, ni in zip(x, y, ns.tolist(), strict=True):
            m = SampleMsg(x=float(xi), y=float(yi), noise_variance=0.01, sensor_id="load",
                          value=float(math.sin(xi / 60.0) * math.cos(yi / 80.0)))
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(ni, 1_000_000_000)
            m.header.frame_id = "map"
            msgs.append(m)
        if batch_size:
            arr = SampleArray(samples=msgs)
            arr.header.stamp = node.get_clock().now().to_msg()
            arr.header.frame_id = "map"
            pub.publish(arr)
        else:
            for m in msgs:
                pub.publish(m)
        sent += burst
        now = time.monotonic()
        if now >= next_report:
            print(f"progress {sent} {now - start:.3f}", flush=True)
            next_report += 1.0
        wait = start + sent / rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)
    print(f"done {sent} {time.monotonic() - start:.3f} "
          f"{node.get_clock().now().nanoseconds * 1e-9:.3f}", flush=True)
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def qos_text(qos: object) -> str:
    """Reliability and durability as discovered (history and depth are not discovered)."""
    return f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}"


def qos_history(qos: object) -> str:
    """History policy and depth of a profile."""
    return f"{qos.history.name.lower()} depth {qos.depth}"


class PublisherLog:
    """Reads the publisher's stdout in a thread: its own count of samples sent and when."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.sent, self.elapsed, self.done, self.done_ros = 0, 0.0, False, math.inf
        self.ready = threading.Event()
        self._proc = proc
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self._proc.stdout is not None
        for line in self._proc.stdout:
            word, *rest = line.split()
            if word == "ready":
                self.ready.set()
            elif word in ("progress", "done"):
                self.sent, self.elapsed = int(rest[0]), float(rest[1])
                if word == "done":
                    self.done_ros, self.done = float(rest[2]), True


def run_mode(mode: str, rate: float, duration: float, args: argparse.Namespace, probe: object,
             tmp: Path) -> dict:
    """One mapper under one load; returns its per-second rows and the publisher's figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from stipp_contract import ros_io
    from stipp_planner.nodes.common import SAMPLE_REJECT_REASONS

    batch = args.batch_size if mode == "batch" else 0
    ns = f"load_{mode}_{int(rate)}"
    t0 = float(math.floor(time.time()))
    params = tmp / f"{ns}.yaml"
    params.write_text(f"/**/mapper:\n  ros__parameters:\n    mission_start: {t0}\n"
                      f"    bounded: {'false' if mode == 'exact' else 'true'}\n")
    log = open(tmp / f"{ns}.log", "w")  # noqa: SIM115
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads),
           "OPENBLAS_NUM_THREADS": str(args.threads)}
    # Reliable by default, so the load is measured and not DDS loss; --robot-qos keeps the
    # mapper's own best-effort subscription (what a robot's driver meets) and counts the loss.
    reliable = [] if args.robot_qos else [
        a for topic in (ros_io.TOPIC_SAMPLES, ros_io.TOPIC_SAMPLE_BATCHES)
        for a in ("-p", f"qos_overrides./{ns}/{topic}.subscription.reliability:=reliable")]
    mapper = subprocess.Popen([str(MAPPER), "--ros-args", "-r", f"__ns:=/{ns}", "--params-file",
                               str(params), *reliable], stdout=log,
                              stderr=subprocess.STDOUT, env=env)
    diag: list = []
    sub = probe.create_subscription(DiagnosticArray, "/diagnostics", diag.append, 50)
    pub = subprocess.Popen([sys.executable, __file__, "--publish", ns, "--rate", str(rate),
                            "--duration", str(duration), "--t0", str(t0),
                            "--batch-size", str(batch)], stdout=subprocess.PIPE, text=True)
    plog = PublisherLog(pub)
    if not plog.ready.wait(90):
        raise RuntimeError("the publisher did not find the mapper's subscription in 90 s")
    topic = f"/{ns}/{ros_io.TOPIC_SAMPLE_BATCHES if batch else ros_io.TOPIC_SAMPLES}"
    qos = {"publisher": "?", "subscription": "?"}
    seen = time.monotonic() + 10.0  # the probe discovers both endpoints within seconds
    while "?" in qos.values() and time.monotonic() < seen:
        rclpy.spin_once(probe, timeout_sec=0.1)
        for kind, infos in (("publisher", probe.get_publishers_info_by_topic(topic)),
                            ("subscription", probe.get_subscriptions_info_by_topic(topic))):
            for info in infos:
                if info.node_name in ("load_publisher", "mapper"):
                    qos[kind] = qos_text(info.qos_profile)
    start = time.monotonic()
    rows, stopped, end_row = [], "", None

    def counters(before: float = math.inf) -> dict[str, str]:
        """The mapper's newest counters published at or before ROS time ``before``."""
        for array in reversed(diag):
            if ros_io.stamp_to_seconds(array.header.stamp) > before:
                continue
            for st in array.status:
                if st.name == f"/{ns}/mapper: samples":
                    return {kv.key: kv.value for kv in st.values}
        return {}
    next_t = start + 1.0
    total = int(round(rate * duration))
    while True:
        rclpy.spin_once(probe, timeout_sec=0.05)
        if time.monotonic() < next_t:
            continue
        next_t += 1.0
        el = time.monotonic() - start
        c = counters()
        sent = plog.sent
        in_gp = int(c.get("samples_in_gp", 0))
        rejected = {k: int(c.get(k, 0)) for k in SAMPLE_REJECT_REASONS if int(c.get(k, 0))}
        rows.append(dict(t=el, sent=sent, received=int(c.get("received", 0)), in_gp=in_gp,
                         rejected=rejected,
                         rss=rss_mb(mapper.pid), cpu_s=cpu_seconds(mapper.pid),
                         pending=int(c.get("pending", 0)),
                         p50=float(c.get("update_latency_ms_p50", "nan")),
                         p99=float(c.get("update_latency_ms_p99", "nan")),
                         cpu=float(c.get("update_compute_ms_per_sample_p50", "nan")),
                         kept=int(c.get("gp_observations", 0)),
                         # Before the first sample is in the GP, the whole run so far is lag.
                         lag=float(c.get("newest_sample_age_s", "inf")) if in_gp else el))
        r = rows[-1]
        print(f"  [{mode} {rate:g}/s] t={el:5.1f}s sent={sent:7d} recv={r['received']:7d} "
              f"in_gp={in_gp:7d} kept={r['kept']:5d} age={r['lag']:6.2f}s "
              f"rss={r['rss']:6.1f}MB p50={r['p50']:7.2f}ms p99={r['p99']:7.2f}ms", flush=True)
        if plog.done and end_row is None:
            # The mapper's counters as they were when the publisher sent its last sample.
            c_end = counters(before=plog.done_ros)
            end_row = dict(r, lag=float(c_end.get("newest_sample_age_s", "inf")))
        if plog.done and in_gp + sum(rejected.values()) >= total:
            break
        # Best effort may lose samples: done once the mapper's count stops moving for 3 s.
        if (args.robot_qos and plog.done and len(rows) > 3
                and len({x["received"] for x in rows[-4:]}) == 1
                and in_gp + sum(rejected.values()) >= r["received"]):
            break
        if not plog.done and r["lag"] > args.max_lag:
            stopped = f"fell behind by more than {args.max_lag:g} s of samples at t = {el:.0f} s"
            break
        if r["rss"] > args.max_rss_mb_stop:
            stopped = f"RSS passed {args.max_rss_mb_stop:g} MB at t = {el:.0f} s"
            break
        if el > duration + 60:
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
    return dict(mode=mode, rate=rate, batch=batch, rows=rows, stopped=stopped,
                end_row=end_row or rows[-1], sent=plog.sent, pub_elapsed=plog.elapsed,
                qos=qos, topic=topic)


def verdict(res: dict, args: argparse.Namespace) -> tuple[bool, list[str]]:
    """Whether a run met the targets, and the misses in words."""
    misses = []
    end = res["end_row"]
    if res["stopped"]:
        misses.append(res["stopped"])
    if res["rows"][-1]["rejected"]:
        misses.append(f"the mapper rejected samples: {res['rows'][-1]['rejected']}")
    if end["lag"] > args.max_end_lag:
        misses.append(f"lag {end['lag']:.2f} s > {args.max_end_lag:g} s when publishing ended")
    pub_rate = res["sent"] / res["pub_elapsed"] if res["pub_elapsed"] > 0 else 0.0
    if pub_rate < args.min_rate_fraction * res["rate"]:
        misses.append(f"the publisher reached only {pub_rate:.0f} samples/s")
    p99 = max((r["p99"] for r in res["rows"] if math.isfinite(r["p99"])), default=math.nan)
    if res["mode"] == "bounded" and not res.get("ramp") and not p99 <= args.max_p99_ms:
        misses.append(f"rolling p99 latency reached {p99:.1f} ms > {args.max_p99_ms:g} ms")
    rss = max(r["rss"] for r in res["rows"])
    if rss > args.max_rss_mb:
        misses.append(f"RSS reached {rss:.0f} MB > {args.max_rss_mb:g} MB")
    return not misses, misses


def report(results: list[dict], args: argparse.Namespace, load: tuple[float, ...]) -> bool:
    """Print the summary table; return whether every targeted run met its targets."""
    from stipp_contract import ros_io

    print(f"\nmapper under load: {args.threads} BLAS thread(s), load average before "
          f"{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}, after "
          + " / ".join(f"{v:.2f}" for v in os.getloadavg()) + f" ({os.cpu_count()} CPUs)")
    for res in results:
        print(f"  {res['mode']:8} {res['topic']}: QoS from the graph: publisher "
              f"{res['qos']['publisher']}, mapper subscription {res['qos']['subscription']}")
    print(f"  (the publisher's history: {qos_history(ros_io.QOS_SAMPLES)}, ros_io.QOS_SAMPLES; "
          "DDS discovery carries no history)")
    print(f"  {'mode':8} {'target/s':>9} {'msg':>6} {'sent':>8} {'sent/s':>8} {'received':>9} "
          f"{'in GP':>8} {'kept':>5} {'end lag':>8} {'p50':>7} {'p99 med':>8} {'p99 max':>8} "
          f"{'cpu/smp':>8} {'cores':>5} {'RSS max':>8}  verdict")
    all_ok = True
    for res in results:
        rows, end = res["rows"], res["end_row"]
        steady = [r for r in rows if r["t"] > 5] or rows
        ok, misses = verdict(res, args)
        targeted = res["mode"] in ("bounded", "batch") and not res.get("ramp")
        all_ok &= ok or not targeted
        rate = res["sent"] / max(res["pub_elapsed"], 1e-9)
        p99s = [r["p99"] for r in rows if math.isfinite(r["p99"])] or [math.nan]
        label = "ramp" if res.get("ramp") else res["mode"]
        busy = [r for r in rows if r["t"] <= res["pub_elapsed"] + 1.0] or rows
        cores = (busy[-1]["cpu_s"] - busy[0]["cpu_s"]) / max(busy[-1]["t"] - busy[0]["t"], 1e-9)
        msg = f"{res['batch']}/msg" if res["batch"] else "single"
        print(f"  {label:8} {res['rate']:9.0f} {msg:>6} {res['sent']:8d} {rate:8.0f} "
              f"{rows[-1]['received']:9d} {rows[-1]['in_gp']:8d} {rows[-1]['kept']:5d} "
              f"{end['lag']:7.2f}s {np.median([r['p50'] for r in steady]):6.2f}ms "
              f"{np.median([r['p99'] for r in steady]):7.2f}ms {max(p99s):7.2f}ms "
              f"{np.median([r['cpu'] for r in steady]):7.3f}ms {cores:5.2f} "
              f"{max(r['rss'] for r in rows):7.0f}M  "
              + ("kept up" if ok else "MISSED: " + "; ".join(misses)))
    print("  (sent, sent/s: the publisher's own count and rate; received, in GP: the mapper's "
          "/diagnostics; end lag: the age of the newest sample in the GP (ROS time) in the "
          "mapper's last /diagnostics before the publisher's last message; p99 med / max: "
          "median / max over the run of the mapper's rolling p99 of "
          "the last 10,000 samples, arrival -> in the GP; cores: the mapper's CPU time / wall "
          "time while publishing)")
    ramp = [r for r in results if r.get("ramp")]
    if ramp:
        kept = [r["rate"] for r in ramp if verdict(r, args)[0]]
        print(f"  ramp ({args.ramp_duration:g} s per rate, single messages): highest rate kept "
              f"up {max(kept):g} samples/s" if kept else "  ramp: no rate kept up")
    if args.robot_qos:
        for res in results:
            lost = res["sent"] - res["rows"][-1]["received"]
            print(f"  {res['mode']:8} robot QoS (best effort): {lost} of {res['sent']} samples "
                  f"lost in DDS ({100.0 * lost / max(res['sent'], 1):.2f} %)")
    print("  targets: " + ("all met" if all_ok else "MISSED (see above)"))
    return all_ok


def main() -> None:
    """Run the modes, then the ramp; exit 1 if a target was missed."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="publishing time [s]")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="single Sample messages per second (modes bounded, exact)")
    p.add_argument("--batch-rate", type=float, default=10000.0,
                   help="samples per second of mode batch")
    p.add_argument("--batch-size", type=int, default=100, help="samples per SampleArray")
    p.add_argument("--modes", default="bounded,batch", help="bounded,batch,exact (in order)")
    p.add_argument("--ramp", default="", help="single-message rates to try after the modes, "
                   "e.g. 1000,2000,4000 (stops at the first miss)")
    p.add_argument("--ramp-duration", type=float, default=10.0, help="seconds per ramp rate")
    p.add_argument("--threads", type=int, default=1, help="BLAS threads of the mapper")
    p.add_argument("--robot-qos", action="store_true",
                   help="keep the mapper's default best-effort subscription (a robot's "
                        "driver) instead of asking reliable; samples lost in DDS are counted")
    p.add_argument("--max-end-lag", type=float, default=1.0,
                   help="target: lag when publishing ends [s of samples]")
    p.add_argument("--max-p99-ms", type=float, default=50.0,
                   help="target: rolling p99 latency of mode bounded [ms]")
    p.add_argument("--max-rss-mb", type=float, default=300.0, help="target: RSS [MB]")
    p.add_argument("--min-rate-fraction", type=float, default=0.95,
                   help="the publisher must reach this fraction of the rate, or the run is "
                   "not a test of the mapper")
    p.add_argument("--max-lag", type=float, default=10.0, help="stop when this far behind [s]")
    p.add_argument("--max-rss-mb-stop", type=float, default=3000.0,
                   help="stop above this RSS [MB]")
    p.add_argument("--publish", default=None, help=argparse.SUPPRESS)
    p.add_argument("--t0", type=float, default=0.0, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.publish:
        publish(args.publish, args.rate, args.duration, args.t0, args.batch_size)
        return
    import rclpy

    from stipp_contract import ros_io

    load = os.getloadavg()
    ros_io.ensure_loopback_discovery()
    rclpy.init()
    probe = rclpy.create_node("load_probe")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for mode in filter(None, args.modes.split(",")):
            rate = args.batch_rate if mode == "batch" else args.rate
            print(f"{mode}: {rate:g} samples/s for {args.duration:g} s", flush=True)
            results.append(run_mode(mode, rate, args.duration, args, probe, Path(tmp)))
        for rate in (float(r) for r in filter(None, args.ramp.split(","))):
            print(f"ramp: {rate:g} samples/s for {args.ramp_duration:g} s", flush=True)
            res = run_mode("bounded", rate, args.ramp_duration, args, probe, Path(tmp))
            res["ramp"] = True
            results.append(res)
            if not verdict(res, args)[0]:
                break
    probe.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0 if report(results, args, load) else 1)


if __name__ == "__main__":
    main()
