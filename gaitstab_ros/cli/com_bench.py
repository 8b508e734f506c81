"""``gaitstab bench com``: UKF predict + update, the estimator's per-frame work without the detector, and the
pose detector per 640 x 480 frame (if MediaPipe is installed).

Pin it to one core for the one-core figures (``taskset -c 1 gaitstab bench com`` or ``--cpu 1``); the
machine's load is printed with the results. ``scripts/bench_com.py`` adds the node's message conversions.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=3000, help="timed UKF predict+update steps per model")
    p.add_argument("--frames", type=int, default=500, help="timed camera frames for the pipeline")
    p.add_argument("--detector-frames", type=int, default=60, help="timed detector frames per mode (0: skip)")
    p.add_argument("--cpu", type=int, default=None, help="pin this process to one CPU first")
    p.add_argument("--json", type=Path, default=None, help="write the results as JSON here")


def pin(cpu: int | None) -> None:
    import os

    from gaitstab_ros.cli import CliError

    if cpu is None:
        return
    try:
        os.sched_setaffinity(0, {cpu})
    except (OSError, AttributeError) as exc:
        raise CliError(f"cannot pin to CPU {cpu}: {exc}") from None


HEADER = f"{'what':<48}{'median ms':>10}{'p90 ms':>9}{'p99 ms':>9}{'max ms':>9}{'CPU med':>9}{'CPU p99':>9}"


def row(name: str, r: dict) -> str:
    """One line of the results table: wall-time statistics and the process's CPU time [ms]."""
    return (f"{name:<48}{r['median_ms']:>10.3f}{r['p90_ms']:>9.3f}{r['p99_ms']:>9.3f}{r['max_ms']:>9.3f}"
            f"{r.get('cpu_median_ms', float('nan')):>9.3f}{r.get('cpu_p99_ms', float('nan')):>9.3f}")


def collect(args: argparse.Namespace, log=print) -> dict:
    from gaitstab_ros.lab.com import bench
    from gaitstab_ros.com.mediapipe_backend import INSTALL_HINT, mediapipe_available

    out: dict = {"machine": bench.machine_note(), "ukf": {}, "pipeline": {}, "detector": {}}
    log(f"CoM estimator bench; {out['machine']}")
    log(HEADER)

    def line(name: str, r: dict) -> None:
        log(row(name, r))
    for model in ("paper", "ctrv"):
        r = out["ukf"][model] = bench.ukf_step(model, args.steps)
        line(f"UKF predict+update ({model})", r)
    for size in ((80, 60), (640, 480)):
        r = out["pipeline"][f"{size[0]}x{size[1]}"] = bench.pipeline_frame(size, args.frames)
        line(f"per camera frame, depth {size[0]}x{size[1]} (no detector)", r)
    if args.detector_frames > 0:
        if not mediapipe_available():
            log(f"detector: skipped, {INSTALL_HINT}")
        else:
            for mode, static in (("tracking", False), ("static image", True)):
                r = out["detector"][mode] = bench.detector_frame(static, args.detector_frames)
                line(f"MediaPipe Pose 640x480, {mode} mode", r)
    return out


def run(args: argparse.Namespace) -> int:
    import json

    pin(args.cpu)
    out = collect(args)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"results: {args.json}")
    return 0
