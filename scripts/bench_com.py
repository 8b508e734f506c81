#!/usr/bin/env python3
"""Benchmarks of the CoM estimator, on one core (pin it: ``taskset -c 1``):

1. UKF predict + update (target <= 0.2 ms), both motion models;
2. the com_estimator node's work per camera frame without the detector (target <= 1 ms): the node's own
   message conversions (``gaitstab_nodes.convert``: depth Image 16UC1 -> metres, BodyKeypoints -> core,
   ComEstimate -> CenterOfMass) around the pipeline (pairing, CoM detection, UKF update) and the 1-2
   gait_state estimates until the next frame; depth 80 x 60 (the simulator's) and 640 x 480 (a Kinect's);
   DDS transport is not included;
3. the MediaPipe pose detector per 640 x 480 frame, tracking and static-image mode (if installed).

Usage::

    taskset -c 1 .venv/bin/python scripts/bench_com.py [--json FILE] [--frames N] [--detector-frames N]

The machine's load average is printed with the numbers (the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def node_frame(depth_size: tuple[int, int], n: int, warmup: int = 30) -> dict:
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import Image

    from gaitstab_nodes import convert
    from gaitstab_ros.lab.com import bench
    from gaitstab_ros.lab.com import synthetic as S
    from gaitstab_ros.com.config import build_pipeline
    from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig

    cam = S.SyntheticCamera(depth_width=depth_size[0], depth_height=depth_size[1])
    p = build_pipeline()
    p.measurer = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    p.set_camera_info(cam.depth_intrinsics)
    rng = np.random.default_rng(0)
    coms = [(-0.6 + 0.03 * np.sin(k / 8), 0.02 * np.cos(k / 11)) for k in range(n + warmup)]

    def stamp(t_ns: int) -> Time:
        return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)

    depth_msgs, kp_msgs = [], []
    for k, c in enumerate(coms):
        t = bench.T0 + k * bench.CAMERA_NS
        if k < 8:
            mm = S.to_uint16_mm(S.render_depth(c, cam))
            m = Image()
            m.header.stamp, m.header.frame_id = stamp(t), "camera_depth_optical_frame"
            m.height, m.width, m.encoding, m.step = mm.shape[0], mm.shape[1], "16UC1", mm.shape[1] * 2
            m.data = mm.tobytes()
            depth_msgs.append(m)
        f = S.keypoint_frame(t, c, cam, pixel_sigma=2.0, rng=rng)
        hdr = depth_msgs[0].header
        kp = convert.body_keypoints_to_msg(f.names, f.uv, f.confidence, f.width, f.height, hdr)
        kp.header.stamp = stamp(t)
        kp_msgs.append(kp)
    next_gait = [bench.T0]

    def frame(k: int) -> None:
        t = bench.T0 + k * bench.CAMERA_NS
        d = depth_msgs[k % len(depth_msgs)]
        d.header.stamp = kp_msgs[k].header.stamp
        p.add_depth(convert.depth_from_msg(d))
        p.add_keypoints(convert.keypoints_from_msg(kp_msgs[k]))
        while next_gait[0] <= t + bench.CAMERA_NS:
            st = stamp(next_gait[0])
            convert.center_of_mass_to_msg(p.estimate(convert.stamp_ns(st)), st)
            next_gait[0] += bench.LASER_NS
    return bench._time(frame, n, warmup)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--detector-frames", type=int, default=60)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    from gaitstab_ros.cli.com_bench import collect, row

    out = collect(args)
    out["node"] = {}
    for size in ((80, 60), (640, 480)):
        r = out["node"][f"{size[0]}x{size[1]}"] = node_frame(size, args.frames)
        print(row(f"node per frame incl. msg conversion, {size[0]}x{size[1]}", r))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"results: {args.json}")
    return 0


if __name__ == "__main__":
    t = time.time()
    rc = main()
    print(f"({time.time() - t:.0f} s)", file=sys.stderr)
    sys.exit(rc)
