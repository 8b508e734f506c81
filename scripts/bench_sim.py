#!/usr/bin/env python3
"""Simulator speed: simulated seconds per second of CPU time on one core, default sensors.

Stages (one subject, default profile of the sample bag):
  walk+gt   walker dynamics and per-scan ground truth (phase, shanks, feet, CoM, margins, labels)
  lrf       + LRF scans (ray casting and driver noise)
  camera    + camera: keypoints, depth rendering and depth noise (80 x 60), as the session runs them
  bag       + building the messages and writing the compressed mcap bag (end to end, what `simulate` does)
  writer    of which the bag writer alone (rosbags mcap + zstd), fed the same messages

Usage: taskset -c 0 .venv/bin/python scripts/bench_sim.py [--duration 60] [--repeat 3] [--hog]
(``--hog``: a busy loop pinned to every other core during the runs, for the figure "beside a busy core".)
CPU time (time.process_time) is reported because the machine may be shared; wall time is printed too, and
the load average before and after (other processes on the same core slow the CPU time down as well).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.bag import BagReader, BagWriter, typestore  # noqa: E402
from gaitstab_ros.sim import body as bodymod  # noqa: E402
from gaitstab_ros.sim.dataset import sample_subject  # noqa: E402
from gaitstab_ros.sim.rgbd import DepthRenderer, KeypointDetector, depth_measure  # noqa: E402
from gaitstab_ros.sim.scene import make_room  # noqa: E402
from gaitstab_ros.sim.session import (SensorSetup, _camera_frame, body_ellipsoids, camera_planes, ground_truth,  # noqa: E402
                                      scan_times, simulate_scans, simulate_session)
from gaitstab_ros.sim.gait_walker import simulate_walk  # noqa: E402


def stages(duration: float, seed: int = 0) -> dict[str, float]:
    """CPU seconds of each stage (cumulative costs are summed by the caller)."""
    subj, setup = sample_subject(), SensorSetup()
    P = time.process_time
    out = {}
    t = P()
    traj = simulate_walk(subj, duration, np.random.default_rng(seed))
    ts = scan_times(duration, setup.lrf, np.random.default_rng(seed + 1))
    gt = ground_truth(traj, ts, setup)
    out["walk+gt"] = P() - t
    t = P()
    room = make_room(float(traj.rollator[-1, 0]) + 5, np.random.default_rng(seed + 2))
    simulate_scans(gt, subj, setup, room, np.random.default_rng(seed + 3))
    out["lrf"] = P() - t
    t = P()
    cc, cam = setup.camera, setup.rollator.camera
    ct = np.arange(0.0, duration, 1.0 / cc.rate)
    kp = bodymod.upper_body_at(traj, ct, setup.rollator)
    rol = traj.rollator_at(ct)
    kp_bl = {n: kp[n] - np.column_stack([rol, np.zeros(len(ct))]) for n in bodymod.KEYPOINT_NAMES}
    centres, quads = body_ellipsoids(kp_bl, subj, cam)
    planes = camera_planes(cam, room, rol[:, 1])
    renderer = DepthRenderer(cc)
    rng = np.random.default_rng(seed + 4)
    det = KeypointDetector(bodymod.KEYPOINT_NAMES, subj.detection, cc, rng)
    pts = _camera_frame(np.stack([kp_bl[n] for n in bodymod.KEYPOINT_NAMES], 1), cam)
    for i in range(0, len(ct), 64):
        depth_measure(renderer.render(centres[i:i + 64], quads[i:i + 64], planes[i:i + 64]), cc, subj.detection, rng)
        det.detect_frames(pts[i:i + 64])
    out["camera"] = P() - t
    with tempfile.TemporaryDirectory() as tmp:
        t, w = P(), time.perf_counter()
        simulate_session(subj, duration, seed, Path(tmp) / "b", setup)
        out["end_to_end"] = P() - t
        out["end_to_end_wall"] = time.perf_counter() - w
        with BagReader(Path(tmp) / "b") as bag:
            msgs = [(m.topic, m.msgtype, m.timestamp, m.data) for m in bag.messages()]
        t = P()
        with BagWriter(Path(tmp) / "w") as writer:
            for topic, msgtype, stamp, data in msgs:
                writer.write(topic, msgtype, stamp, data)
        out["writer"] = P() - t
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description="simulated seconds per CPU second, default sensors")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--hog", action="store_true",
                    help="keep a CPU-bound process busy on every other core of this process's CPU set during the "
                         "runs (issue 18: the simulator beside a busy core); pin this process, e.g. taskset -c 0")
    args = ap.parse_args()
    hogs = _start_hogs() if args.hog else []
    try:
        return _run(args)
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def _start_hogs() -> list:
    """One busy loop per core outside this process's affinity (all other cores of the machine)."""
    import subprocess

    mine = os.sched_getaffinity(0)
    others = sorted(set(range(os.cpu_count() or 1)) - mine)
    if not others:
        raise SystemExit("--hog: this process may run on every core; pin it first (taskset -c 0 ...)")
    hogs = []
    for cpu in others:
        p = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        os.sched_setaffinity(p.pid, {cpu})
        hogs.append(p)
    print(f"CPU hogs on core(s) {others}; this process on {sorted(mine)}", flush=True)
    return hogs


def _run(args) -> int:
    load0 = os.getloadavg()
    simulate_walk(sample_subject(), 2.0, np.random.default_rng(0))  # warm caches / imports
    typestore()
    runs = [stages(args.duration, seed=k) for k in range(args.repeat)]
    best = {k: min(r[k] for r in runs) for k in runs[0]}
    load1 = os.getloadavg()
    d = args.duration
    sensors = best["walk+gt"] + best["lrf"] + best["camera"]
    print(f"simulated {d:.0f} s of the sample subject, best of {args.repeat} (CPU seconds, one core)")
    print(f"  walk + ground truth     {best['walk+gt']:6.2f} s   {d / best['walk+gt']:7.1f} x real time")
    print(f"  + LRF                   {best['lrf']:6.2f} s   (walk+gt+LRF {d / (best['walk+gt'] + best['lrf']):.1f} x)")
    print(f"  + RGB-D camera          {best['camera']:6.2f} s   (all sensors in memory {d / sensors:.1f} x)")
    print(f"  end to end, bag written {best['end_to_end']:6.2f} s   {d / best['end_to_end']:7.1f} x real time"
          f"  (wall {best['end_to_end_wall']:.2f} s)")
    print(f"    of which bag writer   {best['writer']:6.2f} s   (rosbags mcap + zstd of the same messages)")
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f} (1 min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
