"""Leg tracker benchmark: per-scan latency by beam count, and accuracy against particle count.

Latency is the wall time of one :meth:`LegTracker.step` (detection + tracking; message conversion is not
included), with its thread CPU time beside it (unaffected by other processes taking the core), on synthetic scans of a walk in a round room (every beam returns: the detector's worst case), after
a warm-up. Run it pinned to one core (``taskset -c 0`` or ``--cpu 0``): the figures are for one core.
Accuracy against particle count runs the tracker over simulated bags if given, else over synthetic walks.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.lab.legs.metrics import EstimateArrays, Truth, pool, score
from gaitstab_ros.lab.legs.synthetic import synthetic_walk, walk_scans
from gaitstab_ros.legs.tracker import LegTracker

# beams -> field of view: a 180 deg URG (the shared real bag), a 270 deg scanner at 0.375 and at 0.25 deg
SCANNERS = {512: math.radians(180.0), 720: math.radians(270.0), 1080: math.radians(270.0)}


def _fov(beams: int) -> float:
    return SCANNERS.get(beams, math.radians(270.0))


def synthetic_run(config: LegTrackerConfig, beams: int, duration: float, rate: float, seed: int,
                  background: float | None = 3.0):
    """(scans, truth) of a synthetic walk seen by the config's laser."""
    rng = np.random.default_rng(seed)
    walk = synthetic_walk(duration, rate, rng=rng, speed=float(rng.uniform(0.4, 0.8)),
                          stride_time=float(rng.uniform(1.1, 1.4)), double_support=float(rng.uniform(0.12, 0.18)),
                          distance=0.55 - config.laser_x)  # legs ~0.55 m behind the laser
    scans = walk_scans(walk, rng=rng, noise_std=0.01, n_beams=beams, fov=_fov(beams), background=background,
                       laser_xy=(config.laser_x, config.laser_y), laser_yaw=config.laser_yaw)
    vis = np.ones(len(walk.t), bool)
    return scans, Truth(walk.t, walk.left, walk.right, vis, vis, walk.phase)


def latency(config: LegTrackerConfig, beams: int, scans: int = 1000, rate: float = 40.0, seed: int = 0,
            warmup: int = 50) -> dict:
    """Per-scan latency [ms] of the tracker at ``beams`` beams: median, p90, p99, max, mean."""
    data, _ = synthetic_run(config, beams, (scans + warmup) / rate, rate, seed)
    tracker = LegTracker(config, np.random.default_rng(seed))
    times, cpu = [], []
    for k, s in enumerate(data):
        t0, c0 = time.perf_counter(), time.thread_time()
        tracker.step(s)
        if k >= warmup:
            times.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
    ms, cms = np.asarray(times) * 1e3, np.asarray(cpu) * 1e3
    return {"beams": beams, "fov_deg": round(math.degrees(_fov(beams)), 1), "scans": len(ms),
            "particles_per_mode": config.particles_per_mode,
            "median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
            "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max()), "mean_ms": float(ms.mean()),
            # CPU time of this thread: what the step costs even while other processes share the core
            "cpu_median_ms": float(np.median(cms)), "cpu_p99_ms": float(np.percentile(cms, 99))}


def accuracy_vs_particles(config: LegTrackerConfig, particles: list[int], runs=None, synthetic_seeds=(1, 2, 3),
                          duration: float = 30.0) -> list[dict]:
    """Pooled RMSE / phase accuracy / latency for each particle count, over ``runs`` (SimRun list) if given."""
    if runs:
        data = [(r.scans, r.truth) for r in runs]
    else:
        data = [synthetic_run(config, 720, duration, 25.0, s, background=None) for s in synthetic_seeds]
    out = []
    for n in particles:
        cfg = config.replace(particles_per_mode=int(n))
        scores, t_total, n_scans = [], 0.0, 0
        for k, (scans, truth) in enumerate(data):
            tr = LegTracker(cfg, np.random.default_rng([cfg.seed, k]))
            t0 = time.perf_counter()
            est = [tr.step(s) for s in scans]
            t_total += time.perf_counter() - t0
            n_scans += len(scans)
            scores.append(score(EstimateArrays.from_estimates(est), truth))
        p = pool(scores)
        out.append({"particles_per_mode": int(n), "rmse_m": p["rmse_m"],
                    "phase_accuracy": p["phase_accuracy_tracked"], "lost_fraction": p["lost_fraction"],
                    "swap_fraction": p["swap_fraction"], "mean_ms": 1e3 * t_total / max(n_scans, 1)})
    return out


def machine_note() -> str:
    """Load average and the CPUs this process may use (the bench's honesty line)."""
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; pinned to CPU(s) {cpus} of {os.cpu_count()}"
