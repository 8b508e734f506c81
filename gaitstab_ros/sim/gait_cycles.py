"""Real joint-angle gait cycles as smooth periodic functions: what drives the walker's legs.

The cycles are OpenSim's example gait data (opensim-org/opensim-models, ``Tutorials/Intro_to_Musculoskeletal_
Modeling``): ``normal.mot`` (unimpaired gait) and ``crouch1.mot`` ... ``crouch4.mot`` (crouch gait of increasing
severity), one gait cycle each, starting at a right heel strike. Those files carry no licence, so they are not
in this repository: ``scripts/fit_gait_cycles.py`` fits each angle with a Fourier series of ``HARMONICS``
harmonics over its cycle and writes only the coefficients to ``data/gait_cycles.json`` (a calibration of
the walker, like a fitted parameter; the fit error per angle is stored beside it and is below 1.5 degrees).

Angles are OpenSim's coordinates (gait2392 / Rajagopal conventions), in radians: ``pelvis_tilt`` / ``_list`` /
``_rotation``; per side ``hip_flexion``, ``hip_adduction``, ``hip_rotation``, ``knee_angle`` (negative =
flexion), ``ankle_angle`` (positive = dorsiflexion); ``lumbar_extension`` / ``_bending`` / ``_rotation``. The
phase ``phi`` is in cycles (0 = right heel strike, 1 = the next one).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

DATA_FILE = Path(__file__).resolve().parent / "data" / "gait_cycles.json"
HARMONICS = 8
CYCLE_NAMES = ("normal", "crouch1", "crouch2", "crouch3", "crouch4")
SIDE_ANGLES = ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle")
BODY_ANGLES = ("pelvis_tilt", "pelvis_list", "pelvis_rotation", "lumbar_extension", "lumbar_bending",
               "lumbar_rotation")
ANGLES = BODY_ANGLES + tuple(f"{a}_{s}" for s in ("r", "l") for a in SIDE_ANGLES)
# The lab's heading and a constant list are not gait: they are removed from the fit (their mean is zero).
ZERO_MEAN = ("pelvis_list", "pelvis_rotation", "lumbar_bending", "lumbar_rotation")


def fourier_fit(phi: np.ndarray, values: np.ndarray, harmonics: int = HARMONICS) -> np.ndarray:
    """Least-squares coefficients [a0, a1, b1, ..., aK, bK] of ``values`` over ``phi`` [cycles]."""
    cols = [np.ones_like(phi)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(2 * math.pi * k * phi), np.sin(2 * math.pi * k * phi)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), values, rcond=None)
    return coef


def fourier_eval(coef: np.ndarray, phi: np.ndarray, derivative: int = 0) -> np.ndarray:
    """The series (or its ``derivative``-th derivative per cycle) at phases ``phi``."""
    phi = np.asarray(phi, dtype=float)
    out = np.full(phi.shape, coef[0] if derivative == 0 else 0.0)
    for k in range(1, (len(coef) - 1) // 2 + 1):
        w = 2 * math.pi * k
        a, b = coef[2 * k - 1], coef[2 * k]
        c, s = np.cos(w * phi), np.sin(w * phi)
        if derivative == 0:
            out = out + a * c + b * s
        else:  # first derivative only (enough for velocities)
            out = out + w * (-a * s + b * c)
    return out


@dataclass(frozen=True)
class GaitCycle:
    """One real gait cycle: ``coef[angle]`` Fourier coefficients [rad], its source and fit error."""

    name: str
    source: str
    coef: dict
    fit_rms_deg: dict

    def angle(self, name: str, phi, derivative: int = 0) -> np.ndarray:
        return fourier_eval(self.coef[name], np.asarray(phi, dtype=float), derivative)

    def side(self, side: str, phi) -> dict[str, np.ndarray]:
        """The five joint angles of one side (``"r"`` / ``"l"``) at phases ``phi``, keyed without the suffix."""
        return {a: self.angle(f"{a}_{side}", phi) for a in SIDE_ANGLES}

    def mean(self, name: str) -> float:
        return float(self.coef[name][0])


@lru_cache(maxsize=1)
def _load(path: str) -> dict:
    data = json.loads(Path(path).read_text())
    return {name: GaitCycle(name, c["source"], {k: np.asarray(v, dtype=float) for k, v in c["coef"].items()},
                            c["fit_rms_deg"]) for name, c in data["cycles"].items()}


def gait_cycle(name: str) -> GaitCycle:
    """The shipped cycle ``name`` (one of ``CYCLE_NAMES``)."""
    cycles = _load(str(DATA_FILE))
    if name not in cycles:
        raise KeyError(f"unknown gait cycle {name!r}; known: {', '.join(cycles)}")
    return cycles[name]


def fit_cycle(name: str, t: np.ndarray, angles_rad: dict[str, np.ndarray], source: str) -> dict:
    """Fit one cycle's angles (one gait cycle sampled at times ``t``) into the JSON form of ``data/``."""
    phi = (t - t[0]) / (t[-1] - t[0])
    # the last sample closes the cycle; drop it so the periodic fit does not weigh the seam twice
    phi, keep = phi[:-1], slice(0, len(t) - 1)
    coef, rms = {}, {}
    for a in ANGLES:
        v = np.asarray(angles_rad[a], dtype=float)[keep]
        c = fourier_fit(phi, v)
        if a in ZERO_MEAN:
            c[0] = 0.0
            v = v - v.mean()
        coef[a] = [float(x) for x in c]
        rms[a] = float(np.degrees(np.sqrt(np.mean((fourier_eval(c, phi) - v) ** 2))))
    return {"source": source, "coef": coef, "fit_rms_deg": rms}
