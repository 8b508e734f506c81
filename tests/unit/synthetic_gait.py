"""Shared by the mocap and gait-statistics tests: where the shared real trials are, and a synthetic walker with
known numbers (flat rigid feet, markers 2 cm up) in the walk frame, with the marker names of two labs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"
KTK = REAL / "kineticstoolkit_walk.c3d.zip"
RAJ = REAL / "opensim" / "rajagopal_motion_capture_walk.trc"
RAJ_STATIC = REAL / "opensim" / "rajagopal_static_walk_1.trc"
RAJ_GRF = REAL / "opensim" / "rajagopal_grf_walk.mot"
needs_real = pytest.mark.skipif(not (KTK.is_file() and RAJ.is_file()), reason="shared real recordings not present")

RATE = 100.0


# ----------------------------------------------------------------------------------------------------------
# a synthetic walker, in the walk frame
# ----------------------------------------------------------------------------------------------------------
def synthetic_walk(duration=3.3, v=1.0, step_time=0.55, ds=0.10, width=0.12, sway=0.02):
    """(t, landmarks {standard name: (N, 3)} in the walk frame, events). Flat rigid feet, markers 2 cm up."""
    t = np.arange(0.0, duration, 1.0 / RATE)
    stride = 2 * step_time
    pelvis = np.column_stack([v * t, sway * np.sin(2 * np.pi * t / stride), np.full_like(t, 0.95)])
    pts, events = {}, []
    for side, sign, first in (("left", 1.0, 0.0), ("right", -1.0, step_time)):
        strikes = first + stride * np.arange(-2, int(duration / stride) + 3)
        offs = strikes + step_time + ds  # the other foot struck step_time later; DS lasts ds
        place = v * strikes + 0.25
        x = np.empty_like(t)
        z = np.full_like(t, 0.02)
        for k in range(len(strikes) - 1):
            stance = (t >= strikes[k]) & (t < offs[k])
            x[stance] = place[k]
            sw = (t >= offs[k]) & (t < strikes[k + 1])
            u = (t[sw] - offs[k]) / (strikes[k + 1] - offs[k])
            x[sw] = place[k] + (place[k + 1] - place[k]) * (1 - np.cos(np.pi * u)) / 2
            z[sw] = 0.02 + 0.06 * np.sin(np.pi * u)
        heel = np.column_stack([x, np.full_like(t, sign * width / 2), z])
        pts[f"heel_{side}"] = heel
        pts[f"toe_{side}"] = heel + [0.20, 0.0, 0.0]
        pts[f"mt5_{side}"] = heel + [0.16, sign * 0.045, 0.0]
        pts[f"ankle_{side}"] = heel + [0.06, 0.0, 0.07]
        hip = pelvis + [0.0, sign * 0.09, -0.10]
        pts[f"knee_{side}"] = (pts[f"ankle_{side}"] + hip) / 2 + [0.03, 0.0, 0.0]
        pts[f"asis_{side}"] = pelvis + [0.07, sign * 0.12, 0.0]
        pts[f"psis_{side}"] = pelvis + [-0.10, sign * 0.045, 0.03]
        pts[f"shoulder_{side}"] = pelvis + [0.0, sign * 0.18, 0.50]
        events += [(float(a), side, "strike") for a in strikes if 0.2 < a < duration - 0.2]
        events += [(float(a), side, "off") for a in offs if 0.2 < a < duration - 0.2]
    return t, pts, sorted(events)


PIG = {"asis": "ASI", "psis": "PSI", "knee": "KNE", "ankle": "ANK", "heel": "HEE", "toe": "TOE", "mt5": "MT5",
       "shoulder": "SHO"}
RAJ_NAMES = {"asis": "ASIS", "psis": "PSIS", "knee": "Knee", "ankle": "Ankle", "heel": "Heel", "toe": "Toe",
             "mt5": "MT5", "shoulder": "Shoulder"}


def marker_name(landmark: str, scheme: str) -> str:
    stem, side = landmark.rsplit("_", 1)
    return f"{side[0].upper()}{PIG[stem]}" if scheme == "pig" else f"{side[0].upper()}.{RAJ_NAMES[stem]}"
