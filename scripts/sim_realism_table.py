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
from gaitstab_ros.sim.realism import STATS, bound_text, simulated_statistics, within  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "real")
    ap.add_argument("--seconds", type=float, default=30.0)
    a = ap.parse_args()
    cols, pairs = {}, []
    for name, tr in mocap.shared_healthy_trials(a.shared).items():
        st = gaitstats.gait_statistics(tr)
        cols[f"{name} (real)"] = st
        cols[f"sim @ {name}"] = simulated_statistics(st["speed"], st["cadence"], tr.height or 1.65, a.seconds)
        pairs.append((f"{name} (real)", f"sim @ {name}"))
    cols["sim, rollator user"] = simulated_statistics(0.85, 104.0, 1.65, a.seconds)
    print("| statistic | " + " | ".join(cols) + " | bound | met |")
    print("|---|" + "---:|" * len(cols) + "---|---|")
    for s in STATS:
        ok = all(within(s, cols[b].get(s, np.nan), cols[r].get(s, np.nan)) for r, b in pairs)
        print(f"| {s} | " + " | ".join(f"{cols[c].get(s, float('nan')):.3f}" for c in cols)
              + f" | {bound_text(s)} | {'yes' if ok else '**no**'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
