"""The rollator, its sensor mounts and the room it drives through.

Frames (REP-103): ``odom`` is fixed to the floor, x along the corridor; ``base_link`` is the rollator's
footprint centre on the floor (x forward, y left, z up), driving along odom +x with heading 0; the user walks
behind it at negative base_link x. ``laser`` is the LRF, turned by yaw = pi so that its x axis looks back at
the user. ``camera_color_optical_frame`` / ``camera_depth_optical_frame`` (registered depth: the same pose)
follow the optical convention: z out of the lens, x right, y down in the image.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from gaitstab_ros.extrinsics import rotation_rpy


@dataclass(frozen=True)
class Pose:
    """A sensor's pose in base_link: position [m] and yaw, pitch (about its own y, + nose down), roll [rad]."""

    x: float
    y: float
    z: float
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    def rotation(self) -> np.ndarray:
        """Rotation matrix base_link <- sensor body frame (x forward of the sensor, z up), ZYX Euler:
        Rz(yaw) Ry(pitch) Rx(roll), the URDF rpy the nodes' parameters and /tf_static use."""
        return rotation_rpy(self.roll, self.pitch, self.yaw)

    def quaternion(self) -> tuple[float, float, float, float]:
        """(x, y, z, w) of ``rotation()``."""
        return _quat_from_matrix(self.rotation())


# optical frame (z forward, x right, y down) <- sensor body frame (x forward, y left, z up)
OPTICAL_FROM_BODY = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def optical_rotation(pose: Pose) -> np.ndarray:
    """Rotation base_link <- camera optical frame."""
    return pose.rotation() @ OPTICAL_FROM_BODY.T


def _quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return (float(x), float(y), float(z), float(w))


@dataclass(frozen=True)
class Rollator:
    """Geometry of the rollator in base_link [m] and where its sensors sit.

    ``laser``: the LRF at the rear crossbar, ``laser.z`` above the floor (the scan height, 0.3–0.4 m),
    yaw = pi (looking back at the user's shanks). ``camera``: the RGB-D camera (Kinect v1 class) on a post at the
    front of the frame, 1.05 m high, yaw = pi, pitched up by 0.06 rad (``pitch`` is negative: nose up), so that
    the trunk of a 1.4-1.8 m user walking at the usual distance is 0.8-1.0 m away (inside the Kinect's 0.5 m
    minimum range) and shoulders to hips fit its 57 x 45 degree field of view.
    ``posts``: the frame tubes crossing the scan plane (x, y, radius). ``handles``: grip centres (x, ±y, z).
    """

    laser: Pose = Pose(-0.25, 0.0, 0.35, yaw=math.pi)
    camera: Pose = Pose(0.15, 0.0, 1.05, yaw=math.pi, pitch=-0.06)
    posts: tuple[tuple[float, float, float], ...] = ((-0.27, 0.28, 0.015), (-0.27, -0.28, 0.015))
    handles: tuple[float, float, float] = (-0.32, 0.24, 0.90)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Room:
    """A corridor along odom x: walls at y = ±``half_width`` (with pillars) and an end wall behind the start.

    Pillars are circles (x, y, radius) in odom, drawn by ``make_room``.
    """

    half_width: float = 1.25
    back_wall_x: float = -3.0
    pillars: tuple[tuple[float, float, float], ...] = field(default_factory=tuple)

    def as_dict(self) -> dict:
        return {"half_width": self.half_width, "back_wall_x": self.back_wall_x, "pillars": [list(p) for p in self.pillars]}


def make_room(length: float, rng: np.random.Generator, half_width: float = 1.25) -> Room:
    """A corridor ``length`` m long with pillars / furniture (circles) along its walls every 2–6 m."""
    pillars = []
    x = float(rng.uniform(1.0, 4.0))
    while x < length + 5.0:
        side = float(rng.choice([-1.0, 1.0]))
        r = float(rng.uniform(0.08, 0.25))
        pillars.append((x, side * (half_width - r), r))
        x += float(rng.uniform(2.0, 6.0))
    return Room(half_width, -3.0, tuple(pillars))
