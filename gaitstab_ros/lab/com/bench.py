"""Timing of the CoM estimator's parts on synthetic inputs (no bags, no ROS): the UKF step, the per-frame
pipeline work, and the pose detector per 640 x 480 frame.

Each function returns a dict of statistics in milliseconds over ``n`` timed repetitions after a warm-up.
Run pinned to one core (``taskset -c 1``, or ``--cpu 1`` of ``gaitstab bench com``); the machine's load
average goes with the numbers (:func:`machine_note`).
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any, Callable

import numpy as np

from gaitstab_ros.lab.com import synthetic as S
from gaitstab_ros.com.config import build_pipeline, defaults
from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig
from gaitstab_ros.com.types import DepthFrame
from gaitstab_ros.com.ukf import ComUkf

MS, LASER_NS, CAMERA_NS = 1e-3, 28_000_000, 33_333_333
T0 = 1_700_000_000 * 1_000_000_000


def machine_note() -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except AttributeError:
        cpus = []
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, pinned to {cpus}, "
            f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


def _stats(samples_s: list[float], cpu_s: list[float] | None = None) -> dict[str, float]:
    """Wall-time statistics [ms] of ``samples_s`` [s], and with ``cpu_s`` [s] the median and p99 of the
    process's CPU time, all its threads (what the code costs, without the time slices other processes took
    meanwhile)."""
    a = np.asarray(samples_s) / MS
    out = {"n": int(a.size), "median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)),
           "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()), "mean_ms": float(a.mean())}
    if cpu_s is not None:
        c = np.asarray(cpu_s) / MS
        out.update(cpu_median_ms=float(np.median(c)), cpu_p99_ms=float(np.percentile(c, 99)))
    return out


def _time(fn: Callable[[int], Any], n: int, warmup: int) -> dict[str, float]:
    """``fn(k)`` for ``warmup`` untimed then ``n`` timed repetitions: wall and process CPU time per call."""
    for k in range(warmup):
        fn(k)
    wall, cpu = [], []
    for k in range(n):
        c, t = time.process_time(), time.perf_counter()
        fn(warmup + k)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return _stats(wall, cpu)


def ukf_step(model: str = "paper", n: int = 3000, warmup: int = 200, seed: int = 0) -> dict[str, float]:
    """One predict (one LRF period, 28 ms) plus one update of the CoM UKF, with the project's defaults."""
    cfg = build_pipeline({**defaults(), "motion_model": model}).tracker.ukf_cfg  # the node's UKF, as configured
    f = ComUkf(cfg)
    f.initialise([-0.6, 0.0])
    z = np.random.default_rng(seed).normal([-0.6, 0.0], 0.02, (n + warmup, 2))

    def step(k: int) -> None:
        f.predict(LASER_NS * 1e-9)
        f.update(z[k])
    return _time(step, n, warmup)


def pipeline_frame(depth_size: tuple[int, int] = (80, 60), n: int = 500, warmup: int = 30,
                   seed: int = 0) -> dict[str, float]:
    """The estimator's work for one camera frame without the detector: depth conversion from 16UC1
    millimetres, pairing, CoM detection, UKF update, and the 1-2 gait_state estimates until the next frame."""
    cam = S.SyntheticCamera(depth_width=depth_size[0], depth_height=depth_size[1])
    p = build_pipeline()
    p.measurer = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    p.set_camera_info(cam.depth_intrinsics)
    rng = np.random.default_rng(seed)
    coms = [(-0.6 + 0.03 * np.sin(k / 8), 0.02 * np.cos(k / 11)) for k in range(n + warmup)]
    frames = [S.keypoint_frame(T0 + k * CAMERA_NS, c, cam, pixel_sigma=2.0, rng=rng) for k, c in enumerate(coms)]
    depth_mm = [S.to_uint16_mm(S.render_depth(c, cam)) for c in coms[:8]]  # rendering is not timed
    from gaitstab_ros.com.depth import depth_to_metres

    next_gait = [T0]

    def frame(k: int) -> None:
        t = T0 + k * CAMERA_NS
        p.add_depth(DepthFrame(t, depth_to_metres(depth_mm[k % len(depth_mm)], "16UC1")))
        p.add_keypoints(frames[k])
        while next_gait[0] <= t + CAMERA_NS:
            p.estimate(next_gait[0])
            next_gait[0] += LASER_NS
    return _time(frame, n, warmup)


def detector_frame(static_image_mode: bool = False, n: int = 60, warmup: int = 5) -> dict[str, Any]:
    """MediaPipe Pose on one 640 x 480 RGB frame (a real photograph shipped with matplotlib, padded to
    640 x 480 and shifted a little each frame so tracking mode has work to do)."""
    import matplotlib
    from matplotlib import image as mpimg

    from gaitstab_ros.com.mediapipe_backend import MediaPipeDetector

    photo = mpimg.imread(os.path.join(matplotlib.get_data_path(), "sample_data", "grace_hopper.jpg"))
    h, w = photo.shape[:2]
    scale = 480 / h
    import cv2

    small = cv2.resize(np.ascontiguousarray(photo), (int(w * scale), 480))
    canvas = np.zeros((480, 640, 3), np.uint8)
    x0 = (640 - small.shape[1]) // 2
    canvas[:, x0:x0 + small.shape[1]] = small
    frames = [np.roll(canvas, k % 7 - 3, axis=1) for k in range(8)]
    found = [0]
    with MediaPipeDetector(static_image_mode=static_image_mode) as det:
        def run(k: int) -> None:
            found[0] += det.detect(frames[k % len(frames)]) is not None
        stats = _time(run, n, warmup)
    stats["found_share"] = found[0] / (n + warmup)
    return stats
