"""Depth images: conversion to metres, robust depth at a keypoint, pinhole back-projection.

Frames: points are returned in the depth camera's optical frame (REP-103 optical: z forward along the
optical axis, x right, y down) [m]. Pixel conventions: keypoint coordinates (u, v) have their origin at
the top-left *corner* of the image (``gaitstab_msgs/Keypoint``), camera intrinsics put pixel *centres* at
integer coordinates (OpenCV / ``sensor_msgs/CameraInfo``); the half-pixel between them is applied here.
The depth image is assumed registered ("aligned") to the colour image: same viewpoint and field of view,
possibly a smaller resolution, in which case keypoint pixels are scaled by the resolution ratio.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.com.types import CameraIntrinsics, KeypointFrame


@dataclass(frozen=True)
class DepthLookup:
    """How the depth of a keypoint is read from the image.

    ``depth_half_window`` [px]: the window is (2 * depth_half_window + 1)^2 depth pixels around the
    keypoint; ``depth_min``/``depth_max`` [m]: readings outside are holes; ``depth_min_valid`` [pixels]: fewer
    valid readings and the keypoint has no depth; ``depth_band`` [m]: only readings within ``depth_band`` of
    the window's near quartile are kept (the user is the nearest surface; a window straddling the body's
    silhouette must not average the body with the background); the depth is their median. The fields are
    named as the com_estimator parameters that set them (``gaitstab_ros.com.config``).
    """

    depth_half_window: int = 2
    depth_min: float = 0.2
    depth_max: float = 4.0
    depth_min_valid: int = 3
    depth_band: float = 0.08


def depth_to_metres(raw: np.ndarray, encoding: str) -> np.ndarray:
    """A depth image as float32 metres with NaN for "no reading".

    ``16UC1`` / ``mono16``: unsigned millimetres, 0 = no reading (REP-118); ``32FC1``: metres, 0, NaN
    and inf = no reading. Raises ValueError for another encoding or a non-2D array.
    """
    a = np.asarray(raw)
    if a.ndim != 2:
        raise ValueError(f"depth image must be 2D, got shape {a.shape}")
    if encoding in ("16UC1", "mono16"):
        m = a.astype(np.float32)
        m[a == 0] = np.nan
        m *= np.float32(0.001)
        return m
    if encoding == "32FC1":
        m = a.astype(np.float32, copy=True)
        m[~np.isfinite(m) | (m <= 0)] = np.nan
        return m
    raise ValueError(f"unsupported depth encoding {encoding!r} (expected 16UC1 or 32FC1)")


def robust_depth(depth_m: np.ndarray, u: np.ndarray, v: np.ndarray, lookup: DepthLookup = DepthLookup()) -> np.ndarray:
    """Depth [m] at keypoint pixels ``(u, v)`` (corner-origin coordinates *in this depth image*).

    Returns an array like ``u``; NaN where the keypoint is off the image, non-finite, or its window has
    fewer than ``lookup.depth_min_valid`` usable readings.
    """
    u = np.atleast_1d(np.asarray(u, dtype=float))
    v = np.atleast_1d(np.asarray(v, dtype=float))
    h, w = depth_m.shape
    out = np.full(u.shape, np.nan)
    r = lookup.depth_half_window
    for k, (uk, vk) in enumerate(zip(u.ravel().tolist(), v.ravel().tolist())):
        if not (0.0 <= uk < w and 0.0 <= vk < h):  # off the image, or NaN
            continue
        col, row = int(uk), int(vk)  # floor: both are >= 0
        # the window's pixels inside the image (a slice clips at the far edges by itself)
        window = depth_m[max(row - r, 0):row + r + 1, max(col - r, 0):col + r + 1]
        z = _window_depth(window.ravel().tolist(), lookup)
        if z is not None:
            out.flat[k] = z
    return out


def _window_depth(readings: list[float], lookup: DepthLookup) -> float | None:
    """The median [m] of the ``readings`` [m] within ``lookup.depth_band`` of their near quartile, counting
    only readings in [depth_min, depth_max] (NaN and inf are not); None with fewer than ``depth_min_valid``
    of them."""
    lo_d, hi_d = lookup.depth_min, lookup.depth_max
    good = sorted(z for z in readings if lo_d <= z <= hi_d)
    n = len(good)
    if n < lookup.depth_min_valid or n == 0:
        return None
    z_ref = good[(n - 1) // 4]
    lo = bisect.bisect_left(good, z_ref - lookup.depth_band)
    hi = bisect.bisect_right(good, z_ref + lookup.depth_band)
    m = hi - lo  # >= 1: z_ref itself; the values are sorted, so the median is the middle one(s)
    return 0.5 * (good[lo + (m - 1) // 2] + good[lo + m // 2])


def back_project(u: np.ndarray, v: np.ndarray, z: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    """Pinhole back-projection of corner-origin pixels ``(u, v)`` with depth ``z`` [m] (the optical-axis
    coordinate, as depth cameras report it) to (N, 3) points in the optical frame [m]."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    v = np.atleast_1d(np.asarray(v, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    x = (u - 0.5 - K.cx) / K.fx * z
    y = (v - 0.5 - K.cy) / K.fy * z
    out = np.empty(x.shape + (3,))
    out[..., 0] = x
    out[..., 1] = y
    out[..., 2] = z
    return out


def project(points: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    """Inverse of :func:`back_project`: (N, 3) optical-frame points [m] to (N, 2) corner-origin pixels."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    z = p[:, 2]
    return np.stack([p[:, 0] / z * K.fx + K.cx + 0.5, p[:, 1] / z * K.fy + K.cy + 0.5], axis=-1)


def lift_keypoints(frame: KeypointFrame, depth_m: np.ndarray, K: CameraIntrinsics, *,
                   min_confidence: float = 0.3, lookup: DepthLookup = DepthLookup()) -> np.ndarray:
    """3D positions (N, 3) in the depth camera's optical frame [m] of the frame's keypoints; NaN rows for
    keypoints below ``min_confidence``, off the image, or without usable depth.

    Keypoint pixels are in the colour image (``frame.width`` x ``frame.height``); they are scaled to the
    depth image, whose size must equal ``K``'s (raises ValueError otherwise: the caller counts it).
    """
    return lift_pixels(frame.uv, frame.confidence, (frame.width, frame.height), depth_m, K,
                       min_confidence=min_confidence, lookup=lookup)


def lift_pixels(uv: np.ndarray, confidence: np.ndarray, image_size: tuple[int, int], depth_m: np.ndarray,
                K: CameraIntrinsics, *, min_confidence: float = 0.3, lookup: DepthLookup = DepthLookup()) -> np.ndarray:
    """:func:`lift_keypoints` on bare arrays: ``uv`` (N, 2) colour pixels, ``confidence`` (N,), the colour
    image's (width, height)."""
    if depth_m.shape != (K.height, K.width):
        raise ValueError(f"depth image is {depth_m.shape[1]}x{depth_m.shape[0]} but camera_info says "
                         f"{K.width}x{K.height}")
    width, height = image_size
    if width <= 0 or height <= 0:
        raise ValueError(f"keypoint frame has no image size ({width}x{height})")
    u = uv[:, 0] * (K.width / width)
    v = uv[:, 1] * (K.height / height)
    u[~((confidence >= min_confidence) & (confidence > 0) & np.isfinite(confidence))] = np.nan
    z = robust_depth(depth_m, u, v, lookup)
    return back_project(u, v, z, K)
