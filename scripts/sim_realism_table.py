#!/usr/bin/env python3
"""Realism table of the walker from real gait (``sim.gait_walker``) against the shared real trials.

Each real trial (kineticstoolkit's Vicon walk, OpenSim's Rajagopal walk with its force-plate contacts) is
compared with the healthy profile simulated at that trial's own speed, cadence and body height (matched
speed), and at the rollator user's own speed. The same code (``sim.gaitstats``) measures both; the CoM of
every column is the segmental CoM from its landmarks (Winter's masses). Prints a Markdown table.

Usage: .venv/bin/python scripts/sim_realism_table.py [--shared PATH] [--seconds S]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.sim import gaitstats, mocap  # noqa: E402
from gaitstab_ros.sim.gait_walker import simulate_walk  # noqa: E402
from gaitstab_ros.sim.profiles import HEALTHY, make_subject  # noqa: E402
from gaitstab_ros.sim.walk_trial import walk_to_trial  # noqa: E402

STATS = ("speed", "cadence", "step_length", "step_width_heel", "step_width_centre", "double_support",
         "com_sway_lateral", "margin_ds_min", "margin_ds_mean", "margin_ss_min", "margin_ss_mean",
         "xcom_margin_ss_min", "shank_speed_ds_leading", "shank_speed_ds_trailing", "shank_lean_deg",
         "peak_foot_speed")


def simulated(speed: float, cadence: float, height: float, seconds: float, seed: int = 0) -> dict:
    subj = make_subject("healthy", HEALTHY, height, 70.0, speed=speed, cadence=cadence)
    trial, _ = walk_to_trial(simulate_walk(subj, seconds, np.random.default_rng(seed)))
    return gaitstats.gait_statistics(trial)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "real")
    ap.add_argument("--seconds", type=float, default=30.0)
    a = ap.parse_args()
    cols = {}
    for name, tr in mocap.shared_healthy_trials(a.shared).items():
        st = gaitstats.gait_statistics(tr)
        cols[f"{name} (real)"] = st
        cols[f"sim @ {name}"] = simulated(st["speed"], st["cadence"], tr.height or 1.65, a.seconds)
    cols["sim, rollator user"] = simulated(0.85, 104.0, 1.65, a.seconds)
    print("| statistic | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * len(cols))
    for s in STATS:
        print(f"| {s} | " + " | ".join(f"{cols[c].get(s, float('nan')):.3f}" for c in cols) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
