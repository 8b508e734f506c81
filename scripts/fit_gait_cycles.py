#!/usr/bin/env python3
"""Fit the real joint-angle gait cycles that drive the walker (writes gaitstab_ros/sim/data/gait_cycles.json).

Reads ``normal.mot`` and ``crouch1.mot`` ... ``crouch4.mot`` from ``../shared/data/real/opensim/`` (OpenSim's
example gait data; not copied into the repository: only the Fourier coefficients are written) and prints the
fit error per angle. Usage: .venv/bin/python scripts/fit_gait_cycles.py [--shared PATH] [--check]
(``--check``: fail if the shipped coefficients differ from a fresh fit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.sim import gait_cycles as gc  # noqa: E402
from gaitstab_ros.sim.mocap import read_mot  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "real" / "opensim")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    out = {"harmonics": gc.HARMONICS,
           "about": "Fourier fits of OpenSim's example gait cycles (opensim-org/opensim-models "
                    "Tutorials/Intro_to_Musculoskeletal_Modeling, commit 20a888b9655e); made by "
                    "scripts/fit_gait_cycles.py; the source files are not in this repository",
           "cycles": {}}
    for name in gc.CYCLE_NAMES:
        trial = read_mot(a.shared / f"{name}.mot")
        t = trial.t
        out["cycles"][name] = gc.fit_cycle(name, t, trial.angles, f"opensim-models {name}.mot")
        worst = max(out["cycles"][name]["fit_rms_deg"].items(), key=lambda kv: kv[1])
        print(f"{name:8s} {len(t)} samples, cycle {t[-1] - t[0]:.2f} s; worst fit {worst[0]} {worst[1]:.2f} deg")
    text = json.dumps(out, indent=1, sort_keys=True) + "\n"
    if a.check:
        same = gc.DATA_FILE.read_text() == text
        print("shipped coefficients", "match" if same else "DIFFER from a fresh fit")
        return 0 if same else 1
    gc.DATA_FILE.write_text(text)
    print(f"wrote {gc.DATA_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
