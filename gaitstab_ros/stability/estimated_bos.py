"""The base of support placed from what the laser sees: tibia points at scan height, not feet.

The rule-based baseline (Chalvatzaki et al. 2019, Sec. V-B: "we define the BoS in the horizontal plane employing
the statistics learned by the visual markers analysis") and the stability network's BoS input
(``gaitstab_ros.stability.features``) both place each foot at its tibia point plus a mean offset learnt on
training subjects, build the BoS of the *estimated* gait phase from those feet (``margins.base_of_support``)
and measure the CoM's signed distance to it. Positions in ``base_link`` [m] (any common frame works: the
geometry is rigid-motion invariant).
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from gaitstab_ros.gait.margins import base_of_support_batch, signed_distance_batch


@dataclass(frozen=True)
class TibiaFootOffsets:
    """Median foot-centre position relative to the tibia point at scan height, per side [m] (base_link)."""

    left: tuple[float, float] = (0.0, 0.0)
    right: tuple[float, float] = (0.0, 0.0)

    @staticmethod
    def fit(left_tibia, right_tibia, left_foot, right_foot) -> "TibiaFootOffsets":
        """Fit from aligned training arrays (n, 2); frames with any NaN are skipped."""
        def median_offset(t, f):
            d = np.asarray(f, float) - np.asarray(t, float)
            ok = np.all(np.isfinite(d), axis=1)
            if not ok.any():
                raise ValueError("no finite tibia/foot pairs to fit offsets from")
            return tuple(float(v) for v in np.median(d[ok], axis=0))

        return TibiaFootOffsets(median_offset(left_tibia, left_foot), median_offset(right_tibia, right_foot))


def margins_from_inputs(com_xy, left_xy, right_xy, phase, foot_length: float, foot_width: float,
                        offsets: TibiaFootOffsets = TibiaFootOffsets(), left_heading=None,
                        right_heading=None) -> np.ndarray:
    """Signed CoM–BoS distance per frame [m] (+ inside) from per-frame arrays (n, 2) and phases (n,);
    NaN where an input is not finite or the phase is not a ``GaitPhase`` value."""
    com = np.asarray(com_xy, float).reshape(-1, 2)
    lf = np.asarray(left_xy, float).reshape(-1, 2) + np.asarray(offsets.left)
    rf = np.asarray(right_xy, float).reshape(-1, 2) + np.asarray(offsets.right)
    phase = np.asarray(phase).reshape(-1)
    ok = np.all(np.isfinite(com), 1) & np.all(np.isfinite(lf), 1) & np.all(np.isfinite(rf), 1)
    ok &= np.isin(phase, (0, 1, 2, 3))
    out = np.full(len(com), np.nan)
    if ok.any():
        lh = None if left_heading is None else np.asarray(left_heading, float)[ok]
        rh = None if right_heading is None else np.asarray(right_heading, float)[ok]
        polys = base_of_support_batch(phase[ok], lf[ok], rf[ok], foot_length, foot_width, lh, rh)
        out[ok] = signed_distance_batch(com[ok], polys)
    return out


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points: list) -> list:
    """Convex hull, counter-clockwise, of a few points (Andrew's monotone chain; ``margins.convex_hull``)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def margin_one(com_xy, left_xy, right_xy, phase: int, foot_length: float, foot_width: float,
               offsets: TibiaFootOffsets = TibiaFootOffsets()) -> float:
    """``margins_from_inputs`` for one frame with feet pointing along +x, in plain Python (the node's
    per-frame path: ~20x faster than the batch one for a single frame; equal to it within float rounding)."""
    cx, cy = float(com_xy[0]), float(com_xy[1])
    lf = (float(left_xy[0]) + offsets.left[0], float(left_xy[1]) + offsets.left[1])
    rf = (float(right_xy[0]) + offsets.right[0], float(right_xy[1]) + offsets.right[1])
    if not all(math.isfinite(v) for v in (cx, cy, *lf, *rf)) or phase not in (0, 1, 2, 3):
        return math.nan
    hl, hw = foot_length / 2.0, foot_width / 2.0
    if phase in (1, 3):  # single support: the stance foot's rectangle (1: left stance, 3: right stance)
        fx, fy = lf if phase == 1 else rf
        dx, dy = abs(cx - fx) - hl, abs(cy - fy) - hw
        if dx <= 0.0 and dy <= 0.0:
            return min(-dx, -dy)
        return -math.hypot(max(dx, 0.0), max(dy, 0.0))
    hull = _hull([(fx + sx * hl, fy + sy * hw) for fx, fy in (lf, rf) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])
    inside, best = True, math.inf
    for i, a in enumerate(hull):
        b = hull[(i + 1) % len(hull)]
        abx, aby = b[0] - a[0], b[1] - a[1]
        d2 = abx * abx + aby * aby
        t = 0.0 if d2 <= 0.0 else min(max(((cx - a[0]) * abx + (cy - a[1]) * aby) / d2, 0.0), 1.0)
        best = min(best, math.hypot(cx - (a[0] + t * abx), cy - (a[1] + t * aby)))
        inside = inside and abx * (cy - a[1]) - aby * (cx - a[0]) >= 0.0
    return best if inside else -best
