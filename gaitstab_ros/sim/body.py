"""Body points of a walk at sensor stamps: legs, the shanks at scan height, trunk, arms and head keypoints.

Everything is vectorised over an array of times and returned in the ``odom`` frame (metres). The legs are
the walk's kinematic chain (``gait_walker``: real joint-angle gait cycles), so the shank at the LRF height is
*not* above the foot: it leans with the tibia, as on a real leg.
"""

from __future__ import annotations

from typing import TYPE_CHECKING


import numpy as np

from gaitstab_ros.sim.scene import Rollator
if TYPE_CHECKING:
    from gaitstab_ros.sim.gait_walker import KinematicWalk as WalkTrajectory

LEFT, RIGHT = 0, 1

KEYPOINT_NAMES = ("nose", "neck", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
                  "left_wrist", "right_wrist", "left_hip", "right_hip")
TORSO_KEYPOINTS = ("left_shoulder", "right_shoulder", "left_hip", "right_hip")


def two_link_knee(hip: np.ndarray, ankle: np.ndarray, l_thigh: float, l_shank: float,
                  bend: np.ndarray) -> np.ndarray:
    """Knee positions (M, 3) between hip and ankle (M, 3), bending towards the unit vectors ``bend`` (M, 3)."""
    d_vec = hip - ankle
    d = np.linalg.norm(d_vec, axis=1)
    d = np.clip(d, 1e-6, l_thigh + l_shank - 1e-6)
    u = d_vec / np.linalg.norm(d_vec, axis=1, keepdims=True)
    n = bend - np.sum(bend * u, axis=1, keepdims=True) * u
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
    cos_a = np.clip((l_shank ** 2 + d ** 2 - l_thigh ** 2) / (2 * l_shank * d), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a ** 2)
    return ankle + l_shank * (cos_a[:, None] * u + sin_a[:, None] * n)


def com_height_at(traj: WalkTrajectory, t) -> np.ndarray:
    """Vertical CoM [m] of the segmental body model at ``t``."""
    return traj.com3_at(t)[:, 2]


def pelvis_at(traj: WalkTrajectory, t) -> np.ndarray:
    """Pelvis centre (M, 3): the midpoint of the hip joint centres."""
    return traj.point_at("pelvis", t)


def legs_at(traj: WalkTrajectory, t) -> dict[str, dict[str, np.ndarray]]:
    """Per leg (``left``/``right``): ``hip``, ``knee``, ``ankle``, ``heel``, ``toe`` (M, 3), the foot ``centre``
    (M, 2), ``heading`` (M,) and sole ``lift`` (M,), interpolated from the walk's kinematic chain."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = {}
    for side, name in ((LEFT, "left"), (RIGHT, "right")):
        centre, heading, lift = traj.foot_at(side, t)
        leg = {k: traj.point_at(f"{k}_{name}", t) for k in ("hip", "knee", "ankle", "heel", "toe")}
        leg.update(centre=centre, heading=heading, lift=lift)
        out[name] = leg
    return out


def shank_at_height(leg: dict[str, np.ndarray], height: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the knee–ankle line crosses z = ``height``: point (M, 2) and its horizontal tilt (M, 2) per metre up.

    Above the knee or below the ankle the nearest joint is used (the scan then grazes the thigh or shoe).
    """
    a, k = leg["ankle"], leg["knee"]
    dz = k[:, 2] - a[:, 2]
    s = np.clip((height - a[:, 2]) / np.where(np.abs(dz) > 1e-6, dz, 1e-6), 0.0, 1.0)
    point = a[:, :2] + s[:, None] * (k[:, :2] - a[:, :2])
    tilt = (k[:, :2] - a[:, :2]) / np.maximum(dz, 1e-3)[:, None]
    return point, tilt


def upper_body_at(traj: WalkTrajectory, t, rollator: Rollator) -> dict[str, np.ndarray]:
    """3D keypoints (M, 3) in odom for ``KEYPOINT_NAMES``, plus ``trunk_pitch`` (M,) [rad] and ``torso_center``.

    Neck, nose, shoulders and hips come from the walk's trunk and pelvis; wrists sit on the handle grips
    while the hands are on (within the arms' reach), and hang beside the hips otherwise; elbows by inverse
    kinematics.
    """
    body = traj.subject.body
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = len(t)
    lat = np.array([0.0, 1.0, 0.0])
    kp = {"neck": traj.point_at("neck", t), "nose": traj.point_at("nose", t)}
    hips = {s: traj.point_at(f"hip_{s}", t) for s in ("left", "right")}
    rx = traj.rollator_at(t)
    on = traj.hands_on_at(t).astype(float)[:, None]
    reach = body.upper_arm_length + body.forearm_length
    for name, sign in (("left", 1.0), ("right", -1.0)):
        sh = traj.point_at(f"shoulder_{name}", t)
        kp[f"{name}_shoulder"] = sh
        # the hip keypoint of a pose detector sits a little outside the hip joint centre
        kp[f"{name}_hip"] = hips[name] + sign * 0.02 * lat
        hx, hy, hz = rollator.handles
        grip = np.column_stack([rx[:, 0] + hx, rx[:, 1] + sign * hy, np.full(m, hz)])
        hang = sh + np.array([0.12, sign * 0.05, -reach * 0.92])
        wrist = on * grip + (1 - on) * hang
        d = wrist - sh
        dn = np.linalg.norm(d, axis=1, keepdims=True)
        wrist = sh + d * np.minimum(1.0, 0.98 * reach / np.maximum(dn, 1e-6))  # arms cannot stretch
        bend = np.tile(np.array([-0.6, sign * 0.5, -0.2]), (m, 1))
        elbow = two_link_knee(sh, wrist, body.upper_arm_length, body.forearm_length, bend)
        kp[f"{name}_wrist"] = wrist
        kp[f"{name}_elbow"] = elbow
    kp["trunk_pitch"] = traj.trunk_pitch_at(t)
    kp["torso_center"] = np.mean([kp[n] for n in TORSO_KEYPOINTS], axis=0)
    return kp
