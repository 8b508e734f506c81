#!/usr/bin/env python3
"""Compare the simulated scans with real ones; prints the numbers quoted in docs/simulator.md.

Leg cluster widths, range noise and drop-out rate of simulated scans against the real scans in
``../shared/data/real/leg_tracker_*.bag``. (The gait itself is compared with the real trials by
``scripts/sim_realism_table.py``.)

Usage: .venv/bin/python scripts/check_sim_realism.py [--shared PATH]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.bag import BagReader  # noqa: E402
from gaitstab_ros.sim.lrf import LrfConfig, measure  # noqa: E402
from gaitstab_ros.sim.profiles import HEALTHY, make_subject  # noqa: E402
from gaitstab_ros.sim.session import GT_GAIT, TOPIC_SCAN, SensorSetup, simulate_session  # noqa: E402


# ----------------------------------------------------------------------------------------------------------
# scans
# ----------------------------------------------------------------------------------------------------------
def clusters(ranges: np.ndarray, angles: np.ndarray, jump: float = 0.10) -> list[np.ndarray]:
    """Consecutive finite beams whose neighbours are closer than ``jump``: (K, 2) point arrays."""
    ok = np.isfinite(ranges) & (ranges > 0)
    xy = np.column_stack([ranges * np.cos(angles), ranges * np.sin(angles)])
    out, cur = [], []
    for i in range(len(ranges)):
        if not ok[i]:
            if cur:
                out.append(np.array(cur))
            cur = []
            continue
        if cur and np.hypot(*(xy[i] - cur[-1])) > jump:
            out.append(np.array(cur))
            cur = []
        cur.append(xy[i])
    if cur:
        out.append(np.array(cur))
    return out


def leg_widths(scans, legs_per_scan) -> np.ndarray:
    """Widths (first to last point) of clusters whose centroid is within 0.15 m of a known leg."""
    w = []
    for (r, ang), legs in zip(scans, legs_per_scan):
        for cl in clusters(r, ang):
            if len(cl) < 3:
                continue
            c = cl.mean(0)
            if any(np.hypot(*(c - np.asarray(l))) < 0.15 for l in legs):
                w.append(np.hypot(*(cl[-1] - cl[0])))
    return np.array(w)


def robust_noise(R: np.ndarray) -> float:
    """Range noise from frame-to-frame differences of beams that see a static surface (MAD estimator)."""
    fin = np.isfinite(R)
    sel = fin.mean(0) > 0.95
    D = np.diff(R[:, sel], axis=0)
    return float(np.nanmedian(np.nanmedian(np.abs(D), axis=0) * 1.4826 / math.sqrt(2)))


def dropout_rate(R: np.ndarray) -> float:
    """Isolated missing returns: non-finite beams whose two neighbours are finite, per such triple."""
    fin = np.isfinite(R) & (R > 0)
    iso = (~fin[:, 1:-1]) & fin[:, :-2] & fin[:, 2:]
    return float(iso.sum() / (fin[:, :-2] & fin[:, 2:]).sum())


def real_scans(shared: Path) -> dict:
    out = {}
    with BagReader(shared / "leg_tracker_positive_1_extracted.bag") as bag:
        scans, legs = [], []
        seq = {"/training_scan": [], "/leg_cluster_positions": []}
        for raw, msg in bag.decoded(list(seq)):
            seq[raw.topic].append(msg)
        # the two topics are written in pairs (one label message per scan, stamps a few microseconds apart)
        for m, lab in zip(seq["/training_scan"], seq["/leg_cluster_positions"]):
            r = np.asarray(m.ranges, dtype=float)
            scans.append((r, m.angle_min + m.angle_increment * np.arange(len(r))))
            legs.append([(p.position.x, p.position.y) for p in lab.poses])
        w = leg_widths(scans, legs)
        out["leg_width_median"], out["leg_width_p10"], out["leg_width_p90"] = (float(np.median(w)),
                                                                             *map(float, np.percentile(w, [10, 90])))
        out["leg_clusters"] = len(w)
    with BagReader(shared / "leg_tracker_demo_stationary.bag") as bag:
        R = np.array([np.asarray(m.ranges, dtype=float) for _, m in bag.decoded(["/scan"])])
    out["range_noise"] = robust_noise(R)
    out["dropout_rate"] = dropout_rate(R)
    out["nan_share"] = float(np.isnan(R).mean())
    return out


def sim_scans(seed: int = 0) -> dict:
    setup = SensorSetup(camera_enabled=False)
    lp = setup.rollator.laser
    with tempfile.TemporaryDirectory() as tmp:
        bag_path = Path(tmp) / "s"
        simulate_session(make_subject("h", HEALTHY), 20.0, seed, bag_path, setup)
        rows = {}
        with BagReader(bag_path) as bag:
            for raw, msg in bag.decoded([TOPIC_SCAN, GT_GAIT]):
                rows.setdefault(raw.timestamp, {})[raw.topic] = msg
    scans, legs, R = [], [], []
    c, s = math.cos(lp.yaw), math.sin(lp.yaw)
    for v in rows.values():
        m, g = v[TOPIC_SCAN], v[GT_GAIT]
        r = np.asarray(m.ranges, dtype=float)
        R.append(r)
        scans.append((r, m.angle_min + m.angle_increment * np.arange(len(r))))
        pts = []
        for leg in (g.left, g.right):  # base_link -> laser frame
            dx, dy = leg.x - lp.x, leg.y - lp.y
            pts.append((c * dx + s * dy, -s * dx + c * dy))
        legs.append(pts)
    w = leg_widths(scans, legs)
    R = np.array(R)
    # noise on a static wall, with the same estimator as the real stationary bag
    cfg = LrfConfig()
    static = measure(np.full((300, cfg.beams), 4.5), cfg, np.random.default_rng(seed)).astype(float)
    return {"leg_width_median": float(np.median(w)), "leg_width_p10": float(np.percentile(w, 10)),
            "leg_width_p90": float(np.percentile(w, 90)), "leg_clusters": len(w),
            "range_noise": robust_noise(static), "dropout_rate": dropout_rate(R), "nan_share": float(np.isnan(R).mean())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "real")
    args = ap.parse_args()
    rs, ss = real_scans(args.shared), sim_scans()
    print("scans                     real leg_tracker   simulated")
    for k, unit, f in (("leg_width_median", "cm", 100), ("leg_width_p10", "cm", 100), ("leg_width_p90", "cm", 100),
                       ("range_noise", "mm", 1000), ("dropout_rate", "%", 100), ("nan_share", "%", 100)):
        print(f"  {k:16s} {unit:>10s} {rs[k] * f:10.2f}   {ss[k] * f:10.2f}")
    print(f"  (leg clusters: real {rs['leg_clusters']}, simulated {ss['leg_clusters']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
