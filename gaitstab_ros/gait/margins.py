"""CoM–BoS geometry and per-frame stability labels (Chalvatzaki et al. 2019 Sec. II, after Lugade et al. 2011).

All positions are planar (x, y) in metres in one common frame (the simulator uses ``base_link``); the
functions are pure and rigid-motion invariant, so the frame does not matter as long as it is the same for
feet and CoM.

* Base of support (BoS): during double support the convex hull of both feet, during single support the
  stance foot alone. A foot is a rectangle ``foot_length`` x ``foot_width`` centred on its reference point
  and turned by its heading (0 = pointing along +x).
* ``signed_distance(point, polygon)``: the shortest distance from the point to the polygon's boundary,
  positive inside (Lugade's *stability margin*), negative outside (*CoM separation*).
* ``extrapolated_com``: Hof et al. 2005 XCoM = c + v / omega0 with omega0 = sqrt(g / l).
* ``label_frames``: Safe / Fall Risk from per-phase thresholds on those distances (see ``LabelThresholds``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gaitstab_ros.types import GaitPhase, StabilityLabel

GRAVITY = 9.81  # [m/s^2]


# ----------------------------------------------------------------------------------------------------------
# Polygons
# ----------------------------------------------------------------------------------------------------------
def foot_polygon(center_xy, heading: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of one foot's rectangle, counter-clockwise, starting at the heel's right corner."""
    c, s = np.cos(heading), np.sin(heading)
    fwd = np.array([c, s]) * (length / 2.0)
    left = np.array([-s, c]) * (width / 2.0)
    p = np.asarray(center_xy, dtype=float)
    return np.array([p - fwd - left, p + fwd - left, p + fwd + left, p - fwd + left])


def convex_hull(points) -> np.ndarray:
    """Convex hull (K, 2) of planar points, counter-clockwise, no repeated or collinear vertices.

    Andrew's monotone chain. Fewer than three distinct non-collinear points give a degenerate hull
    (one or two vertices), which ``signed_distance`` treats as a point or a segment.
    """
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x then y
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def base_of_support(phase: int, left_foot_xy, right_foot_xy, foot_length: float, foot_width: float,
                    left_heading: float = 0.0, right_heading: float = 0.0) -> np.ndarray:
    """BoS polygon (K, 2), counter-clockwise, for one gait phase (``GaitPhase`` value).

    Double support: convex hull of both foot rectangles. Left stance / right swing: the left foot;
    right stance / left swing: the right foot.
    """
    phase = GaitPhase(int(phase))
    left = foot_polygon(left_foot_xy, left_heading, foot_length, foot_width)
    right = foot_polygon(right_foot_xy, right_heading, foot_length, foot_width)
    if phase.is_double_support:
        return convex_hull(np.vstack([left, right]))
    return left if phase == GaitPhase.LEFT_STANCE_RIGHT_SWING else right


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from point p (2,) to segments a[i]-b[i] (arrays (E, 2))."""
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    t = np.where(denom > 0, np.einsum("ij,ij->i", p - a, ab) / np.where(denom > 0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.hypot(*(p - closest).T)


def signed_distance(point, polygon) -> float:
    """Shortest distance [m] from ``point`` to the boundary of a convex ``polygon``: + inside, − outside.

    The polygon may be given in either orientation. A degenerate polygon (point or segment, no area)
    has no inside: the result is minus the distance to it (0 on it).
    """
    p = np.asarray(point, dtype=float).reshape(2)
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(poly) == 0:
        raise ValueError("empty polygon")
    if len(poly) == 1:
        return -float(np.hypot(*(p - poly[0])))
    a = poly
    b = np.roll(poly, -1, axis=0)
    edge_dist = _segment_distance(p, a, b)
    area2 = float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    if abs(area2) < 1e-15:
        return -float(edge_dist.min())
    if area2 < 0:  # clockwise: flip so that "left of every edge" means inside
        a, b = b, a
    ab = b - a
    cross = ab[:, 0] * (p[1] - a[:, 1]) - ab[:, 1] * (p[0] - a[:, 0])
    inside = bool(np.all(cross >= 0.0))
    d = float(edge_dist.min())
    return d if inside else -d


def pad_polygons(polygons: list) -> np.ndarray:
    """Stack convex polygons of different sizes into (S, K, 2) by repeating each one's last vertex.

    A repeated vertex adds a zero-length edge, which changes neither the inside test nor the distance.
    """
    k = max(len(p) for p in polygons)
    out = np.empty((len(polygons), k, 2))
    for i, p in enumerate(polygons):
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        out[i, : len(p)] = p
        out[i, len(p):] = p[-1]
    return out


def base_of_support_batch(phase, left_feet, right_feet, foot_length: float, foot_width: float,
                          left_heading=None, right_heading=None) -> np.ndarray:
    """``base_of_support`` for S frames at once, padded to (S, K, 2) for ``signed_distance_batch``."""
    phase = np.asarray(phase)
    n = len(phase)
    lh = np.zeros(n) if left_heading is None else np.asarray(left_heading, float)
    rh = np.zeros(n) if right_heading is None else np.asarray(right_heading, float)
    lf, rf = np.asarray(left_feet, float), np.asarray(right_feet, float)
    return pad_polygons([base_of_support(int(phase[i]), lf[i], rf[i], foot_length, foot_width, lh[i], rh[i])
                         for i in range(n)])


def signed_distance_batch(points, polygons) -> np.ndarray:
    """``signed_distance`` for S points and S convex, counter-clockwise polygons with area (S, K, 2).

    Vectorised twin of ``signed_distance`` for long recordings (pad ragged polygons with ``pad_polygons``).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 1, 2)
    a = np.asarray(polygons, dtype=float)
    b = np.roll(a, -1, axis=1)
    ab = b - a
    denom = np.einsum("skj,skj->sk", ab, ab)
    t = np.einsum("skj,skj->sk", p - a, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(np.where(denom > 0, t, 0.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist = np.hypot(*(p - closest).transpose(2, 0, 1)).min(axis=1)
    cross = ab[..., 0] * (p[..., 1] - a[..., 1]) - ab[..., 1] * (p[..., 0] - a[..., 0])
    inside = np.all(cross >= 0.0, axis=1)
    return np.where(inside, dist, -dist)


# ----------------------------------------------------------------------------------------------------------
# Extrapolated centre of mass (Hof, Gazendam & Sinke 2005)
# ----------------------------------------------------------------------------------------------------------
def extrapolated_com(com_xy, com_velocity_xy, pendulum_length: float, gravity: float = GRAVITY) -> np.ndarray:
    """XCoM = c + v / omega0, omega0 = sqrt(g / l); ``l`` [m] is the inverted-pendulum length (CoM height).

    Works on one (2,) point or on arrays (..., 2).
    """
    omega0 = np.sqrt(gravity / float(pendulum_length))
    return np.asarray(com_xy, dtype=float) + np.asarray(com_velocity_xy, dtype=float) / omega0


# ----------------------------------------------------------------------------------------------------------
# Labels
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LabelThresholds:
    """Per-phase thresholds [m] on the signed CoM–BoS distance; a frame below its threshold is Fall Risk.

    Following Lugade et al. 2011 (and the paper, which labels with "the average measures of the stability
    margins found in literature"), the threshold depends on the support phase:

    * ``double_support`` (default −0.03 m): in double support the CoM of a stable walker lies inside the
      two-foot hull (positive margin); real healthy walkers keep at least +0.033 m. A CoM more than 3 cm
      outside the hull (ahead of the leading toes, behind the trailing heel or beyond a lateral edge) is
      Fall Risk.
    * ``single_support`` (default −0.25 m): in single support the CoM normally lies outside the small
      one-foot BoS, travelling from beside the stance heel to ahead of its toes, with a separation that
      grows during the swing; Lugade reports this CoM separation as part of normal gait, and real healthy
      walkers reach −0.167 m at the end of single support, where they lean into the next step.
      Separations beyond 25 cm are Fall Risk.
    * ``xcom_double_support`` / ``xcom_single_support`` (default None: not used): optional extra
      thresholds on the signed distance of Hof's XCoM to the same BoS; a frame is also Fall Risk when it
      is given and the XCoM distance is below it. (Not used by default: the real healthy XCoM margins in
      single support reach −0.46 … −0.52 m, too close to the values of real losses of balance to
      separate them with one number.)

    The values are derived from real healthy walking (issue 13; ``tests/unit/test_labels_real.py``): the
    shared real trials (kineticstoolkit's Vicon walk, OpenSim's Rajagopal walk; segmental CoMs from their
    markers) reach double-support margins of +0.033 … +0.047 m and single-support separations down to
    −0.167 m, so the defaults leave 6 cm and 8 cm of headroom below the worst real healthy frame. (The
    project's first thresholds, 0 / −0.16 m, were fitted to its first simulated walker and flagged real
    healthy walking.) Lugade's per-phase normative means for rollator users are not available to us.
    """

    double_support: float = -0.03
    single_support: float = -0.25
    xcom_double_support: float | None = None
    xcom_single_support: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


# The defaults: derived from real healthy walking (see LabelThresholds).
REAL_HEALTHY_THRESHOLDS = LabelThresholds()


def is_double_support(phase) -> np.ndarray:
    """Boolean mask: phase (array of GaitPhase values) is a double support."""
    phase = np.asarray(phase)
    return (phase == GaitPhase.LEFT_DOUBLE_SUPPORT) | (phase == GaitPhase.RIGHT_DOUBLE_SUPPORT)


def label_frames(margin, phase, thresholds: LabelThresholds = LabelThresholds(), xcom_margin=None) -> np.ndarray:
    """Per-frame labels (uint8 array, ``StabilityLabel`` values) from signed CoM–BoS distances [m].

    ``margin`` and ``phase`` are arrays of the same length; ``xcom_margin`` is needed only when the
    thresholds use the XCoM. A NaN margin (no BoS known) is labelled Fall Risk, the cautious choice.
    """
    margin = np.asarray(margin, dtype=float)
    ds = is_double_support(phase)
    limit = np.where(ds, thresholds.double_support, thresholds.single_support)
    risk = ~(margin >= limit)
    xt_ds, xt_ss = thresholds.xcom_double_support, thresholds.xcom_single_support
    if xt_ds is not None or xt_ss is not None:
        if xcom_margin is None:
            raise ValueError("thresholds use the XCoM but no xcom_margin was given")
        xm = np.asarray(xcom_margin, dtype=float)
        xlim = np.where(ds, -np.inf if xt_ds is None else xt_ds, -np.inf if xt_ss is None else xt_ss)
        risk |= ~(xm >= xlim)
    return np.where(risk, StabilityLabel.FALL_RISK, StabilityLabel.SAFE).astype(np.uint8)


def frame_margins(phase, left_foot_xy, right_foot_xy, com_xy, foot_length: float, foot_width: float,
                  left_heading: float = 0.0, right_heading: float = 0.0,
                  xcom_xy=None) -> tuple[float, float]:
    """(CoM margin, XCoM margin) [m] of one frame; the XCoM margin is NaN when ``xcom_xy`` is None."""
    bos = base_of_support(phase, left_foot_xy, right_foot_xy, foot_length, foot_width, left_heading, right_heading)
    m = signed_distance(com_xy, bos)
    xm = float("nan") if xcom_xy is None else signed_distance(xcom_xy, bos)
    return m, xm


def episodes(labels, value: int = StabilityLabel.FALL_RISK) -> list[tuple[int, int]]:
    """Runs of ``value`` in a label sequence as half-open index ranges [start, stop)."""
    x = np.concatenate([[False], np.asarray(labels) == value, [False]])
    edges = np.flatnonzero(np.diff(x.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]
