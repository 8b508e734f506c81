"""Why a simulated camera frame has no torso detection: the cause of every gap, per ground-truth label.

For each camera frame of a session the torso keypoints (neck, shoulders, hips) are checked as the CoM
estimator needs them (``config/com_estimator.yaml``: at least ``min_torso_points`` detected keypoints with a
depth inside the camera's range). A frame without that is a gap, attributed to the first cause that holds:

* ``fall``: during a fall onto the rollator (``EVENT_FALL``) the trunk folds over the handles;
* ``too_close``: fewer than ``min_torso_points`` torso keypoints are farther than the depth range's minimum;
* ``out_of_view``: fewer than ``min_torso_points`` torso keypoints project into the image;
* ``dropout``: the detector lost the person (its drop-out bursts, ``DetectionNoise.dropout``);
* ``missed``: the keypoints were in view and range but too many were not reported (``DetectionNoise.miss``).

Occlusion of the torso by the arms is not modelled by the simulated detector (it is a source of real gaps
this report cannot show). The walk, the camera stamps and the geometric causes are exactly those of the
session with the same seed; the detector's drop-outs and misses are drawn by the same model but not by the
same draws (the session interleaves them with the depth noise), so they match it in distribution only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.sim import body as bodymod
from gaitstab_ros.sim.gait_walker import EVENT_FALL, simulate_walk
from gaitstab_ros.sim.profiles import Subject
from gaitstab_ros.sim.rgbd import KeypointDetector, project
from gaitstab_ros.sim.session import SensorSetup, _camera_frame, ground_truth, scan_times
from gaitstab_ros.types import StabilityLabel

TORSO = ("neck", "left_shoulder", "right_shoulder", "left_hip", "right_hip")
CAUSES = ("fall", "too_close", "out_of_view", "dropout", "missed")


@dataclass
class CameraGaps:
    """Per camera frame: the ground-truth label at the nearest scan (StabilityLabel values) and the gap's
    cause (index into ``CAUSES``; -1 where the torso was detected)."""

    label: np.ndarray
    cause: np.ndarray

    def table(self) -> dict:
        """{"safe"/"fall_risk": {"frames", "gap_share", <cause>: share of the frames}}."""
        out = {}
        for name, lab in (("safe", StabilityLabel.SAFE), ("fall_risk", StabilityLabel.FALL_RISK)):
            sel = self.label == lab
            n = int(sel.sum())
            row = {"frames": n, "gap_share": float(np.mean(self.cause[sel] >= 0)) if n else float("nan")}
            for i, c in enumerate(CAUSES):
                row[c] = float(np.mean(self.cause[sel] == i)) if n else float("nan")
            out[name] = row
        return out

    def __add__(self, other: "CameraGaps") -> "CameraGaps":
        return CameraGaps(np.concatenate([self.label, other.label]), np.concatenate([self.cause, other.cause]))


def session_camera_gaps(subject: Subject, duration: float, seed: int, setup: SensorSetup = SensorSetup(),
                        min_torso_points: int = 2) -> CameraGaps:
    """The camera gaps of the session ``simulate_session(subject, duration, seed, setup=setup)`` would write."""
    ss = np.random.SeedSequence(seed)
    rng_walk, _rng_room, rng_lrf, rng_cam = (np.random.default_rng(s) for s in ss.spawn(4))
    traj = simulate_walk(subject, duration, rng_walk, laser_x=setup.rollator.laser.x)
    t_scan = scan_times(duration, setup.lrf, rng_lrf)
    gt = ground_truth(traj, t_scan, setup)
    cc = setup.camera
    n = int(math.floor(duration * cc.rate))
    # the camera stamps exactly as simulate_session draws them
    cam_t = rng_cam.uniform(0, 1 / cc.rate) + np.arange(n) / cc.rate + rng_cam.normal(0, cc.stamp_jitter, n)
    cam_t = cam_t[(rng_cam.random(n) >= cc.frame_drop) & (cam_t >= 0) & (cam_t < duration)]
    cam_t = np.maximum.accumulate(cam_t) + np.arange(len(cam_t)) * 1e-9
    kp = bodymod.upper_body_at(traj, cam_t, setup.rollator)
    rol = np.column_stack([traj.rollator_at(cam_t), np.zeros(len(cam_t))])
    names = bodymod.KEYPOINT_NAMES
    pts_cam = _camera_frame(np.stack([kp[nm] - rol for nm in names], axis=1), setup.rollator.camera)
    detector = KeypointDetector(names, subject.detection, cc, rng_cam)
    _uvc, found = detector.detect_frames(pts_cam) if len(cam_t) else (np.zeros((0, len(names), 3)), np.zeros(0, bool))
    torso = [names.index(nm) for nm in TORSO]
    uv, z = project(pts_cam[:, torso].reshape(-1, 3), cc)
    uv, z = uv.reshape(len(cam_t), len(torso), 2), z.reshape(len(cam_t), len(torso))
    in_image = (z > 0) & (uv[..., 0] >= 0) & (uv[..., 0] < cc.width) & (uv[..., 1] >= 0) & (uv[..., 1] < cc.height)
    in_range = (z >= cc.range_min) & (z <= cc.range_max)
    detected = _uvc[:, torso, 2] > 0
    usable = (detected & in_range).sum(axis=1) >= min_torso_points
    i_scan = np.clip(np.searchsorted(gt.t, cam_t), 0, len(gt.t) - 1)
    label = gt.label[i_scan]
    fall = (traj.events_at(cam_t) & EVENT_FALL) > 0
    cause = np.full(len(cam_t), -1)
    conditions = (fall, (z >= cc.range_min).sum(axis=1) < min_torso_points, in_image.sum(axis=1) < min_torso_points,
                  ~found, np.ones(len(cam_t), bool))
    for i in range(len(CAUSES) - 1, -1, -1):  # the first cause that holds wins
        cause = np.where(~usable & conditions[i], i, cause)
    return CameraGaps(label, cause)
