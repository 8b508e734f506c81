"""Synthetic laser scans of two legs, for the leg tracker's tests and benchmark (not the simulator).

:func:`raycast_circles` casts a scan at circles (leg cross-sections at laser height) given in ``base_link``;
:func:`synthetic_walk` makes a simple periodic gait behind a rollator moving forward at constant speed, with
the true gait phase per frame. The project's simulator (``gaitstab_ros.sim``) is the realistic source for
evaluation; this module only has to be simple, fast and exactly known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.types import GaitPhase, LaserScanData


def raycast_circles(centres: np.ndarray, radii: np.ndarray | float, *, stamp: float = 0.0,
                    laser_xy: tuple[float, float] = (0.0, 0.0), laser_yaw: float = math.pi,
                    n_beams: int = 720, fov: float = math.radians(270.0), range_min: float = 0.02,
                    range_max: float = 10.0, noise_std: float = 0.0, dropout: float = 0.0,
                    background: float | None = None, rng: np.random.Generator | None = None,
                    frame_id: str = "laser") -> LaserScanData:
    """A LaserScan of circles (K, 2) in ``base_link`` seen by a laser at ``laser_xy``/``laser_yaw``.

    Beams span ``fov`` centred on the laser's x axis; a beam that hits nothing reads +inf, or ``background``
    [m] if given (a round room around the laser: every beam returns, the detector's worst case).
    ``noise_std`` [m] is Gaussian range noise, ``dropout`` the probability that a beam reads NaN.
    """
    centres = np.atleast_2d(np.asarray(centres, float))
    radii = np.broadcast_to(np.asarray(radii, float), (len(centres),))
    inc = fov / (n_beams - 1)
    angles = -fov / 2 + inc * np.arange(n_beams)
    world = angles + laser_yaw
    d = np.stack([np.cos(world), np.sin(world)], axis=1)  # (n, 2) in base_link
    rel = centres - np.asarray(laser_xy, float)  # (K, 2)
    proj = d @ rel.T  # (n, K) along-beam distance of each centre
    perp2 = np.sum(rel * rel, axis=1)[None, :] - proj ** 2
    disc = radii[None, :] ** 2 - perp2
    with np.errstate(invalid="ignore"):
        t = np.where((disc >= 0) & (proj > 0), proj - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    r = t.min(axis=1) if len(centres) else np.full(n_beams, np.inf)
    if background is not None:
        r = np.minimum(r, background)
    if rng is not None and noise_std > 0:
        r = np.where(np.isfinite(r), r + rng.normal(0.0, noise_std, n_beams), r)
    if rng is not None and dropout > 0:
        r = np.where(rng.random(n_beams) < dropout, np.nan, r)
    return LaserScanData(stamp=float(stamp), angle_min=float(angles[0]), angle_max=float(angles[-1]),
                         angle_increment=float(inc), range_min=range_min, range_max=range_max,
                         ranges=r.astype(np.float32), frame_id=frame_id)


@dataclass(frozen=True)
class Walk:
    """A synthetic walk: times (T,) [s], left/right leg centres (T, 2) in ``base_link`` [m], phases (T,)."""

    t: np.ndarray
    left: np.ndarray
    right: np.ndarray
    phase: np.ndarray


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)


def synthetic_walk(duration: float = 10.0, rate: float = 25.0, *, speed: float = 0.45, stride_time: float = 1.3,
                   double_support: float = 0.14, step_width: float = 0.20, distance: float = 0.55,
                   t0: float = 0.0, rng: np.random.Generator | None = None) -> Walk:
    """Both legs' centres in ``base_link`` while the rollator moves forward at ``speed`` [m/s].

    A stance foot is fixed on the ground (so it moves backwards at ``-speed`` in ``base_link``); a swing foot
    travels one stride with a minimum-jerk profile. ``double_support`` is the fraction of the cycle spent in
    each double support; the legs' mean x is ``-distance``. With ``rng``, the start of the cycle is random.
    """
    t = t0 + np.arange(int(round(duration * rate))) / rate
    stride = speed * stride_time
    phase0 = rng.random() if rng is not None else 0.0
    c = (t - t0) / stride_time + phase0  # cycles since a left heel strike
    k, f = np.floor(c), c - np.floor(c)
    ds = double_support
    # left: heel strike at f=0, toe off at f=0.5+ds, swing until f=1
    left_sw = f >= 0.5 + ds
    left_x = k * stride + np.where(left_sw, stride * _min_jerk((f - 0.5 - ds) / (0.5 - ds)), 0.0)
    # right: heel strike at f=0.5, toe off at f=ds, swing f in [ds, 0.5)
    right_sw = (f >= ds) & (f < 0.5)
    right_base = np.where(f < ds, k - 0.5, np.where(f < 0.5, k - 0.5, k + 0.5)) * stride
    right_x = right_base + np.where(right_sw, stride * _min_jerk((f - ds) / (0.5 - ds)), 0.0)
    body = (t - t0) * speed + (phase0 * stride)  # world x of the rollator (minus an offset)
    lx, rx = left_x - body, right_x - body
    off = -distance - 0.5 * np.mean(lx + rx)
    phase = np.select([f < ds, f < 0.5, f < 0.5 + ds], [GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.LEFT_STANCE_RIGHT_SWING,
                                                        GaitPhase.RIGHT_DOUBLE_SUPPORT], GaitPhase.RIGHT_STANCE_LEFT_SWING)
    left = np.stack([lx + off, np.full_like(t, step_width / 2)], axis=1)
    right = np.stack([rx + off, np.full_like(t, -step_width / 2)], axis=1)
    return Walk(t, left, right, phase.astype(int))


def walk_scans(walk: Walk, *, radius: float = 0.055, rng: np.random.Generator | None = None,
               **raycast_kwargs) -> list[LaserScanData]:
    """One scan per frame of ``walk`` (keyword arguments go to :func:`raycast_circles`)."""
    return [raycast_circles(np.stack([walk.left[i], walk.right[i]]), radius, stamp=float(walk.t[i]), rng=rng,
                            **raycast_kwargs) for i in range(len(walk.t))]
