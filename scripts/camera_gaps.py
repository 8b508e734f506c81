#!/usr/bin/env python3
"""Share of camera frames without a torso detection, and why, for Safe and for Fall Risk frames.

Usage: .venv/bin/python scripts/camera_gaps.py [--seeds 0 100 200] [--duration 62]
(the default cohort at each seed, as the benchmark datasets; see gaitstab_ros/sim/camera_gaps.py)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.sim.camera_gaps import CAUSES, session_camera_gaps  # noqa: E402
from gaitstab_ros.sim.dataset import DEFAULT_DURATION, subject_seed  # noqa: E402
from gaitstab_ros.sim.profiles import default_cohort  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 100, 200])
    ap.add_argument("--duration", type=float, default=DEFAULT_DURATION)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    total = None
    for seed in args.seeds:
        for i, subj in enumerate(default_cohort()):
            g = session_camera_gaps(subj, args.duration, subject_seed(seed, i))
            total = g if total is None else total + g
    tab = total.table()
    print(f"default cohort, seeds {args.seeds}, {len(total.label)} camera frames")
    print("| frames | camera frames | without torso | " + " | ".join(CAUSES) + " |")
    print("|---|---:|---:|" + "---:|" * len(CAUSES))
    for name, row in tab.items():
        print(f"| {name} | {row['frames']} | {100 * row['gap_share']:.1f} % | "
              + " | ".join(f"{100 * row[c]:.1f} %" for c in CAUSES) + " |")
    if args.json:
        args.json.write_text(json.dumps(tab, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
