"""Rigid transforms between the camera's optical frame and ``base_link``.

``base_link`` (REP-103): x forward, y left, z up, metres. The camera's *body* frame (``camera_link`` in
REP-103 terms) has x along the optical axis, y left, z up; its pose in base_link is the parameters
``camera_position`` [m] and ``camera_rpy`` [rad] (roll about x, then pitch about y, then yaw about z, i.e.
R = Rz(yaw) Ry(pitch) Rx(roll), as URDF and tf2 use them). The *optical* frame (REP-103 optical: z forward,
x right, y down) is fixed to the body frame. A camera on the rollator looking back at the user has
yaw = pi; positive pitch tilts the optical axis down (towards the floor), negative up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# R_BODY_OPTICAL (columns: the optical frame's x (right), y (down), z (forward) in the camera body frame) and
# rotation_rpy (R = Rz(yaw) @ Ry(pitch) @ Rx(roll)) are the project's one definition, shared with the /tf_static
# checks and the simulator.
from gaitstab_ros.extrinsics import R_BODY_OPTICAL, rotation_rpy


@dataclass(frozen=True)
class CameraExtrinsics:
    """Pose of the camera in base_link: ``position`` [m] of the optical centre and ``rpy`` [rad] of the
    camera body frame (see module docstring)."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.9)
    rpy: tuple[float, float, float] = (0.0, 0.0, float(np.pi))
    _r: np.ndarray = field(init=False, repr=False, compare=False)
    _t: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.position) != 3 or len(self.rpy) != 3:
            raise ValueError("camera extrinsics: position and rpy need 3 values each")
        object.__setattr__(self, "_r", rotation_rpy(*self.rpy) @ R_BODY_OPTICAL)
        object.__setattr__(self, "_t", np.asarray(self.position, dtype=float))

    @property
    def rotation(self) -> np.ndarray:
        """R_base_optical (3, 3): optical-frame vectors to base_link."""
        return self._r.copy()

    @property
    def translation(self) -> np.ndarray:
        return self._t.copy()

    def optical_to_base(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) or (3,) points in the optical frame [m] to base_link [m] (NaN rows stay NaN)."""
        p = np.asarray(points, dtype=float)
        return p @ self._r.T + self._t

    def base_to_optical(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`optical_to_base`."""
        p = np.asarray(points, dtype=float)
        return (p - self._t) @ self._r
