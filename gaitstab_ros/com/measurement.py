"""One keypoint frame plus its depth image to one CoM detection in base_link (or a reason why not).

Steps (paper Sec. III-B): lift the torso keypoints to 3D with the depth image and the camera intrinsics
(:mod:`~gaitstab_ros.com.depth`), transform them to base_link with the camera extrinsics
(:mod:`~gaitstab_ros.com.transforms`), move each to a CoM vote with the ellipsoid body model
(:mod:`~gaitstab_ros.com.body_model`), drop votes outside the region where a user can be, and take the
median. Votes farther than ``max_vote_spread`` from
that median (a keypoint whose depth window saw the background, a left/right swap) are dropped; the rest
give the CoM by the body model's ``combine`` (hips and upper trunk weighted by ``com_trunk_fraction``); a frame
left with fewer than ``min_torso_points`` votes is rejected.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from itertools import compress

import numpy as np

from gaitstab_ros.com.body_model import EllipsoidBodyModel
from gaitstab_ros.com.depth import DepthLookup, lift_pixels
from gaitstab_ros.com.keypoints import TORSO_KEYPOINTS
from gaitstab_ros.com.transforms import CameraExtrinsics
from gaitstab_ros.com.types import CameraIntrinsics, ComMeasurement, KeypointFrame


class Rejection(str, Enum):
    """Why a keypoint frame gave no CoM detection."""

    FEW_POINTS = "few_points"   # fewer than min_torso_points consistent torso keypoints with depth
    BAD_INPUT = "bad_input"     # depth image and camera_info disagree, or no camera_info yet


@dataclass(frozen=True)
class MeasurementConfig:
    """``min_keypoint_confidence`` in [0, 1] for a keypoint to be used; ``min_torso_points`` consistent torso
    keypoints needed; ``max_vote_spread`` [m]; ``com_roi_x``/``com_roi_y`` [m]: where in base_link a CoM can be (the
    user walks 0.3-0.9 m behind the sensors); a vote outside is a keypoint whose depth came from the
    background and is dropped; ``torso_min_height``/``torso_max_height`` [m]: torso points outside this band of
    base_link z are dropped (floor, ceiling); the depth lookup as in :class:`DepthLookup`."""

    min_keypoint_confidence: float = 0.3
    min_torso_points: int = 2
    max_vote_spread: float = 0.12
    com_roi_x: tuple[float, float] = (-1.4, -0.2)
    com_roi_y: tuple[float, float] = (-0.7, 0.7)
    torso_min_height: float = 0.3
    torso_max_height: float = 2.2
    lookup: DepthLookup = field(default_factory=DepthLookup)


@dataclass(frozen=True)
class _TorsoLayout:
    """Where the torso keypoints are in a frame with a given list of keypoint names: their ``rows`` (M,),
    ``names`` and body-model ``offsets`` (M, 2) [m] from keypoint to CoM in base_link."""

    rows: np.ndarray
    names: tuple[str, ...]
    offsets: np.ndarray


class ComMeasurer:
    """Per-frame CoM detection; keeps only its configuration and, per keypoint name list seen, where the
    torso keypoints are in it (a detector sends the same list every frame)."""

    _MAX_LAYOUTS = 8

    def __init__(self, extrinsics: CameraExtrinsics = CameraExtrinsics(), body: EllipsoidBodyModel = EllipsoidBodyModel(),
                 cfg: MeasurementConfig = MeasurementConfig()):
        self.extrinsics = extrinsics
        self.body = body
        self.cfg = cfg

    @property
    def body(self) -> EllipsoidBodyModel:
        return self._body

    @body.setter
    def body(self, body: EllipsoidBodyModel) -> None:
        self._body = body
        self._layouts: dict[tuple[str, ...], _TorsoLayout] = {}  # they hold the body's offsets

    def _layout(self, names: tuple[str, ...]) -> _TorsoLayout:
        layout = self._layouts.get(names)
        if layout is None:
            rows = [i for i, n in enumerate(names) if n in TORSO_KEYPOINTS]
            torso = tuple(names[i] for i in rows)
            layout = _TorsoLayout(np.array(rows, dtype=np.intp), torso, self._body.offsets(torso))
            if len(self._layouts) >= self._MAX_LAYOUTS:
                self._layouts.clear()
            self._layouts[names] = layout
        return layout

    def _torso(self, frame: KeypointFrame, depth_m: np.ndarray,
               K: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """Valid torso keypoints in base_link (M, 3) [m], their CoM offsets (M, 2) [m] and names."""
        layout = self._layout(tuple(frame.names))
        if not layout.names:
            return np.zeros((0, 3)), np.zeros((0, 2)), ()
        rows = layout.rows
        pts = self.extrinsics.optical_to_base(
            lift_pixels(frame.uv[rows], frame.confidence[rows], (frame.width, frame.height), depth_m, K,
                        min_confidence=self.cfg.min_keypoint_confidence, lookup=self.cfg.lookup))
        z = pts[:, 2]
        ok = np.isfinite(pts).all(axis=1) & (z >= self.cfg.torso_min_height) & (z <= self.cfg.torso_max_height)
        return pts[ok], layout.offsets[ok], tuple(compress(layout.names, ok.tolist()))

    def torso_points(self, frame: KeypointFrame, depth_m: np.ndarray, K: CameraIntrinsics) -> tuple[np.ndarray, tuple[str, ...]]:
        """Valid torso keypoints in base_link (M, 3) [m] and their names. Raises ValueError on a depth image
        whose size differs from ``K``'s."""
        pts, _, names = self._torso(frame, depth_m, K)
        return pts, names

    def measure(self, frame: KeypointFrame, depth_m: np.ndarray, K: CameraIntrinsics | None) -> ComMeasurement | Rejection:
        """The CoM detection of ``frame`` with the depth image ``depth_m`` [m] (H, W) it was paired with."""
        if K is None:
            return Rejection.BAD_INPUT
        try:
            pts, offsets, names = self._torso(frame, depth_m, K)
        except ValueError:
            return Rejection.BAD_INPUT
        need = max(1, self.cfg.min_torso_points)
        if len(names) < need:
            return Rejection.FEW_POINTS
        votes = pts[:, :2] + offsets  # the body model's votes (EllipsoidBodyModel.votes)
        inside = self._in_roi(votes)
        if np.count_nonzero(inside) < need:
            return Rejection.FEW_POINTS
        votes, pts = votes[inside], pts[inside]
        names = tuple(compress(names, inside.tolist()))
        d = votes - _median(votes)
        keep = np.hypot(d[:, 0], d[:, 1]) <= self.cfg.max_vote_spread
        n_keep = np.count_nonzero(keep)
        if n_keep < need:
            return Rejection.FEW_POINTS
        if n_keep < len(keep):
            votes, pts = votes[keep], pts[keep]
            names = tuple(compress(names, keep.tolist()))
        com = self._body.combine(votes, names)
        return ComMeasurement(frame.stamp_ns, com, _median(pts), int(len(votes)), _std(votes))

    def _in_roi(self, votes: np.ndarray) -> np.ndarray:
        """Which CoM votes (N, 2) [m] lie in the region of base_link where a user can be."""
        c = self.cfg
        x, y = votes[:, 0], votes[:, 1]
        return (x >= c.com_roi_x[0]) & (x <= c.com_roi_x[1]) & (y >= c.com_roi_y[0]) & (y <= c.com_roi_y[1])


def _median(a: np.ndarray) -> np.ndarray:
    """Per-column median of a small (n, k) array (np.median's overhead dominates at n <= 5)."""
    s = np.sort(a, axis=0)
    n = s.shape[0]
    return 0.5 * (s[(n - 1) // 2] + s[n // 2])


def _std(a: np.ndarray) -> np.ndarray:
    """Per-column population SD of a small (n, k) array, 0 for n = 1: ``a.std(axis=0)``'s arithmetic without
    its overhead."""
    n = a.shape[0]
    if n < 2:
        return np.zeros(a.shape[1])
    d = a - np.add.reduce(a, axis=0, keepdims=True) / n
    return np.sqrt(np.add.reduce(d * d, axis=0) / n)
