"""Offline evaluation of the leg tracker on simulated bags, side by side with the baseline.

:func:`evaluate_bags` runs :class:`LegTracker` and :class:`NearestNeighbourKFTracker` over every bag (its
``/scan`` and ``/ground_truth/gait_state``, matched by stamp) and scores both with
:mod:`gaitstab_ros.lab.legs.metrics`; :func:`format_report` prints the table. The tracker gets a fresh generator
per bag, seeded from the config's ``seed`` and the bag's index, so a run is reproducible.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from gaitstab_ros.lab.legs.bagdata import SimRun, find_bags, read_sim_bag
from gaitstab_ros.lab.legs.baseline import BaselineConfig, NearestNeighbourKFTracker
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.lab.legs.metrics import EstimateArrays, pool, score
from gaitstab_ros.legs.tracker import LegTracker

PHASE_NAMES = ["LDS", "LS/RSw", "RDS", "RS/LSw"]


def run_tracker(tracker, scans) -> EstimateArrays:
    """One estimate per scan, in order."""
    return EstimateArrays.from_estimates([tracker.step(s) for s in scans])


def check_laser_pose(config: LegTrackerConfig, run: SimRun, tol: float = 1e-3) -> str | None:
    """A warning if the bag's /tf_static puts the laser elsewhere than the config does, else None."""
    if run.laser_pose is None:
        return None
    x, y, yaw = run.laser_pose
    dyaw = (yaw - config.laser_yaw + math.pi) % (2 * math.pi) - math.pi
    if abs(x - config.laser_x) > tol or abs(y - config.laser_y) > tol or abs(dyaw) > tol:
        return (f"{run.path.name}: /tf_static has the laser at x={x:.3f} y={y:.3f} yaw={yaw:.3f}, the config at "
                f"x={config.laser_x:.3f} y={config.laser_y:.3f} yaw={config.laser_yaw:.3f}")
    return None


def evaluate_runs(runs: list[SimRun], config: LegTrackerConfig, baseline: BaselineConfig | None = None,
                  log: Callable[[str], None] = lambda s: None) -> dict:
    """Scores of tracker and baseline, per bag and pooled."""
    per_bag = []
    for k, run in enumerate(runs):
        warn = check_laser_pose(config, run)
        if warn:
            log("warning: " + warn)
        t0 = time.perf_counter()
        tr = LegTracker(config, np.random.default_rng([config.seed, k]))
        est = run_tracker(tr, run.scans)
        t1 = time.perf_counter()
        base = run_tracker(NearestNeighbourKFTracker(config, baseline), run.scans)
        s_tr, s_bl = score(est, run.truth), score(base, run.truth)
        s_tr["ms_per_scan"] = 1e3 * (t1 - t0) / max(len(run.scans), 1)
        s_tr["resets"] = dict(tr.resets)
        per_bag.append({"bag": str(run.path), "tracker": s_tr, "baseline": s_bl})
        log(f"{run.path.name}: {len(run.scans)} scans, tracker RMSE {100 * s_tr['rmse_m']:.2f} cm, phase "
            f"{100 * s_tr['phase_accuracy_tracked']:.1f}% | baseline RMSE {100 * s_bl['rmse_m']:.2f} cm, phase "
            f"{100 * s_bl['phase_accuracy_tracked']:.1f}%")
    return {
        "bags": per_bag,
        "tracker": pool([b["tracker"] for b in per_bag]),
        "baseline": pool([b["baseline"] for b in per_bag]),
    }


def evaluate_bags(bag_dir: Path | str, config: LegTrackerConfig, baseline: BaselineConfig | None = None,
                  log: Callable[[str], None] = lambda s: None) -> dict:
    """:func:`evaluate_runs` over every bag under ``bag_dir``."""
    bags = find_bags(bag_dir)
    if not bags:
        raise FileNotFoundError(f"no ROS 2 bags (metadata.yaml) under {bag_dir}")
    runs = [read_sim_bag(b) for b in bags]
    return evaluate_runs(runs, config, baseline, log)


def format_report(result: dict) -> str:
    """Side-by-side table of the pooled scores and both confusion matrices."""
    t, b = result["tracker"], result["baseline"]
    rows = [
        ("leg position RMSE [cm]", 100 * t["rmse_m"], 100 * b["rmse_m"], "{:.2f}"),
        ("phase accuracy, tracked frames [%]", 100 * t["phase_accuracy_tracked"], 100 * b["phase_accuracy_tracked"], "{:.1f}"),
        ("phase accuracy, all frames [%]", 100 * t["phase_accuracy_all"], 100 * b["phase_accuracy_all"], "{:.1f}"),
        ("left/right swap, tracked frames [%]", 100 * t["swap_fraction"], 100 * b["swap_fraction"], "{:.2f}"),
        ("swap episodes", t["swap_episodes"], b["swap_episodes"], "{:d}"),
        ("frames LOST [%]", 100 * t["lost_fraction"], 100 * b["lost_fraction"], "{:.2f}"),
        ("track losses [1/min]", t["losses_per_min"], b["losses_per_min"], "{:.2f}"),
    ]
    if "captured_fraction" in t:  # bags with other people and furniture (the simulator's busy scene)
        rows += [("on another object, tracked frames [%]", 100 * t["captured_fraction"],
                  100 * b["captured_fraction"], "{:.2f}"),
                 ("capture episodes", t["capture_episodes"], b["capture_episodes"], "{:d}")]
    out = [f"{result['tracker']['runs']} bag(s), {t['frames']} scans, {t['duration_s']:.0f} s",
           f"{'metric':<38}{'IMM-PF + JPDA':>16}{'NN-KF + rule':>16}"]
    for name, a, c, fmt in rows:
        out.append(f"{name:<38}{fmt.format(a):>16}{fmt.format(c):>16}")
    for label, s in (("IMM-PF + JPDA", t), ("NN-KF + rule", b)):
        out.append(f"confusion, {label} (rows true, columns estimated: {', '.join(PHASE_NAMES)}):")
        for k, row in enumerate(s["confusion"]):
            out.append(f"  {PHASE_NAMES[k]:<7}" + "".join(f"{v:>8d}" for v in row)
                       + f"   recall {100 * s['phase_recall'][k]:.1f}%")
    return "\n".join(out)

