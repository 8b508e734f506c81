"""Leg detection in one laser scan: cleaned points -> region of interest -> segments -> leg candidates.

All geometry after cleaning is in ``base_link`` (x forward, y left; the user is behind the rollator at
negative x); the laser's pose in ``base_link`` comes from the config. Steps:

1. **Clean**: beams that are NaN, +-inf, zero, below ``range_min`` or at/above ``range_max`` are dropped.
   Segmentation runs over the remaining points in beam order, so a dropout inside a leg does not split it.
2. **Region of interest**: a rectangle in ``base_link`` (``roi_*``), less the rollator's own parts that cross the
   scan plane (``ignore_circles``: a self filter).
3. **Segment** by jump distance: consecutive points farther apart than ``jump_distance`` start a new segment.
   The straight part of a segment too long for one leg (a wall, possibly with a leg touching it) is dropped and
   the rest segmented again (``wall_tolerance``).
4. **Candidates**: per segment the number of points, the width (first to last point), an algebraic circle
   fit (centre, radius and RMS residual: the measure of fit). A segment of ``leg_width_min..leg_width_max``
   with a good fit (residual <= ``max_fit_residual``, radius <= ``max_leg_radius``) is one leg, its centre placed
   behind the points' centroid along the ray: ``centre_depth_per_width`` times the median width of the last
   ``width_window`` single-leg segments (the person's legs: the detector keeps that history), or, until
   there are enough of them or with the ratio 0, ``pi/4 * leg_radius`` (the centroid of a visible half circle). A wider segment up to ``blob_width_max`` is two legs seen as
   one blob (they touch while passing each other): it is split at its deepest point and, if both halves
   are good leg arcs by the same fit test, gives two candidates flagged ``merged`` (less certain positions).

A scan that cannot be interpreted (no beams, beam count not matching the angles, non-finite or non-positive
increment, ...) gives an empty :class:`Detections`, never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.types import LaserScanData

_WALL_RUN = 1.25  # a straight run longer than this many leg_width_max is a wall
_CENTROID_DEPTH = math.pi / 4.0  # centroid of a half circle sampled uniformly across its width, in radii
_MIN_WIDTHS = 20  # single-leg segments before their median width sets the centroid depth
OUTSIDE_MAX_RANGE = 5.0  # [m] from the laser: farther leg-like segments outside the ROI are not counted


@dataclass(frozen=True)
class Detections:
    """Leg candidates of one scan, in ``base_link``.

    positions (M, 2) [m]; widths (M,) [m]; n_points (M,); residuals (M,) RMS circle-fit residual [m] (for a
    split blob: that of the whole blob); merged (M,) True for the two halves of a two-leg blob. ``valid`` is
    False when the scan itself was unusable; ``n_points_roi`` counts the cleaned returns inside the ROI.
    """

    stamp: float
    positions: np.ndarray
    widths: np.ndarray
    n_points: np.ndarray
    residuals: np.ndarray
    merged: np.ndarray
    valid: bool = True
    n_points_roi: int = 0

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @staticmethod
    def empty(stamp: float = float("nan"), valid: bool = False, n_points_roi: int = 0) -> "Detections":
        z = np.zeros(0)
        return Detections(stamp, np.zeros((0, 2)), z, np.zeros(0, int), z, np.zeros(0, bool), valid, n_points_roi)


def usable_ranges(scan: LaserScanData) -> np.ndarray | None:
    """The scan's ranges as a 1-D float64 array if the scan can be interpreted, else None.

    Usable: stamp and angles finite, increment positive, range_max not NaN, ranges numeric, one-dimensional
    and exactly as many as the angles imply.
    """
    try:
        vals = (scan.angle_min, scan.angle_max, scan.angle_increment, scan.stamp)
        if not all(math.isfinite(float(v)) for v in vals) or math.isnan(float(scan.range_max)):
            return None
        r = np.asarray(scan.ranges)
        if r.ndim != 1 or r.size == 0 or r.dtype.kind not in "fiu" or scan.expected_beams != r.size:
            return None
        return r.astype(np.float64, copy=False)
    except (TypeError, ValueError, AttributeError):
        return None


def scan_is_usable(scan: LaserScanData) -> bool:
    """True if :func:`usable_ranges` accepts the scan."""
    return usable_ranges(scan) is not None


class LegDetector:
    """Scan -> :class:`Detections` with the config's ROI, segmentation and shape limits.

    Beam directions are cached per scan geometry, so a steady sensor costs one trig evaluation in total.
    """

    def __init__(self, config: LegTrackerConfig):
        self.config = config
        c, s = math.cos(config.laser_yaw), math.sin(config.laser_yaw)
        self._rot = np.array([[c, -s], [s, c]])
        self._origin = np.array([config.laser_x, config.laser_y])
        self._ignore = config.ignore  # (K, 3) self-filter circles in base_link
        self._geometry: tuple | None = None
        self._dirs: np.ndarray | None = None  # (n, 2) unit beam directions in base_link
        self._widths = np.zeros(max(config.width_window, 1))  # ring of recent single-leg widths [m]
        self._n_widths = 0

    def reset(self) -> None:
        """Forget the widths of the legs seen so far (another person, another recording)."""
        self._n_widths = 0

    @property
    def centroid_depth(self) -> float:
        """How far behind the centroid of its returns a leg's axis is placed now [m]."""
        cfg = self.config
        n = min(self._n_widths, len(self._widths))
        if cfg.centre_depth_per_width > 0 and n >= _MIN_WIDTHS:
            return cfg.centre_depth_per_width * float(np.median(self._widths[:n]))
        return _CENTROID_DEPTH * cfg.leg_radius

    def _remember_widths(self, widths: np.ndarray) -> None:
        widths = widths[-len(self._widths):]
        self._widths[(self._n_widths + np.arange(len(widths))) % len(self._widths)] = widths
        self._n_widths += len(widths)

    @property
    def laser_origin(self) -> np.ndarray:
        """The laser's position in ``base_link`` [m]."""
        return self._origin

    def _beam_directions(self, scan: LaserScanData) -> np.ndarray:
        key = (float(scan.angle_min), float(scan.angle_increment), len(scan.ranges))
        if key != self._geometry:
            angles = key[0] + key[1] * np.arange(key[2]) + self.config.laser_yaw
            self._dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
            self._geometry = key
        return self._dirs

    def points(self, scan: LaserScanData) -> np.ndarray:
        """Cleaned returns inside the ROI, in beam order, in ``base_link`` (P, 2) [m]; empty if unusable."""
        r = usable_ranges(scan)
        if r is None:
            return np.zeros((0, 2))
        with np.errstate(invalid="ignore"):
            lo = max(float(scan.range_min), 0.0) if math.isfinite(float(scan.range_min)) else 0.0
            hi = float(scan.range_max)
            ok = np.isfinite(r) & (r > lo) & (r > 0.0) & (r < hi)
        if not ok.any():
            return np.zeros((0, 2))
        pts = self._beam_directions(scan)[ok] * r[ok, None] + self._origin
        cfg = self.config
        roi = ((pts[:, 0] >= cfg.roi_x_min) & (pts[:, 0] <= cfg.roi_x_max)
               & (pts[:, 1] >= cfg.roi_y_min) & (pts[:, 1] <= cfg.roi_y_max))
        for cx, cy, rad in self._ignore:
            roi &= (pts[:, 0] - cx) ** 2 + (pts[:, 1] - cy) ** 2 > rad * rad
        return pts[roi]

    def detect(self, scan: LaserScanData) -> Detections:
        """Leg candidates of one scan (see the module docstring)."""
        stamp = float(scan.stamp) if _finite(scan.stamp) else float("nan")
        if not scan_is_usable(scan):
            return Detections.empty(stamp, valid=False)
        pts = self.points(scan)  # checks the scan again: cheap next to the rest
        if len(pts) == 0:
            return Detections.empty(stamp, valid=True)
        return self.detect_points(pts, stamp)

    def detect_points(self, pts: np.ndarray, stamp: float) -> Detections:
        """Leg candidates from cleaned ROI points in beam order (P, 2), ``base_link``."""
        cfg = self.config
        starts, counts = segment(pts, cfg.jump_distance)
        if cfg.wall_tolerance > 0:
            pts, starts, counts = self._remove_walls(pts, starts, counts)
            if len(pts) == 0:
                return Detections.empty(stamp, valid=True, n_points_roi=0)
        centroid, radius, resid = fit_circles(pts, starts, counts)
        keep = counts >= cfg.min_points
        starts, counts, centroid, radius, resid = starts[keep], counts[keep], centroid[keep], radius[keep], resid[keep]
        if len(starts) == 0:
            return Detections.empty(stamp, valid=True, n_points_roi=len(pts))
        first, last = pts[starts], pts[starts + counts - 1]
        widths = np.hypot(*(last - first).T)
        single = ((widths >= cfg.leg_width_min) & (widths <= cfg.leg_width_max)
                  & (resid <= cfg.max_fit_residual) & (radius <= cfg.max_leg_radius))
        blob = (widths > cfg.leg_width_max) & (widths <= cfg.blob_width_max) & (counts >= 2 * cfg.min_points)

        depth = self.centroid_depth  # from the widths before this scan's
        self._remember_widths(widths[single])
        pos = [self._centre_from_centroid(centroid[single], depth)]
        wid, npt, res, mer = [widths[single]], [counts[single]], [resid[single]], [np.zeros(single.sum(), bool)]
        for k in np.flatnonzero(blob):
            halves = split_blob(pts[starts[k]:starts[k] + counts[k]], self._origin)
            if halves is None or min(len(h) for h in halves) < cfg.min_points:
                continue
            hp = np.concatenate(halves)
            _, h_radius, h_resid = fit_circles(hp, np.array([0, len(halves[0])]),
                                              np.array([len(halves[0]), len(halves[1])]))
            if (h_radius > cfg.max_leg_radius).any() or (h_resid > cfg.max_fit_residual).any():
                continue  # one big round thing (a pillar), or no two leg arcs
            for half in halves:
                pos.append(self._centre_from_centroid(half.mean(axis=0, keepdims=True), depth))
                wid.append(np.array([np.hypot(*(half[-1] - half[0]))]))
                npt.append(np.array([len(half)]))
                res.append(np.array([resid[k]]))
                mer.append(np.array([True]))
        return Detections(stamp, np.concatenate(pos), np.concatenate(wid), np.concatenate(npt).astype(int),
                          np.concatenate(res), np.concatenate(mer), True, len(pts))

    def count_outside_roi(self, scan: LaserScanData, max_range: float = OUTSIDE_MAX_RANGE) -> int:
        """How many leg-like segments the scan holds outside the region of interest, within ``max_range`` [m]
        of the laser (0 for an unusable scan). For diagnostics only (legs seen, but not where the ROI is); it
        changes nothing the detector remembers.

        Cheaper than :meth:`detect`: the cleaned returns outside the ROI (and outside ``ignore_circles``) are
        segmented by ``jump_distance``, and a segment counts when it has ``min_points`` returns, a width of
        ``leg_width_min..leg_width_max`` and a circle fit within ``max_fit_residual`` / ``max_leg_radius``
        (no wall removal, no blob splitting). Run it only when the ROI holds no candidate.
        """
        r = usable_ranges(scan)
        if r is None:
            return 0
        cfg = self.config
        with np.errstate(invalid="ignore"):
            lo = max(float(scan.range_min), 0.0) if math.isfinite(float(scan.range_min)) else 0.0
            hi = min(float(scan.range_max), float(max_range))
            ok = np.isfinite(r) & (r > lo) & (r > 0.0) & (r < hi)
        if not ok.any():
            return 0
        rr, d = r[ok], self._beam_directions(scan)[ok]
        x, y = d[:, 0] * rr + self._origin[0], d[:, 1] * rr + self._origin[1]
        out = (x < cfg.roi_x_min) | (x > cfg.roi_x_max) | (y < cfg.roi_y_min) | (y > cfg.roi_y_max)
        for cx, cy, rad in self._ignore:
            out &= (x - cx) * (x - cx) + (y - cy) * (y - cy) > rad * rad
        if not out.any():
            return 0
        pts = np.stack([x[out], y[out]], axis=1)
        starts, counts = segment(pts, cfg.jump_distance)
        widths = np.hypot(*(pts[starts + counts - 1] - pts[starts]).T)
        sized = (counts >= cfg.min_points) & (widths >= cfg.leg_width_min) & (widths <= cfg.leg_width_max)
        if not sized.any():
            return 0  # the usual case (walls, clutter, nobody there): no circle fits needed
        starts, counts = starts[sized], counts[sized]
        first = np.cumsum(counts) - counts  # the leg-sized segments' points only, gathered for the fits
        idx = np.repeat(starts - first, counts) + np.arange(int(counts.sum()))
        _, radius, resid = fit_circles(pts[idx], first, counts)
        return int(np.count_nonzero((resid <= cfg.max_fit_residual) & (radius <= cfg.max_leg_radius)))

    def _remove_walls(self, pts: np.ndarray, starts: np.ndarray, counts: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Drop the straight part of every segment wider than ``leg_width_max`` (a wall), then segment again.

        A leg touching a wall joins it into one long segment; the wall's returns lie within ``wall_tolerance``
        of the segment's best line (total least squares, refitted once on its own inliers), the leg bulges out of
        it towards the laser and stays. Only a straight run longer than 1.25 ``leg_width_max`` counts as a wall:
        two legs side by side (whose arc tops also line up) or a pillar are left alone.
        """
        cfg = self.config
        widths = np.hypot(*(pts[starts + counts - 1] - pts[starts]).T)
        long_ = np.flatnonzero((widths > cfg.leg_width_max) & (counts >= 4))
        if len(long_) == 0:
            return pts, starts, counts
        keep = np.ones(len(pts), bool)
        for k in long_:
            seg = pts[starts[k]:starts[k] + counts[k]]
            inl = np.ones(len(seg), bool)
            for _ in range(2):
                c = seg[inl].mean(axis=0)
                _, _, vt = np.linalg.svd(seg[inl] - c, full_matrices=False)
                d = np.abs((seg - c) @ vt[1])
                inl = d <= cfg.wall_tolerance
                if inl.sum() < 3:
                    break
            if inl.sum() >= 3:
                along = (seg[inl] - c) @ vt[0]
                if along.max() - along.min() > _WALL_RUN * cfg.leg_width_max:
                    keep[starts[k]:starts[k] + counts[k]] &= ~inl
        pts = pts[keep]
        starts, counts = segment(pts, cfg.jump_distance)
        return pts, starts, counts

    def _centre_from_centroid(self, centroid: np.ndarray, depth: float) -> np.ndarray:
        """Move centroids (K, 2) ``depth`` [m] away from the laser: the leg's axis, not its surface."""
        ray = centroid - self._origin
        norm = np.maximum(np.hypot(ray[:, 0], ray[:, 1]), 1e-9)
        return centroid + ray / norm[:, None] * depth


def segment(pts: np.ndarray, jump: float) -> tuple[np.ndarray, np.ndarray]:
    """Split points in beam order where consecutive ones are more than ``jump`` [m] apart.

    Returns (starts, counts): index of each segment's first point and its number of points.
    """
    if len(pts) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    gaps = np.hypot(*np.diff(pts, axis=0).T) > jump
    starts = np.concatenate([[0], np.flatnonzero(gaps) + 1])
    counts = np.diff(np.concatenate([starts, [len(pts)]]))
    return starts, counts


def fit_circles(pts: np.ndarray, starts: np.ndarray, counts: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algebraic (Kasa) circle fit of every segment at once.

    Returns centroids (S, 2), fitted radii (S,) [m] (inf for a degenerate, e.g. straight, segment) and RMS
    residuals (S,) of the points' distances to the fitted circle [m].
    """
    n = counts.astype(float)
    centroid = np.add.reduceat(pts, starts, axis=0) / n[:, None]
    q = pts - np.repeat(centroid, counts, axis=0)  # centred per segment: well conditioned
    x, y = q[:, 0], q[:, 1]
    zz = x * x + y * y
    sums = np.add.reduceat(np.stack([x * x, x * y, y * y, x * zz, y * zz, zz], axis=1), starts, axis=0)
    sxx, sxy, syy, sxz, syz, sz = sums.T
    # minimise sum (zz + a x + b y + c)^2 with centred data (sum x = sum y = 0): c = -sz/n and
    # [sxx sxy; sxy syy] [a b]^T = -[sxz syz]^T
    det = sxx * syy - sxy * sxy
    scale = np.maximum(sxx + syy, 1e-300) ** 2
    good = det > 1e-9 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(good, -(syy * sxz - sxy * syz) / det, 0.0)
        b = np.where(good, -(sxx * syz - sxy * sxz) / det, 0.0)
    c = -sz / n
    r2 = (a * a + b * b) / 4.0 - c
    radius = np.where(good & (r2 > 0), np.sqrt(np.maximum(r2, 0.0)), np.inf)
    centre = np.stack([-a / 2.0, -b / 2.0], axis=1)
    d = np.hypot(*(q - np.repeat(centre, counts, axis=0)).T) - np.repeat(np.where(np.isfinite(radius), radius, 0.0), counts)
    resid = np.sqrt(np.add.reduceat(d * d, starts) / n)
    resid = np.where(np.isfinite(radius), resid, np.inf)
    return centroid, radius, resid


def split_blob(blob: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Split the points of a two-leg blob (in beam order) at the deepest point of its middle half.

    Two touching legs seen from the laser are two convex bumps with a notch between them; the notch is the
    point farthest from the laser. Returns the two halves, or None for fewer than 4 points.
    """
    n = len(blob)
    if n < 4:
        return None
    lo, hi = n // 4, max(n // 4 + 1, (3 * n) // 4)
    depth = np.hypot(*(blob[lo:hi] - origin).T)
    cut = lo + int(np.argmax(depth))
    cut = min(max(cut, 1), n - 1)
    return blob[:cut], blob[cut:]


def _finite(v) -> bool:
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False
