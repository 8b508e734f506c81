#!/usr/bin/env python3
"""UKF CoM error against the time since the last accepted camera detection (the prediction horizon table).

Runs the com_estimator core (``config/com_estimator.yaml``, with the horizon opened to 60 s so nothing is
cut) over simulated training cohorts — not the benchmark's seed 0 — and bins every gait_state estimate by
``time_since_measurement``: RMSE and 95th percentile of the position error [cm], the filter's own predicted
SD (sqrt of the mean of the x and y variances) [cm], the share of errors inside the predicted 2-SD ellipse,
and what share of Fall Risk / Safe frames fall in each bin.

Usage: .venv/bin/python scripts/com_gap_error.py [--data data/cohort-seed100 data/cohort-seed200] [--json F]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.bag import BagReader  # noqa: E402
from gaitstab_ros.com import config as com_config  # noqa: E402
from gaitstab_ros.lab.com.evaluate import find_bags, run_session  # noqa: E402
from gaitstab_ros.messages.camera import stamp_ns  # noqa: E402
from gaitstab_ros.paths import config_dir  # noqa: E402

EDGES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 2.0, np.inf)  # [s]


def _labels(bag: Path) -> dict[int, int]:
    with BagReader(bag) as r:
        return {stamp_ns(m.header.stamp): int(round(m.point.y)) for _, m in r.decoded(["/ground_truth/margin"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, nargs="+",
                    default=[ROOT / "data" / "cohort-seed100", ROOT / "data" / "cohort-seed200"])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    values = com_config.load(config_dir() / "com_estimator.yaml", {"prediction_horizon": 60.0})
    age, err, sd, inside, lab = [], [], [], [], []
    for root in args.data:
        for bag in find_bags(root):
            tr = run_session(bag, values)
            labels = _labels(bag)
            ok = np.isfinite(tr.est).all(axis=1) & np.isfinite(tr.age)
            e = tr.est[ok] - tr.truth_at(tr.gait_t[ok])
            cov = tr.est_cov[ok]
            m2 = np.array([float(d @ np.linalg.solve(c, d)) if np.all(np.isfinite(c)) else np.inf
                           for d, c in zip(e, cov)])
            age.append(tr.age[ok])
            err.append(np.linalg.norm(e, axis=1))
            sd.append(np.sqrt(0.5 * (cov[:, 0, 0] + cov[:, 1, 1])))
            inside.append(m2 <= 6.18)  # chi-square 2 dof, 0.954 (a "2-SD" ellipse)
            lab.append(np.array([labels.get(int(t), -1) for t in tr.gait_t[ok]]))
            print(f"  {bag.parent.name}/{bag.name}: {ok.sum()} estimates", file=sys.stderr)
    age, err, sd, inside, lab = map(np.concatenate, (age, err, sd, inside, lab))
    rows = []
    print(f"{len(age)} estimates from {', '.join(str(d.relative_to(ROOT) if d.is_relative_to(ROOT) else d) for d in args.data)}")
    print("| time since detection [s] | share of Safe frames | share of Fall Risk frames | RMSE [cm] | p95 [cm] "
          "| predicted SD [cm] | inside 2-SD ellipse |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for lo, hi in zip(EDGES[:-1], EDGES[1:]):
        m = (age >= lo) & (age < hi)
        if not m.any():
            continue
        row = {"from_s": lo, "to_s": hi if np.isfinite(hi) else None, "estimates": int(m.sum()),
               "safe_share": float(np.mean(m[lab == 0])) if (lab == 0).any() else float("nan"),
               "fall_risk_share": float(np.mean(m[lab == 1])) if (lab == 1).any() else float("nan"),
               "rmse_cm": 100 * float(np.sqrt(np.mean(err[m] ** 2))), "p95_cm": 100 * float(np.percentile(err[m], 95)),
               "predicted_sd_cm": 100 * float(np.sqrt(np.mean(sd[m] ** 2))), "inside_2sd": float(np.mean(inside[m]))}
        rows.append(row)
        span = f"{lo:g}-{hi:g}" if np.isfinite(hi) else f"> {lo:g}"
        print(f"| {span} | {100 * row['safe_share']:.1f} % | {100 * row['fall_risk_share']:.1f} % | "
              f"{row['rmse_cm']:.1f} | {row['p95_cm']:.1f} | {row['predicted_sd_cm']:.1f} | "
              f"{100 * row['inside_2sd']:.0f} % |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
