"""A minimal synthetic RGB-D view of a user behind the rollator, for tests and benchmarks.

The torso is a box whose front face (towards the camera) is ``depth_offset`` in front of the CoM, so the
CoM pipeline with :func:`body_model` recovers the CoM exactly from noise-free data. The
depth image shows the box's front face in front of a flat background; keypoints are points on that face
(shoulders, neck, hips) plus head and arms, projected into the colour image. This is not the project's
simulator (``gaitstab_ros.sim``); it only makes well-understood inputs for unit tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.com.body_model import EllipsoidBodyModel
from gaitstab_ros.com.depth import project
from gaitstab_ros.com.keypoints import KEYPOINT_NAMES
from gaitstab_ros.com.transforms import CameraExtrinsics
from gaitstab_ros.com.types import CameraIntrinsics, DepthFrame, KeypointFrame

# Body points relative to the CoM's floor projection: (lateral to the user's left, height) [m]; all on
# the torso's front face except the nose, elbows and wrists (which are put a little closer to the camera).
_POINTS = {
    "nose": (0.0, 1.55), "neck": (0.0, 1.40), "left_shoulder": (0.18, 1.38), "right_shoulder": (-0.18, 1.38),
    "left_elbow": (0.24, 1.12), "right_elbow": (-0.24, 1.12), "left_wrist": (0.22, 0.95),
    "right_wrist": (-0.22, 0.95), "left_hip": (0.12, 0.92), "right_hip": (-0.12, 0.92),
}
_TORSO_FACE = (-0.22, 0.22, 0.85, 1.45)  # lateral min/max, height min/max of the front face [m]


def body_model(depth_offset: float = 0.10) -> EllipsoidBodyModel:
    """The body model that fits this scene exactly (every torso keypoint on the front face)."""
    return EllipsoidBodyModel(com_depth_offset_upper=depth_offset, com_depth_offset_hips=depth_offset,
                              shoulder_half_width=0.18, hip_half_width=0.12)


@dataclass(frozen=True)
class SyntheticCamera:
    """Camera used by the synthetic scene: a 640x480 colour image and a registered depth image of
    ``depth_width`` x ``depth_height``; 58 deg horizontal field of view."""

    extrinsics: CameraExtrinsics = CameraExtrinsics((0.0, 0.0, 0.95), (0.0, -0.45, np.pi))
    color_width: int = 640
    color_height: int = 480
    depth_width: int = 320
    depth_height: int = 240

    def intrinsics(self, width: int, height: int) -> CameraIntrinsics:
        f = 0.5 * width / np.tan(np.radians(58.0) / 2.0)
        return CameraIntrinsics(f, f, width / 2.0 - 0.5, height / 2.0 - 0.5, width, height, "camera_optical")

    @property
    def depth_intrinsics(self) -> CameraIntrinsics:
        return self.intrinsics(self.depth_width, self.depth_height)

    @property
    def color_intrinsics(self) -> CameraIntrinsics:
        return self.intrinsics(self.color_width, self.color_height)


def body_points(com_xy, depth_offset: float = 0.10) -> dict[str, np.ndarray]:
    """3D keypoint positions in base_link [m] for a user whose CoM projection is ``com_xy`` (facing +x)."""
    cx, cy = float(com_xy[0]), float(com_xy[1])
    out = {}
    for name, (lat, h) in _POINTS.items():
        fwd = depth_offset + (0.05 if name in ("nose", "left_elbow", "right_elbow", "left_wrist", "right_wrist") else 0.0)
        out[name] = np.array([cx + fwd, cy + lat, h])
    return out


def render_depth(com_xy, cam: SyntheticCamera = SyntheticCamera(), depth_offset: float = 0.10,
                 background: float = 3.5) -> np.ndarray:
    """Depth image [m] (H, W) float32: the torso's front face (a plane x = com_x + depth_offset) over a
    background at ``background`` m."""
    K = cam.depth_intrinsics
    cols, rows = np.meshgrid(np.arange(K.width) + 0.5, np.arange(K.height) + 0.5)
    rays_opt = np.stack([(cols - 0.5 - K.cx) / K.fx, (rows - 0.5 - K.cy) / K.fy, np.ones_like(cols)], axis=-1)
    R, t = cam.extrinsics.rotation, cam.extrinsics.translation
    rays = rays_opt @ R.T  # base_link direction per unit optical depth
    x_face = float(com_xy[0]) + depth_offset
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (x_face - t[0]) / rays[..., 0]  # optical depth at which the ray meets the plane
    hit = t + rays * s[..., None]
    lat = hit[..., 1] - float(com_xy[1])
    on_face = (s > 0) & (lat >= _TORSO_FACE[0]) & (lat <= _TORSO_FACE[1]) & \
              (hit[..., 2] >= _TORSO_FACE[2]) & (hit[..., 2] <= _TORSO_FACE[3])
    depth = np.where(on_face, s, background).astype(np.float32)
    return depth


def keypoint_frame(stamp_ns: int, com_xy, cam: SyntheticCamera = SyntheticCamera(), depth_offset: float = 0.10,
                   pixel_sigma: float = 0.0, rng: np.random.Generator | None = None) -> KeypointFrame:
    """Keypoints of the user at ``com_xy`` in the colour image, with Gaussian pixel noise ``pixel_sigma``."""
    pts = body_points(com_xy, depth_offset)
    P = np.array([pts[n] for n in KEYPOINT_NAMES])
    uv = project(cam.extrinsics.base_to_optical(P), cam.color_intrinsics)
    if pixel_sigma > 0:
        if rng is None:
            raise ValueError("pixel noise needs a numpy Generator")
        uv = uv + rng.normal(0.0, pixel_sigma, uv.shape)
    conf = np.full(len(KEYPOINT_NAMES), 0.9)
    return KeypointFrame(stamp_ns, cam.color_width, cam.color_height, KEYPOINT_NAMES, uv, conf, "camera_optical")


def depth_frame(stamp_ns: int, com_xy, cam: SyntheticCamera = SyntheticCamera(), depth_offset: float = 0.10) -> DepthFrame:
    return DepthFrame(stamp_ns, render_depth(com_xy, cam, depth_offset), "camera_optical")


def to_uint16_mm(depth_m: np.ndarray) -> np.ndarray:
    """Metres (NaN = none) to a 16UC1 millimetre image (0 = none), as a driver publishes it."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=float), nan=0.0) * 1000.0
    return np.clip(np.round(d), 0, 65535).astype(np.uint16)
