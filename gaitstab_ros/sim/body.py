"""Body kinematics from a walk: ankles, knees and the shanks at scan height; trunk, arms and head keypoints.

Everything is vectorised over an array of times and returned in the ``odom`` frame (metres). The legs
follow the feet of ``WalkTrajectory``; the knee comes from two-segment inverse kinematics between hip
and ankle (bending forward), so the shank at the LRF height is *not* above the foot: it leans with the
tibia, as on a real leg.
"""

from __future__ import annotations


import numpy as np

from gaitstab_ros.sim.scene import Rollator
from gaitstab_ros.sim.walker import LEFT, RIGHT, WalkTrajectory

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
    """Vertical CoM [m]: highest at mid single support, lowest in double support (about 2 cm bob)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    ts = np.array([s.t for s in traj.strikes])
    ds = np.array([s.ds for s in traj.strikes])
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2)
    t_ss0 = ts[i] + ds[i]
    u = np.clip((t - t_ss0) / np.maximum(ts[i + 1] - t_ss0, 1e-3), 0.0, 1.0)
    bob = 0.012 * traj.subject.body.height * traj.subject.profile.step_length
    return traj.subject.body.com_height - 0.02 + bob * np.sin(np.pi * u)


def pelvis_at(traj: WalkTrajectory, t) -> np.ndarray:
    """Pelvis centre (M, 3): under the CoM, behind it by the part of the lean that the trunk carries."""
    com = traj.com_at(t)
    lean = traj.lean_at(t)
    body = traj.subject.body
    # hips a little lower than standing (older adults walk with slightly bent knees), bobbing with the CoM
    z = 0.91 * body.leg_length + (com_height_at(traj, t) - (body.com_height - 0.02))
    return np.column_stack([com[:, 0] - 0.7 * lean, com[:, 1], z])


def legs_at(traj: WalkTrajectory, t) -> dict[str, dict[str, np.ndarray]]:
    """Per leg (``left``/``right``): ``hip``, ``knee``, ``ankle`` (M, 3) and the foot ``centre`` (M, 2), ``heading``."""
    body = traj.subject.body
    t = np.atleast_1d(np.asarray(t, dtype=float))
    pelvis = pelvis_at(traj, t)
    out = {}
    for side, name, sign in ((LEFT, "left", 1.0), (RIGHT, "right", -1.0)):
        centre, heading, lift, _stance = traj.foot_at(side, t)
        rise = traj.heel_rise_at(side, t)
        fwd = np.column_stack([np.cos(heading), np.sin(heading)])
        ankle_xy = centre - 0.25 * body.foot_length * fwd + (rise * 0.3)[:, None] * fwd
        ankle = np.column_stack([ankle_xy, body.ankle_height + lift + rise])
        hip = pelvis + np.array([0.0, sign * body.hip_width / 2, 0.0])
        bend = np.column_stack([fwd, np.zeros(len(t))])
        knee = two_link_knee(hip, ankle, body.thigh_length, body.shank_length, bend)
        out[name] = {"hip": hip, "knee": knee, "ankle": ankle, "centre": centre, "heading": heading, "lift": lift}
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

    The trunk leans forward more when the user carries a lean on the handles; wrists sit on the handle
    grips while the hands are on, and hang beside the hips otherwise.
    """
    body = traj.subject.body
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = len(t)
    pelvis = pelvis_at(traj, t)
    trunk = body.neck_height - body.leg_length
    lean = traj.lean_at(t)
    pitch = 0.12 + np.arcsin(np.clip(1.6 * lean / trunk, -0.9, 0.9))  # older adults stoop a little
    up = np.column_stack([np.sin(pitch), np.zeros(m), np.cos(pitch)])
    lat = np.array([0.0, 1.0, 0.0])
    neck = pelvis + trunk * up
    kp = {"neck": neck}
    kp["nose"] = neck + (body.nose_height - body.neck_height) * up + np.array([0.09, 0.0, 0.0]) * body.height / 1.65
    for name, sign in (("left", 1.0), ("right", -1.0)):
        sh = neck - 0.035 * up + sign * (body.shoulder_width / 2) * lat
        kp[f"{name}_shoulder"] = sh
        kp[f"{name}_hip"] = pelvis + sign * (body.hip_width / 2 + 0.02) * lat
        # wrist: on the grip (rollator frame) or hanging
        rx = traj.rollator_at(t)
        hx, hy, hz = rollator.handles
        grip = np.column_stack([rx[:, 0] + hx, rx[:, 1] + sign * hy, np.full(m, hz)])
        hang = sh + np.array([0.12, sign * 0.05, -(body.upper_arm_length + body.forearm_length) * 0.92])
        on = traj.hands_on_at(t).astype(float)[:, None]
        wrist = on * grip + (1 - on) * hang
        reach = body.upper_arm_length + body.forearm_length
        d = wrist - sh
        dn = np.linalg.norm(d, axis=1, keepdims=True)
        wrist = sh + d * np.minimum(1.0, 0.98 * reach / np.maximum(dn, 1e-6))  # arms cannot stretch
        bend = np.tile(np.array([-0.6, sign * 0.5, -0.2]), (m, 1))
        elbow = two_link_knee(sh, wrist, body.upper_arm_length, body.forearm_length, bend)
        kp[f"{name}_wrist"] = wrist
        kp[f"{name}_elbow"] = elbow
    kp["trunk_pitch"] = pitch
    kp["torso_center"] = np.mean([kp[n] for n in TORSO_KEYPOINTS], axis=0)
    return kp
