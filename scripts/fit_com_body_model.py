#!/usr/bin/env python3
"""Fit the CoM body model's offsets and trunk fraction on simulated *training* sessions.

For every camera frame the pipeline pairs (the node's code path: ``com.config.build_pipeline`` with the
shipped parameters), the valid torso keypoints in base_link are compared with the true CoM at that stamp:

* ``com_depth_offset_hips`` = median over frames of (mean hip keypoint x - true CoM x) (the keypoints lie
  on the body's front surface);
* ``com_trunk_fraction`` f and ``com_depth_offset_upper``: least squares of CoM - H = f (U - H) - b over the
  frames with both groups (H, U: mean x of the hip and of the neck/shoulder keypoints), b = d_hips +
  f (d_upper - d_hips).

Usage: .venv/bin/python scripts/fit_com_body_model.py BAG_DIR [BAG_DIR ...]   (e.g. gaitstab simulate --seed 11/12)
Prints the fitted values and the raw-detection bias per session with them; does not edit the config.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.com import config as com_config  # noqa: E402
from gaitstab_ros.com.measurement import ComMeasurer  # noqa: E402
from gaitstab_ros.lab.com.evaluate import find_bags, run_session  # noqa: E402
from gaitstab_ros.paths import config_dir  # noqa: E402


def frames(bag: Path, values: dict) -> tuple[list, np.ndarray]:
    """[(names, points (M, 3))] of every measured frame and the true CoM (F, 2) at its stamp."""
    seen: list = []
    stamps: list = []
    measure = ComMeasurer.measure  # the pipeline's measurer is built by com_config.build_pipeline: spy on its class

    def measure_and_keep(m, frame, depth_m, K):
        try:
            pts, names = m.torso_points(frame, depth_m, K)
        except ValueError:
            pts, names = np.zeros((0, 3)), ()
        seen.append((names, pts))
        stamps.append(frame.stamp_ns)
        return measure(m, frame, depth_m, K)

    ComMeasurer.measure = measure_and_keep
    try:
        trace = run_session(bag, values)
    finally:
        ComMeasurer.measure = measure
    return seen, trace.truth_at(np.asarray(stamps))


def group_x(names, pts, hips: bool) -> float:
    sel = [i for i, n in enumerate(names) if n.endswith("_hip") == hips]
    return float(np.mean(pts[sel, 0])) if sel else np.nan


def main() -> int:
    values = com_config.load(config_dir() / "com_estimator.yaml")
    bags = [b for d in sys.argv[1:] for b in find_bags(d)]
    if not bags:
        print("usage: fit_com_body_model.py BAG_DIR [...]", file=sys.stderr)
        return 2
    H, U, C = [], [], []
    for b in bags:
        seen, truth = frames(b, values)
        for (names, pts), c in zip(seen, truth):
            H.append(group_x(names, pts, True))
            U.append(group_x(names, pts, False))
            C.append(c[0])
    H, U, C = map(np.asarray, (H, U, C))
    d_h = float(np.nanmedian(H - C))
    both = np.isfinite(H) & np.isfinite(U)
    # C - H = f (U - H) - b over frames with both groups, b = d_h + f (d_u - d_h)
    A = np.column_stack([U[both] - H[both], -np.ones(int(both.sum()))])
    (f, b), *_ = np.linalg.lstsq(A, C[both] - H[both], rcond=None)
    f = float(min(max(f, 0.05), 1.0))
    d_u = float(d_h + (b - d_h) / f)
    print(f"{len(bags)} sessions, {len(C)} frames ({both.mean():.0%} with hips and upper trunk)")
    print(f"com_depth_offset_upper: {d_u:.3f}\ncom_depth_offset_hips: {d_h:.3f}\ncom_trunk_fraction: {f:.3f}")
    fitted = dict(values, com_depth_offset_upper=round(d_u, 3), com_depth_offset_hips=round(d_h, 3),
                  com_trunk_fraction=round(f, 3))
    for b in bags:
        tr = run_session(b, fitted)
        e = tr.raw - tr.truth_at(tr.raw_t)
        print(f"  {b.parent.name}/{b.name:22s} raw bias x {100 * np.mean(e[:, 0]):+.1f} cm, y {100 * np.mean(e[:, 1]):+.1f} cm, "
              f"RMSE {100 * np.sqrt(np.mean(np.sum(e * e, axis=1))):.2f} cm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
