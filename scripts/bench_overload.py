#!/usr/bin/env python3
"""Overload benchmark of the launched graph (issue 16; results: docs/performance.md, "Overload (issue 16)").

    .venv/bin/python scripts/bench_overload.py [--factors 1 2 5] [--seconds 20] [--json out/bench_overload.json]
    .venv/bin/python scripts/bench_overload.py --probe-message-lost

For each factor F the whole graph of ``config/graph.yaml`` is started with ``gaitstab launch`` in a DDS domain of
its own (``claim_domain``: ``ROS_DOMAIN_ID`` if set, else a free one), on the system clock (no sim time, as on the
robot). A feeder process plays the sensors: the sample walk's scans and camera frames (depth image, camera_info,
body_keypoints) at F times their simulated rates (35.7 Hz laser, 30 Hz camera) for ``--seconds``, stamped on the
system clock at their scheduled times (the walk looped when it runs out), each scan stating its period
(``scan_time`` = 1 / (35.7 F)); it publishes with sensor-data QoS, as a driver does. A receiver process counts
fall_risk and keeps the nodes' /diagnostics. Per factor it reports:

* inputs sent; outputs (gait_state: one per scan the leg tracker received; com_state: the CoM estimator's
  ``estimates``; fall_risk: received here, a stamp per scan decided); the leg tracker's and the CoM estimator's dropped and late inputs (their
  /diagnostics at the end of the run);
* the fall_risk age at publishing (the DDS source timestamp, the system clock when the predictor wrote it, minus
  the stamp; the first message for each scan's stamp) p50 / p99 / max, and at receipt (the receiver's clock:
  its own backlog included); the states of all fall_risk messages (heartbeats included); the number of SAFE
  published more than ``max_input_age`` (0.25 s) after their stamp, which must be 0 (exit code 1 otherwise);
* the predictor's own /diagnostics (decision latency, counters), the CPU share of each node and the feeder's lag.

``PYTHONPATH`` is passed on to the nodes, so a modified ``gaitstab_nodes`` in front of the installed one can be
benchmarked the same way.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TICK = os.sysconf("SC_CLK_TCK")
NODES = {"leg_tracker": "gaitstab_nodes.leg_tracker_node", "com_estimator": "gaitstab_nodes.com_estimator_node",
         "stability_predictor": "gaitstab_nodes.stability_node"}
INPUTS = ("/scan", "/camera/depth/camera_info", "/camera/depth/image_raw", "/body_keypoints")
MAX_INPUT_AGE = 0.25  # [s] the predictor's (config/stability_predictor.yaml)
LOCAL_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}
LEAKY = ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER")


# ------------------------------------------------------------------------------------------------- feeder
def _schedule(bag: Path, factor: float, seconds: float):
    """[(offset [s] from the start, topic, CDR template)] sorted, and the scans' stated period."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import LaserScan

    from gaitstab_ros.bag import BagReader
    from gaitstab_ros.stamps import stamp_ns
    from gaitstab_ros.rostools.cdr import from_cdr

    rows = []
    with BagReader(bag) as b:
        for m in b.messages():
            if m.topic not in INPUTS:
                continue
            data = bytes(m.data)
            assert data[:2] == b"\x00\x01", "little-endian CDR expected"
            stamp = stamp_ns(from_cdr(data, m.msgtype).header.stamp)
            if m.topic == "/scan":
                scan = deserialize_message(data, LaserScan)
                period = float(scan.scan_time) / factor
                scan.scan_time = period
                data = serialize_message(scan)
            rows.append((stamp, m.topic, data))
    rows.sort(key=lambda r: r[0])
    scans = [r[0] for r in rows if r[1] == "/scan"]
    s0 = rows[0][0]
    loop = (scans[-1] - scans[0]) + int(np.median(np.diff(scans)))  # again, one scan period after the last scan
    out, k = [], 0
    while True:
        for stamp, topic, data in rows:
            t = ((stamp - s0) + k * loop) * 1e-9 / factor
            if t >= seconds:
                out.sort(key=lambda r: r[0])
                return out, period
            out.append((t, topic, data))
        k += 1


def feed(args) -> int:
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, Image, LaserScan

    from gaitstab_msgs.msg import BodyKeypoints

    types = {"/scan": LaserScan, "/camera/depth/camera_info": CameraInfo, "/camera/depth/image_raw": Image,
             "/body_keypoints": BodyKeypoints}
    schedule, period = _schedule(Path(args.bag), args.factor, args.seconds)
    rclpy.init()
    node = rclpy.create_node("bench_overload_feeder")
    pubs = {t: node.create_publisher(types[t], t, qos_profile_sensor_data) for t in INPUTS}
    deadline = time.monotonic() + 60
    while not all(p.get_subscription_count() > 0 for p in pubs.values()):
        if time.monotonic() > deadline:
            print("feeder: the graph's subscriptions never matched", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    start = time.time() + 1.0  # ready: the start is said to the orchestrator, which measures the CPU from it
    Path(args.out + ".start").write_text(json.dumps({"start": start}))
    while time.time() < start:
        time.sleep(min(0.01, max(start - time.time(), 0.0)))
    lags, sent, scan_stamps = [], {t: 0 for t in INPUTS}, []
    for offset, topic, data in schedule:
        due = start + offset
        now = time.time()
        if now < due:
            time.sleep(due - now)
            now = time.time()
        lags.append(now - due)
        sec, nsec = divmod(int(round(due * 1e9)), 1_000_000_000)
        b = bytearray(data)
        struct.pack_into("<iI", b, 4, sec, nsec)
        pubs[topic].publish(bytes(b))
        sent[topic] += 1
        if topic == "/scan":
            scan_stamps.append(sec * 1_000_000_000 + nsec)
    lag = np.asarray(lags) * 1e3
    Path(args.out).write_text(json.dumps({"sent": sent, "scan_stamps": scan_stamps, "scan_period": period, "start": start,
                                          "end": start + args.seconds,
                                          "lag_ms": {"p50": float(np.percentile(lag, 50)),
                                                     "p99": float(np.percentile(lag, 99)), "max": float(lag.max())}}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


# ------------------------------------------------------------------------------------------------- receiver
def receive(args) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from gaitstab_msgs.msg import FallRisk
    from gaitstab_ros.stamps import stamp_ns

    rclpy.init()
    node = rclpy.create_node("bench_overload_receiver")
    got = {"fall_risk": []}  # gait_state and com_state are counted by the nodes (a lighter receiver, as a controller)
    diags: dict[str, list] = {}

    def on_risk(m, info):  # info: DDS's source timestamp (when the predictor published it, system clock)
        got["fall_risk"].append((int(info["source_timestamp"]), time.time_ns(), stamp_ns(m.header.stamp),
                                 int(m.state), int(m.reasons)))

    def on_diag(m):
        for s in m.status:
            diags.setdefault(s.name, []).append((time.time(), int.from_bytes(s.level, "little") if isinstance(
                s.level, bytes) else int(s.level), s.message, {kv.key: kv.value for kv in s.values}))

    node.create_subscription(FallRisk, "fall_risk", on_risk, QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                                                        reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(DiagnosticArray, "diagnostics", on_diag, 50)
    deadline = time.monotonic() + 180
    while not (all(node.count_subscribers(t) > 0 for t in INPUTS) and node.count_subscribers("/gait_state") >= 2
               and node.count_subscribers("/com_state") >= 1 and node.count_publishers("/fall_risk") > 0
               and len(diags) >= 3):
        if time.monotonic() > deadline:
            print(f"receiver: the graph did not come up (diagnostics from {sorted(diags)})", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    Path(args.out + ".ready").write_text("ready")
    while not Path(args.feed_json).is_file():  # the feeder writes it when it has sent everything
        rclpy.spin_once(node, timeout_sec=0.05)
    end = json.loads(Path(args.feed_json).read_text())["end"]
    t_final = time.time() + 2.0  # the backlog drains; then one more status from each node
    while not (time.time() > t_final and all(v[-1][0] > t_final for v in diags.values())):
        if time.time() > t_final + 10:
            break
        rclpy.spin_once(node, timeout_sec=0.05)
    Path(args.out).write_text(json.dumps({"got": got, "end": end,
                                          "diagnostics": {k: v[-1] for k, v in diags.items()},
                                          "warn_seen": {k: sum(1 for d in v if d[1] == 1) for k, v in diags.items()},
                                          "warn_messages": {k: sorted({d[2][:160] for d in v if d[1] == 1})[:6]
                                                            for k, v in diags.items()}}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


# ------------------------------------------------------------------------------------------------- DDS probe
def probe_message_lost(n: int = 500) -> dict:
    """Whether the DDS message-lost event counts the scans a slow sensor-data subscriber loses: ``n`` scans 2 ms
    apart into a callback that takes 20 ms, publisher and subscriber in two contexts (two DDS participants)."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    ctx_sub, ctx_pub = Context(), Context()
    rclpy.init(context=ctx_sub)
    rclpy.init(context=ctx_pub)
    sub_node = rclpy.create_node("probe_sub", context=ctx_sub)
    pub_node = rclpy.create_node("probe_pub", context=ctx_pub)
    got, lost = [], []
    sub_node.create_subscription(LaserScan, "probe_scan", lambda m: (got.append(m), time.sleep(0.02)),
                                 qos_profile_sensor_data,
                                 event_callbacks=SubscriptionEventCallbacks(message_lost=lambda i: lost.append(
                                     int(i.total_count_change))))
    pub = pub_node.create_publisher(LaserScan, "probe_scan", qos_profile_sensor_data)
    ex = SingleThreadedExecutor(context=ctx_sub)
    ex.add_node(sub_node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    for k in range(n):
        m = LaserScan(ranges=[1.0] * 720)
        m.header.stamp.nanosec = k
        pub.publish(m)
        time.sleep(0.002)
    time.sleep(1.0)
    out = {"sent": n, "received": len(got), "message_lost_events": len(lost), "message_lost_count": sum(lost),
           "rmw": rclpy.get_rmw_implementation_identifier()}
    stop.set()
    spinner.join()
    ex.shutdown()
    for node, ctx in ((sub_node, ctx_sub), (pub_node, ctx_pub)):
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return out


# ------------------------------------------------------------------------------------------------- one run
def _proc_cpu(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    return (int(parts[11]) + int(parts[12])) / TICK


def _node_pids(launcher: int) -> dict[str, int]:
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if int(stat[1]) != launcher:
            continue
        for name, module in NODES.items():
            if module.encode() in cmd:
                out[name] = int(d.name)
    return out


def _wait_file(path: Path, timeout: float, procs) -> None:
    deadline = time.monotonic() + timeout
    while not path.is_file():
        for p in procs:
            if p.poll() is not None:
                raise RuntimeError(f"{p.args[:6]} exited with {p.returncode} while waiting for {path.name}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out after {timeout} s waiting for {path.name}")
        time.sleep(0.05)


def _int(d: dict, key: str) -> int | None:
    try:
        return int(d[key])
    except (KeyError, ValueError):
        return None


def run_one(factor: float, seconds: float, bag: Path, env: dict, work: Path) -> dict:
    me = [sys.executable, str(Path(__file__).resolve())]
    tag = f"x{factor:g}"
    feed_json, recv_json = work / f"feed_{tag}.json", work / f"recv_{tag}.json"
    for p in (feed_json, recv_json, Path(str(recv_json) + ".ready"), Path(str(feed_json) + ".start")):
        p.unlink(missing_ok=True)
    log = open(work / f"launch_{tag}.log", "w")
    launcher = subprocess.Popen([sys.executable, "-m", "gaitstab_ros.cli", "launch", str(ROOT / "config" / "graph.yaml")],
                                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    procs = [launcher]
    try:
        recv = subprocess.Popen(me + ["--role", "receive", "--out", str(recv_json), "--feed-json", str(feed_json)],
                                env=env)
        procs.append(recv)
        _wait_file(Path(str(recv_json) + ".ready"), 180, procs)
        fed = subprocess.Popen(me + ["--role", "feed", "--bag", str(bag), "--factor", str(factor), "--seconds",
                                     str(seconds), "--out", str(feed_json)], env=env)
        procs.append(fed)
        _wait_file(Path(str(feed_json) + ".start"), 120, procs)
        start = json.loads(Path(str(feed_json) + ".start").read_text())["start"]
        pids = _node_pids(launcher.pid)
        while time.time() < start:
            time.sleep(0.01)
        cpu0 = {n: _proc_cpu(p) for n, p in pids.items()}
        load0 = os.getloadavg()
        while time.time() < start + seconds:
            time.sleep(0.05)
        cpu = {n: (_proc_cpu(p) - cpu0[n]) / seconds for n, p in pids.items()}
        load1 = os.getloadavg()
        if fed.wait(timeout=120) != 0:
            raise RuntimeError("the feeder failed")
        if recv.wait(timeout=120) != 0:
            raise RuntimeError("the receiver failed")
    finally:
        for p in procs[1:]:
            if p.poll() is None:
                p.kill()
                p.wait()
        if launcher.poll() is None:
            launcher.send_signal(signal.SIGINT)
            try:
                launcher.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(launcher.pid, signal.SIGKILL)
                launcher.wait()
        log.close()
    feed_r, recv_r = json.loads(feed_json.read_text()), json.loads(recv_json.read_text())
    got = recv_r["got"]
    scans = set(feed_r["scan_stamps"])
    first: dict[int, tuple] = {}  # scan stamp -> the first fall_risk for it (a later heartbeat may repeat it)
    for t_pub, t_rx, stamp, state, reasons in got["fall_risk"]:
        if stamp in scans:
            first.setdefault(stamp, (t_pub, t_rx, state, reasons))
    age = np.array([(t_pub - s) * 1e-9 for s, (t_pub, _, _, _) in first.items()]) * 1e3
    age_rx = np.array([(t_rx - s) * 1e-9 for s, (_, t_rx, _, _) in first.items()]) * 1e3
    safe = [((t_pub - s) * 1e-9, (t_rx - s) * 1e-9) for t_pub, t_rx, s, state, _ in got["fall_risk"] if state == 0]
    states = {n: sum(1 for *_, st, _ in got["fall_risk"] if st == k) for k, n in enumerate(("SAFE", "FALL_RISK",
                                                                                           "UNKNOWN"))}
    diag = recv_r["diagnostics"]
    legs = next((v[3] for k, v in diag.items() if k.startswith("leg_tracker")), {})
    com = next((v[3] for k, v in diag.items() if k.startswith("com_estimator")), {})
    pred = next((v[3] for k, v in diag.items() if k.startswith("stability_predictor")), {})
    return {
        "factor": factor, "seconds": seconds, "scan_rate_hz": 1.0 / feed_r["scan_period"],
        "load_avg": [load0[0], load1[0]], "feeder_lag_ms": feed_r["lag_ms"], "sent": feed_r["sent"],
        "gait_state_out": _int(legs, "scans received"),  # one gait_state per scan received
        "com_state_out": _int(com, "estimates"),  # one com_state per estimate (the pipeline's counter)
        "fall_risk_messages": len(got["fall_risk"]), "fall_risk_stamps": len(first), "states": states,
        "fall_risk_age_ms": {"p50": float(np.percentile(age, 50)), "p99": float(np.percentile(age, 99)),
                             "max": float(age.max())} if len(age) else {},
        "fall_risk_age_at_receipt_ms": {"p50": float(np.percentile(age_rx, 50)),
                                        "p99": float(np.percentile(age_rx, 99)),
                                        "max": float(age_rx.max())} if len(age_rx) else {},
        "safe": len(safe), "safe_older_than_max_input_age": sum(1 for a, _ in safe if a > MAX_INPUT_AGE),
        "safe_received_older_than_max_input_age": sum(1 for _, a in safe if a > MAX_INPUT_AGE),
        "safe_age_max_ms": max(a for a, _ in safe) * 1e3 if safe else None,
        "leg_tracker": {k: _int(legs, k) for k in ("scans received", "scans dropped", "scans late")},
        "com_estimator": {k: _int(com, k) for k in ("gait_state received", "gait_state dropped", "gait_state late",
                                                     "depth images received", "depth images dropped",
                                                     "depth images late", "body_keypoints dropped",
                                                     "body_keypoints late")},
        "stability_predictor": {k: v for k, v in pred.items() if "latency" in k or "callback" in k or k in (
            "frames", "unpaired", "resets", "heartbeats", "stale_at_publish", "published")},
        "warn_seen": recv_r["warn_seen"], "warn_messages": recv_r["warn_messages"],
        "cpu_share": cpu,
    }


def _table(results: list[dict]) -> str:
    rows = [("rate (laser / camera)", lambda r: f"{r['factor']:g}x ({r['scan_rate_hz']:.0f} / {30 * r['factor']:.0f} Hz)"),
            ("scans sent", lambda r: str(r["sent"]["/scan"])),
            ("camera frames sent", lambda r: str(r["sent"]["/camera/depth/image_raw"])),
            ("leg_tracker: scans received / dropped / late",
             lambda r: " / ".join(str(r["leg_tracker"][k]) for k in ("scans received", "scans dropped", "scans late"))),
            ("gait_state out", lambda r: str(r["gait_state_out"])),
            ("com_estimator: gait_state dropped / late",
             lambda r: f"{r['com_estimator']['gait_state dropped']} / {r['com_estimator']['gait_state late']}"),
            ("com_estimator: depth images received / dropped / late",
             lambda r: " / ".join(str(r["com_estimator"][k]) for k in ("depth images received", "depth images dropped",
                                                                       "depth images late"))),
            ("com_state out", lambda r: str(r["com_state_out"])),
            ("scans with a fall_risk", lambda r: str(r["fall_risk_stamps"])),
            ("fall_risk SAFE / FALL_RISK / UNKNOWN messages",
             lambda r: " / ".join(str(r["states"][k]) for k in ("SAFE", "FALL_RISK", "UNKNOWN"))),
            ("fall_risk age at publishing p50 / p99 / max [ms]",
             lambda r: " / ".join(f"{r['fall_risk_age_ms'].get(k, float('nan')):.1f}" for k in ("p50", "p99", "max"))),
            ("fall_risk age at receipt p50 / p99 [ms]",
             lambda r: " / ".join(f"{r['fall_risk_age_at_receipt_ms'].get(k, float('nan')):.1f}" for k in ("p50", "p99"))),
            ("SAFE older than max_input_age (0.25 s) at publishing", lambda r: f"**{r['safe_older_than_max_input_age']}**"),
            ("SAFE older than max_input_age at receipt", lambda r: str(r["safe_received_older_than_max_input_age"])),
            ("SAFE age at publishing max [ms]", lambda r: f"{r['safe_age_max_ms'] or float('nan'):.1f}"),
            ("predictor diagnostics: decision latency p50 / p99 [ms]",
             lambda r: f"{r['stability_predictor'].get('decision latency p50 [ms]', '-')} / "
                       f"{r['stability_predictor'].get('decision latency p99 [ms]', '-')}"),
            ("CPU share leg / com / predictor",
             lambda r: " / ".join(f"{r['cpu_share'].get(n, float('nan')):.2f}" for n in NODES)),
            ("feeder lag p99 [ms]; load average 1-min", lambda r: f"{r['feeder_lag_ms']['p99']:.1f}; "
                                                              f"{r['load_avg'][0]:.1f}-{r['load_avg'][1]:.1f}")]
    lines = ["| | " + " | ".join(f"{r['factor']:g}x" for r in results) + " |",
             "|---|" + "---:|" * len(results)]
    for name, fn in rows:
        lines.append(f"| {name} | " + " | ".join(fn(r) for r in results) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factors", type=float, nargs="+", default=[1.0, 2.0, 5.0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--probe-message-lost", action="store_true",
                    help="only check whether DDS's message-lost event counts the samples a slow subscriber loses")
    ap.add_argument("--role", choices=("run", "feed", "receive"), default="run", help=argparse.SUPPRESS)
    ap.add_argument("--bag", default="", help=argparse.SUPPRESS)
    ap.add_argument("--factor", type=float, default=1.0, help=argparse.SUPPRESS)
    ap.add_argument("--out", default="", help=argparse.SUPPRESS)
    ap.add_argument("--feed-json", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "feed":
        return feed(args)
    if args.role == "receive":
        return receive(args)

    from gaitstab_ros.cli.demo_cmd import sample_bag
    from gaitstab_ros.launch.domain import claim_domain

    env = {k: v for k, v in os.environ.items() if k not in LEAKY}
    env.update(LOCAL_ENV)
    domain, chosen = claim_domain(env)
    if args.probe_message_lost:
        os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", *LOCAL_ENV)})
        for k in LEAKY:
            os.environ.pop(k, None)
        print(json.dumps(probe_message_lost()))
        return 0
    print(f"DDS domain {domain} ({'free on this host' if chosen else 'ROS_DOMAIN_ID'}); "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}", flush=True)
    work = ROOT / "out" / "bench_overload"
    work.mkdir(parents=True, exist_ok=True)
    bag = sample_bag(ROOT / "out")
    results = []
    for f in args.factors:
        print(f"{f:g}x the sensor rates for {args.seconds:g} s ...", flush=True)
        r = run_one(f, args.seconds, bag, env, work)
        results.append(r)
        print(json.dumps({k: r[k] for k in ("sent", "leg_tracker", "com_estimator", "gait_state_out",
                                            "fall_risk_stamps", "states", "fall_risk_age_ms", "fall_risk_age_at_receipt_ms",
                                            "safe_older_than_max_input_age", "safe_received_older_than_max_input_age",
                                            "stability_predictor", "cpu_share", "feeder_lag_ms", "load_avg")}), flush=True)
    print(_table(results))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"results": results}, indent=1, default=float) + "\n")
    bad = sum(r["safe_older_than_max_input_age"] for r in results)
    if bad:
        print(f"FAIL: {bad} SAFE older than max_input_age", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
