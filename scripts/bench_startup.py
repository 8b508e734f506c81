#!/usr/bin/env python3
"""Start-up time and memory of every node (issue 16; results: docs/performance.md).

    .venv/bin/python scripts/bench_startup.py [--runs 3] [--nodes stability_predictor ...] [--json FILE]
                                              [--root DIR]

Each node is started as the launcher starts it (``python -m gaitstab_nodes.<module> --ros-args --params-file
config/<node>.yaml``), alone in a DDS domain of its own (``claim_domain``; discovery kept on this host),
with a probe node of this process in the same domain, created before the node starts so that its own start
is not counted. Times are from ``Popen`` to:

* up: the node's first log line, written at the end of its constructor (parameters read, model loaded and
  verified, publishers and subscriptions created; the predictor's "model ... loaded"): its own start-up;
* ready: every publisher and subscription of the node is on the ROS graph (what the probe discovers): up plus
  DDS discovery, which alone takes 0.0-2.5 s on this host for a trivial rclpy node as well;
* first decision (stability_predictor): the first ``fall_risk`` for a frame the probe sent. The probe sends a
  gait_state + com_state pair every 28 ms (35.7 Hz, the laser's rate) from before the node starts;
* model decision (stability_predictor): the first SAFE / FALL_RISK, i.e. the model's output after the
  configured warm-up (40 frames = 1.1 s of input once the first frame is in).

VmRSS (and the peak, VmHWM) are read from ``/proc/<pid>/status`` 1 s after ready (the predictor: after 1 s of
model decisions); "torch" says whether any torch library is mapped into the process (``/proc/<pid>/maps``).
``--root DIR`` runs the nodes of another checkout (e.g. ``git archive HEAD | tar -x -C DIR`` for a before/after
comparison): its ``gaitstab_ros``, ``nodes``, ``config`` and ``models``, with this venv.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# node name -> (module, published topics, subscribed topics)
NODES = {
    "leg_tracker": ("leg_tracker_node", ["/gait_state", "/diagnostics"], ["/scan"]),
    "com_estimator": ("com_estimator_node", ["/com_state", "/diagnostics"],
                      ["/camera/depth/camera_info", "/camera/depth/image_raw", "/body_keypoints", "/gait_state"]),
    "stability_predictor": ("stability_node", ["/fall_risk", "/diagnostics", "/markers"],
                            ["/gait_state", "/com_state"]),
    "pose_detector": ("pose_detector_node", ["/body_keypoints"], ["/camera/color/image_raw"]),
}
FRAME_PERIOD = 0.028  # s, 35.7 Hz


def _status(pid: int) -> dict[str, float]:
    """VmRSS and VmHWM of a process [MiB]."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key = line.split(":")[0]
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(line.split()[1]) / 1024.0
    return out


def _torch_mapped(pid: int) -> bool:
    with open(f"/proc/{pid}/maps") as f:
        return any("/torch/" in line or "libtorch" in line for line in f)


class Probe:
    """A node of this process in the benchmarked node's domain: sees the graph, feeds the predictor."""

    def __init__(self, domain: int):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from gaitstab_msgs.msg import CenterOfMass, FallRisk, GaitState
        from gaitstab_nodes.qos import STATE_QOS

        self.rclpy, self.GaitState, self.CenterOfMass, self.FallRisk = rclpy, GaitState, CenterOfMass, FallRisk
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bench_startup_probe", context=self.ctx)
        self.gait_pub = self.node.create_publisher(GaitState, "/gait_state", STATE_QOS)
        self.com_pub = self.node.create_publisher(CenterOfMass, "/com_state", STATE_QOS)
        self.received: list[tuple[float, object]] = []
        self.node.create_subscription(FallRisk, "/fall_risk", lambda m: self.received.append((time.monotonic(), m)),
                                      QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.sent: set[tuple[int, int]] = set()

    def on_graph(self, name: str, pubs: list[str], subs: list[str]) -> bool:
        def has(infos):
            return any(i.node_name == name for i in infos)

        return (all(has(self.node.get_publishers_info_by_topic(t)) for t in pubs)
                and all(has(self.node.get_subscriptions_info_by_topic(t)) for t in subs))

    def send(self) -> None:
        stamp = self.node.get_clock().now().to_msg()
        g = self.GaitState()
        g.session_id = 1
        g.header.stamp, g.header.frame_id = stamp, "base_link"
        g.left.x, g.left.y, g.right.x, g.right.y = -0.5, 0.1, -0.55, -0.1
        g.phase, g.status = 1, self.GaitState.TRACKING
        g.left.visible = g.right.visible = True
        c = self.CenterOfMass()
        c.header.stamp, c.header.frame_id = stamp, "base_link"
        c.x, c.y, c.status, c.session_id = -0.45, 0.0, self.CenterOfMass.OK, 1
        self.gait_pub.publish(g)
        self.com_pub.publish(c)
        self.sent.add((stamp.sec, stamp.nanosec))

    def ours(self):
        return [(t, m) for t, m in self.received if (m.header.stamp.sec, m.header.stamp.nanosec) in self.sent]

    def reset(self) -> None:
        self.received.clear()
        self.sent.clear()

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _node_env(domain: int, root: Path | None) -> tuple[dict, Path]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    for var in ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_LOCALHOST_ONLY"):
        env.pop(var, None)
    if root is None:
        return env, ROOT
    shim = Path(tempfile.mkdtemp(prefix="bench_startup_"))  # gaitstab_nodes -> <root>/nodes
    atexit.register(shutil.rmtree, shim, ignore_errors=True)
    (shim / "gaitstab_nodes").symlink_to(root / "nodes")
    env["PYTHONPATH"] = os.pathsep.join([str(shim), str(root)])
    env["GAITSTAB_ROOT"] = str(root)
    return env, root


def run_once(name: str, probe: Probe, env: dict, cwd: Path, timeout: float = 60.0) -> dict:
    module, pubs, subs = NODES[name]
    predictor = name == "stability_predictor"
    probe.reset()
    cmd = [sys.executable, "-m", f"gaitstab_nodes.{module}", "--ros-args", "--params-file",
           str(cwd / "config" / f"{name}.yaml")]
    next_send = time.monotonic()
    t0, t0_wall = time.monotonic(), time.time()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
    row: dict = {"node": name}
    try:
        end, settle_at = t0 + timeout, None
        while time.monotonic() < end:
            now = time.monotonic()
            if predictor and now >= next_send:
                probe.send()
                next_send += FRAME_PERIOD
            probe.ex.spin_once(timeout_sec=0.002)
            if proc.poll() is not None:
                time.sleep(0.2)
                row["error"] = f"exited with {proc.returncode}: {[line.strip() for line in lines[-1:]]}"
                return row
            now = time.monotonic()
            if "up_s" not in row:
                stamp = _first_log_stamp(lines)
                if stamp is not None:
                    row["up_s"] = stamp - t0_wall
            if "ready_s" not in row and probe.on_graph(name, pubs, subs):
                row["ready_s"] = now - t0
            if predictor:
                ours = probe.ours()
                if ours and "first_decision_s" not in row:
                    row["first_decision_s"] = ours[0][0] - t0
                model = [t for t, m in ours if m.state in (probe.FallRisk.SAFE, probe.FallRisk.FALL_RISK)]
                if model and "model_decision_s" not in row:
                    row["model_decision_s"] = model[0] - t0
                done = "model_decision_s" in row and "ready_s" in row
            else:
                done = "ready_s" in row
            if done and settle_at is None:
                settle_at = now + 1.0
            if settle_at is not None and now >= settle_at:
                row.update({k: round(v, 1) for k, v in _status(proc.pid).items()})
                row["torch"] = _torch_mapped(proc.pid)
                return row
        row["error"] = f"not ready within {timeout} s"
        return row
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _first_log_stamp(lines: list[str]) -> float | None:
    """The wall-clock stamp of the first ``[INFO] [<sec>.<nsec>] [node]: ...`` line."""
    for line in list(lines):
        parts = line.split("[")
        if len(parts) > 2 and parts[1].startswith("INFO"):
            try:
                return float(parts[2].split("]")[0])
            except ValueError:
                continue
    return None


def _summary(rows: list[dict]) -> dict:
    """Median and max of each timing / memory over the runs of one node."""
    out = {"node": rows[0]["node"], "runs": len(rows)}
    errors = [r["error"] for r in rows if "error" in r]
    if errors:
        out["errors"] = errors
    good = [r for r in rows if "error" not in r]
    for key in ("up_s", "ready_s", "first_decision_s", "model_decision_s", "VmRSS", "VmHWM"):
        vals = [r[key] for r in good if key in r]
        if vals:
            out[key] = {"median": statistics.median(vals), "max": max(vals)}
    out["torch"] = any(r.get("torch") for r in good)
    return out


def _cell(s: dict, key: str, digits: int) -> str:
    v = s.get(key)
    return "" if v is None else f"{v['median']:.{digits}f} ({v['max']:.{digits}f})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--nodes", nargs="+", choices=list(NODES), default=list(NODES))
    ap.add_argument("--root", type=Path, default=None, help="another checkout whose nodes to start")
    ap.add_argument("--probe-age", type=float, default=4.0,
                    help="seconds the probe runs before the first start (past its initial DDS announcements)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--dds-profile", choices=("gaitstab", "default"), default="gaitstab",
                    help="DDS discovery settings of the probe and the nodes: config/fastdds_discovery.xml (as the "
                         "launcher and the nodes apply it) or Fast DDS's defaults (GAITSTAB_DDS_PROFILE=none)")
    args = ap.parse_args(argv)

    from gaitstab_ros.launch.dds import PROFILE_VARS, apply_discovery_profile, profile_line

    for var in PROFILE_VARS:  # one process reads its profile once: the probe and the nodes use the same
        os.environ.pop(var, None)
    if args.dds_profile == "default":
        os.environ["GAITSTAB_DDS_PROFILE"] = "none"
    else:
        os.environ.pop("GAITSTAB_DDS_PROFILE", None)
        apply_discovery_profile()

    from gaitstab_ros.launch.domain import claim_domain

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores; nodes of "
          f"{args.root or ROOT}; {profile_line()}", flush=True)
    results, summaries = {}, []
    for name in args.nodes:
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        domain, _ = claim_domain(env)
        node_env, cwd = _node_env(domain, args.root.resolve() if args.root else None)
        probe = Probe(domain)
        wait_until = time.monotonic() + args.probe_age
        while time.monotonic() < wait_until:  # a peer that has run a while, as the graph's other nodes
            probe.ex.spin_once(timeout_sec=0.05)
        try:
            rows = []
            for i in range(args.runs):
                rows.append(run_once(name, probe, node_env, cwd))
                print(f"  {name} run {i + 1} (domain {domain}): {rows[-1]}", flush=True)
        finally:
            probe.close()
        results[name] = rows
        summaries.append(_summary(rows))
    print(f"\nload average {os.getloadavg()[0]:.2f} (1 min); median (max) over {args.runs} runs\n")
    print("| node | start to up [s] | start to ready over DDS [s] | start to first decision [s] | "
          "start to model decision [s] | VmRSS [MiB] | VmHWM [MiB] | torch loaded |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for s in summaries:
        print(f"| {s['node']} | {_cell(s, 'up_s', 2)} | {_cell(s, 'ready_s', 2)} | {_cell(s, 'first_decision_s', 2)} | "
              f"{_cell(s, 'model_decision_s', 2)} | {_cell(s, 'VmRSS', 1)} | {_cell(s, 'VmHWM', 1)} | "
              f"{'yes' if s['torch'] else 'no'} |" + (f" errors: {s['errors']}" if "errors" in s else ""))
    if args.json:
        args.json.write_text(json.dumps({"runs": results, "summary": summaries}, indent=2) + "\n")
    return 1 if any("errors" in s for s in summaries) else 0


if __name__ == "__main__":
    sys.exit(main())
