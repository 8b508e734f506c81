"""One simulated session: walk, sensors and ground truth of one subject, written as one mcap bag.

Topics (all stamps on the simulated clock ``epoch + t``; bag timestamps equal header stamps):

=================================  ==================================  =============================================
topic                              type                                content
=================================  ==================================  =============================================
/scan                              sensor_msgs/msg/LaserScan           LRF, frame ``laser`` (35.7 Hz)
/camera/depth/image_raw            sensor_msgs/msg/Image               16UC1 mm, frame ``camera_depth_optical_frame``
/camera/depth/camera_info          sensor_msgs/msg/CameraInfo          intrinsics of the reduced depth image
/camera/color/camera_info          sensor_msgs/msg/CameraInfo          640 x 480 colour intrinsics (about 1 Hz)
/body_keypoints                    gaitstab_msgs/msg/BodyKeypoints     detector output, frame ``camera_color_optical_frame``
/ground_truth/gait_state           gaitstab_msgs/msg/GaitState         true shanks at scan height + true phase
/ground_truth/com                  gaitstab_msgs/msg/CenterOfMass      true CoM projection (x, y), speed
/ground_truth/margin               geometry_msgs/msg/PointStamped      x: CoM-BoS signed distance [m], y: label
                                                                       (0 Safe, 1 Fall Risk), z: XCoM-BoS distance [m]
/ground_truth/feet                 geometry_msgs/msg/PoseArray         [left, right] foot centres (z: sole lift), heading
/ground_truth/torso_center         geometry_msgs/msg/PointStamped      3D mean of the shoulder and hip keypoints
/ground_truth/rollator_pose        geometry_msgs/msg/PoseStamped       base_link in ``odom`` (every 4th scan stamp)
/ground_truth/people               geometry_msgs/msg/PoseArray         scene ``busy`` only: other people's legs,
                                                                       person k = poses 2k (left), 2k+1; NaN: absent
/ground_truth/furniture            geometry_msgs/msg/PoseArray         scene ``busy`` only: chair and table legs
=================================  ==================================  =============================================

The scene option ``busy`` (``SensorSetup.scene``, ``gaitstab simulate --scene busy``) adds passers-by, people
crossing behind the user, a companion beside the user and chairs and tables (``gaitstab_ros.sim.distractors``);
who is who is in the manifest (``distractors``) and in the two topics above, in base_link like the user's legs.

Every ``/ground_truth/*`` message except ``torso_center`` carries the stamp of the scan it belongs to (pair them
with ``/scan`` by stamp); ``torso_center`` carries the camera frame's stamp. Ground truth is in ``base_link``
(``rollator_pose`` in ``odom``). The sensors' poses in base_link are in the manifest (``sensors.rollator``) and
docs/simulator.md; they are not published as TF (tf2_msgs is not part of the project's rclpy install).
"""

from __future__ import annotations

import itertools
import math
import operator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from gaitstab_ros.bag import BagWriter
from gaitstab_ros.sim import body as bodymod
from gaitstab_ros.sim import cdr
from gaitstab_ros.sim.distractors import Distractors, make_distractors
from gaitstab_ros.sim.lrf import LrfConfig, LrfScene, cast, measure
from gaitstab_ros.sim.profiles import Subject
from gaitstab_ros.sim.rgbd import CameraConfig, DepthRenderer, KeypointDetector, depth_measure, quadric, segment_frame
from gaitstab_ros.sim.scene import Pose, Rollator, Room, make_room, optical_rotation
from gaitstab_ros.sim.gait_walker import EVENT_FALL, EVENT_NAMES, simulate_walk
from gaitstab_ros.sim.gait_walker import KinematicWalk as WalkTrajectory
from gaitstab_ros.gait.margins import (LabelThresholds, convex_hull, episodes, extrapolated_com, is_double_support,
                                            label_frames, pad_polygons, signed_distance_batch)
from gaitstab_ros.types import GaitPhase, StabilityLabel

EPOCH = 1_700_000_000  # [s] simulated clock at t = 0

TOPIC_SCAN = "/scan"
TOPIC_DEPTH = "/camera/depth/image_raw"
TOPIC_DEPTH_INFO = "/camera/depth/camera_info"
TOPIC_COLOR_INFO = "/camera/color/camera_info"
TOPIC_KEYPOINTS = "/body_keypoints"
GT_GAIT = "/ground_truth/gait_state"
GT_COM = "/ground_truth/com"
GT_MARGIN = "/ground_truth/margin"
GT_FEET = "/ground_truth/feet"
GT_TORSO = "/ground_truth/torso_center"
GT_ROLLATOR = "/ground_truth/rollator_pose"
GT_PEOPLE = "/ground_truth/people"
GT_FURNITURE = "/ground_truth/furniture"
SCENES = ("plain", "busy")

FRAME_BASE, FRAME_ODOM, FRAME_LASER = "base_link", "odom", "laser"
ODOM_DECIMATION = 4          # the rollator pose on every 4th scan stamp (about 9 Hz)
COLOR_INFO_DECIMATION = 30   # /camera/color/camera_info about once a second
FRAME_COLOR, FRAME_DEPTH = "camera_color_optical_frame", "camera_depth_optical_frame"


@dataclass(frozen=True)
class SensorSetup:
    """Everything about the sensors and labels that is not the subject (defaults: the documented setup)."""

    rollator: Rollator = field(default_factory=Rollator)
    lrf: LrfConfig = field(default_factory=LrfConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    thresholds: LabelThresholds = field(default_factory=LabelThresholds)
    epoch: int = EPOCH
    camera_enabled: bool = True
    scene: str = "plain"  # or "busy": passers-by, a companion and furniture (gaitstab_ros.sim.distractors)

    def __post_init__(self) -> None:
        if self.scene not in SCENES:
            raise ValueError(f"unknown scene {self.scene!r}: one of {', '.join(SCENES)}")

    def as_dict(self) -> dict:
        d = {"rollator": self.rollator.as_dict(), "lrf": self.lrf.as_dict(), "camera": self.camera.as_dict(),
             "thresholds": self.thresholds.as_dict(), "epoch": self.epoch, "camera_enabled": self.camera_enabled}
        if self.scene != "plain":  # only then: the plain scene's fingerprints (dataset caches) stay as they were
            d["scene"] = self.scene
        return d


@dataclass
class GroundTruth:
    """Per-scan ground truth (arrays over scans), in base_link unless named otherwise."""

    t: np.ndarray               # (S,) [s] since the epoch
    phase: np.ndarray           # (S,) GaitPhase values
    shank: np.ndarray           # (S, 2, 2) left/right shank at scan height [m]
    shank_vel: np.ndarray       # (S, 2, 2) [m/s] relative to base_link
    shank_tilt: np.ndarray      # (S, 2, 2) horizontal shift of the shank per metre up
    feet: np.ndarray            # (S, 2, 2) foot centres [m]
    feet_heading: np.ndarray    # (S, 2) [rad]
    feet_lift: np.ndarray       # (S, 2) [m]
    com: np.ndarray             # (S, 2)
    com_vel: np.ndarray         # (S, 2) relative to base_link [m/s]
    com_speed: np.ndarray       # (S,) over the floor [m/s]
    xcom: np.ndarray            # (S, 2) Hof's XCoM (from the velocity over the floor)
    margin: np.ndarray          # (S,) signed CoM–BoS distance [m]
    xcom_margin: np.ndarray     # (S,)
    label: np.ndarray           # (S,) StabilityLabel values
    rollator: np.ndarray        # (S, 2) base_link origin in odom
    rollator_speed: np.ndarray  # (S,)
    events: np.ndarray          # (S,) EVENT_* bit masks
    bos: list = field(default_factory=list)  # per scan (K, 2) polygon


@dataclass
class SessionSummary:
    """What the manifest says about one session."""

    subject: dict
    seed: int
    duration: float
    lrf_frames: int
    camera_frames: int
    label_counts: dict
    phase_counts: dict
    fall_risk_episodes: int
    events: dict
    bag: str | None = None
    event_intervals: list = field(default_factory=list)  # [{"event", "start", "stop"}] [s since the epoch], scan stamps
    topics: dict = field(default_factory=dict)
    distractors: dict | None = None  # scene "busy": who else is there (sim.distractors.Distractors.as_dict)

    @property
    def safe_share(self) -> float:
        n = sum(self.label_counts.values())
        return self.label_counts["safe"] / n if n else float("nan")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["safe_share"] = self.safe_share
        if d["distractors"] is None:
            del d["distractors"]
        return d


# ----------------------------------------------------------------------------------------------------------
# Ground truth at the scan stamps
# ----------------------------------------------------------------------------------------------------------
def event_intervals(t: np.ndarray, events: np.ndarray, epoch: int) -> list[dict]:
    """The ground truth's events as intervals of scan stamps: [{"event": name, "start", "stop"}] [s on the
    simulated clock], ``stop`` the stamp of the last scan inside (a fall is Fall Risk from start to stop)."""
    out = []
    for bit, name in EVENT_NAMES.items():
        on = ((events & bit) > 0).astype(np.int8)
        d = np.diff(np.concatenate([[0], on, [0]]))
        for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)):
            out.append({"event": name, "start": round(epoch + float(t[a]), 6), "stop": round(epoch + float(t[b - 1]), 6)})
    return sorted(out, key=lambda e: e["start"])


def scan_times(duration: float, lrf: LrfConfig, rng: np.random.Generator) -> np.ndarray:
    """Scan stamps [s]: the nominal period with a little jitter, strictly increasing, within [0, duration)."""
    n = int(math.floor(duration * lrf.rate))
    t = np.arange(n) / lrf.rate + rng.normal(0.0, lrf.stamp_jitter, size=n)
    t[0] = max(t[0], 0.0)
    return np.maximum.accumulate(np.maximum(t, 0.0)) + np.arange(n) * 1e-9


def ground_truth(traj: WalkTrajectory, t: np.ndarray, setup: SensorSetup) -> GroundTruth:
    """Legs, feet, CoM, phase, BoS margins and labels at times ``t`` (base_link)."""
    body = traj.subject.body
    h = setup.rollator.laser.z
    phase = traj.phase_at(t)
    rol = traj.rollator_at(t)
    rol_v = traj.rollator_vel_at(t)

    def shanks(tt):
        legs = bodymod.legs_at(traj, tt)
        out = [bodymod.shank_at_height(legs[n], h) for n in ("left", "right")]
        return legs, out

    legs, sh = shanks(t)
    dt = 0.005
    _, sh_a = shanks(t - dt)
    _, sh_b = shanks(t + dt)
    shank = np.stack([s[0] for s in sh], axis=1) - rol[:, None, :]
    tilt = np.stack([s[1] for s in sh], axis=1)
    rel_move = (np.stack([s[0] for s in sh_b], 1) - traj.rollator_at(t + dt)[:, None, :]
                - (np.stack([s[0] for s in sh_a], 1) - traj.rollator_at(t - dt)[:, None, :]))
    shank_vel = rel_move / (2 * dt)
    feet = np.stack([legs["left"]["centre"], legs["right"]["centre"]], axis=1) - rol[:, None, :]
    heading = np.stack([legs["left"]["heading"], legs["right"]["heading"]], axis=1)
    lift = np.stack([legs["left"]["lift"], legs["right"]["lift"]], axis=1)
    com_w = traj.com_at(t)
    vel_w = traj.com_vel_at(t)
    com = com_w - rol
    com_vel = vel_w - np.column_stack([rol_v, np.zeros_like(rol_v)])
    xcom = extrapolated_com(com, vel_w, traj.com_height)
    bos_list = bases_of_support(phase, feet, heading, body.foot_length, body.foot_width)
    polys = pad_polygons(bos_list)
    margin = signed_distance_batch(com, polys)
    xmargin = signed_distance_batch(xcom, polys)
    label = label_frames(margin, phase, setup.thresholds, xcom_margin=xmargin)
    events = traj.events_at(t)
    label[(events & EVENT_FALL) > 0] = StabilityLabel.FALL_RISK  # a fall is Fall Risk to its end
    return GroundTruth(t, phase, shank, shank_vel, tilt, feet, heading, lift, com, com_vel,
                       np.hypot(vel_w[:, 0], vel_w[:, 1]), xcom, margin, xmargin, label, rol, rol_v,
                       events, bos_list)


def bases_of_support(phase: np.ndarray, feet: np.ndarray, heading: np.ndarray, foot_length: float,
                     foot_width: float) -> list[np.ndarray]:
    """``margins.base_of_support`` of every frame (phase (S,), feet (S, 2, 2), heading (S, 2)), vectorised.

    The same arithmetic in the same order, so the same vertices: each foot's rectangle as
    ``margins.foot_polygon`` builds it; in double support Andrew's monotone chain over both rectangles'
    corners sorted by x, then y, as ``margins.convex_hull`` runs it (run on all double-support frames at
    once, the stacks as arrays). A frame whose corners are not all distinct goes through ``convex_hull``.
    """
    c, s = np.cos(heading), np.sin(heading)                                 # (S, 2): left, right
    fwd = np.stack([c, s], axis=-1) * (foot_length / 2.0)
    left = np.stack([-s, c], axis=-1) * (foot_width / 2.0)
    feet = np.asarray(feet, dtype=float)
    rect = np.stack([feet - fwd - left, feet + fwd - left, feet + fwd + left, feet - fwd + left], axis=2)  # (S, 2, 4, 2)
    ds = is_double_support(phase)
    out = list(np.where((phase == GaitPhase.LEFT_STANCE_RIGHT_SWING)[:, None, None], rect[:, 0], rect[:, 1]))
    frames = np.flatnonzero(ds)
    if len(frames):
        corners = rect[frames].reshape(len(frames), 8, 2)
        order = np.lexsort((corners[..., 1], corners[..., 0]), axis=-1)
        pts = np.take_along_axis(corners, order[..., None], axis=1)
        distinct = ~np.any(np.all(pts[:, 1:] == pts[:, :-1], axis=-1), axis=-1)
        lower, n_lower = _monotone_chain(pts[distinct])
        upper, n_upper = _monotone_chain(pts[distinct, ::-1])
        for i, nl, nu, lo, up in zip(frames[distinct], n_lower, n_upper, lower, upper):
            out[i] = np.concatenate([lo[:nl - 1], up[:nu - 1]])
        for i, pts_i in zip(frames[~distinct], corners[~distinct]):
            out[i] = convex_hull(pts_i)
    return out


def _monotone_chain(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One chain of Andrew's algorithm over sorted points (F, K, 2): the stacks (F, K, 2) and their sizes (F,).

    A point is pushed after popping while the last two stacked points and it do not turn left (cross <= 0).
    """
    f, k = pts.shape[:2]
    stack = np.zeros_like(pts)
    size = np.zeros(f, dtype=np.intp)
    row = np.arange(f)
    for j in range(k):
        p = pts[:, j]
        while True:
            o, a = stack[row, np.maximum(size - 2, 0)], stack[row, np.maximum(size - 1, 0)]
            cross = (a[:, 0] - o[:, 0]) * (p[:, 1] - o[:, 1]) - (a[:, 1] - o[:, 1]) * (p[:, 0] - o[:, 0])
            pop = (size >= 2) & (cross <= 0)
            if not pop.any():
                break
            size -= pop
        stack[row, size] = p
        size += 1
    return stack, size


# ----------------------------------------------------------------------------------------------------------
# LRF
# ----------------------------------------------------------------------------------------------------------
def _to_laser(points: np.ndarray, laser_odom: np.ndarray, yaw: float) -> np.ndarray:
    """odom points (S, K, 2) -> laser frame, the laser at ``laser_odom`` (S, 2) with heading ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = points - laser_odom[:, None, :]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def lrf_scenes(gt: GroundTruth, sl: slice, subject: Subject, rollator: Rollator, room: Room,
               others: Distractors | None = None, others_legs: np.ndarray | None = None) -> LrfScene:
    """The objects of scans ``sl`` in the laser frame: two shank ellipses, frame posts, pillars, walls, and
    with ``others`` other people's legs (``others_legs``: (S_all, 2P, 2) in odom, NaN absent) and furniture.

    A shank cut by the scan plane is an ellipse: the tibia radius across, radius / cos(tilt) along the
    direction the shank leans. The rollator keeps heading 0 in odom, so the laser's yaw is its mount yaw.
    """
    lp = rollator.laser
    yaw = lp.yaw
    c, s = math.cos(yaw), math.sin(yaw)
    rol = gt.rollator[sl]
    n = len(rol)
    laser_odom = rol + np.array([lp.x, lp.y])
    r = subject.body.tibia_radius
    shank_odom = gt.shank[sl] + rol[:, None, :]
    centres = _to_laser(shank_odom, laser_odom, yaw)
    tilt = gt.shank_tilt[sl]
    tn = np.hypot(tilt[..., 0], tilt[..., 1])
    u = np.where(tn[..., None] > 1e-3, tilt / np.maximum(tn, 1e-9)[..., None], np.array([1.0, 0.0]))
    u = np.stack([c * u[..., 0] + s * u[..., 1], -s * u[..., 0] + c * u[..., 1]], axis=-1)
    ell = np.concatenate([centres, u, (r * np.sqrt(1.0 + tn * tn))[..., None], np.full((n, 2, 1), r)], axis=-1)
    posts = np.array(rollator.posts, dtype=float)
    post_xy = _to_laser(np.broadcast_to(posts[:, :2] + np.array([0.0, 0.0]), (n,) + posts[:, :2].shape)
                        + rol[:, None, :], laser_odom, yaw)
    circ = [np.concatenate([post_xy, np.broadcast_to(posts[:, 2:3], (n, len(posts), 1))], axis=-1)]
    if room.pillars:
        pil = np.array(room.pillars)
        near = (pil[:, 0] > laser_odom[:, 0].min() - 7.0) & (pil[:, 0] < laser_odom[:, 0].max() + 7.0)
        if near.any():
            p = pil[near]
            xy = _to_laser(np.broadcast_to(p[:, :2], (n,) + p[:, :2].shape), laser_odom, yaw)
            circ.append(np.concatenate([xy, np.broadcast_to(p[:, 2:3], (n, len(p), 1))], axis=-1))
    if others is not None and others.furniture:
        fur = np.array(others.furniture)
        xy = _to_laser(np.broadcast_to(fur[:, :2], (n,) + fur[:, :2].shape), laser_odom, yaw)
        circ.append(np.concatenate([xy, np.broadcast_to(fur[:, 2:3], (n, len(fur), 1))], axis=-1))
    if others is not None and others.n_legs:
        legs = others_legs[sl]
        absent = np.isnan(legs[..., 0])
        xy = _to_laser(np.where(absent[..., None], 0.0, legs), laser_odom, yaw)
        rad = np.where(absent, 0.0, others.leg_radii()[None, :])  # r = 0: no object
        circ.append(np.concatenate([xy, rad[..., None]], axis=-1))
    # walls n . p = d in odom -> laser frame: n_l = R^T n, d_l = d - n . laser origin
    lines = []
    for (nx, ny), d in (((0.0, 1.0), room.half_width), ((0.0, -1.0), room.half_width), ((1.0, 0.0), room.back_wall_x)):
        lines.append(np.column_stack([np.full(n, c * nx + s * ny), np.full(n, -s * nx + c * ny),
                                      d - (nx * laser_odom[:, 0] + ny * laser_odom[:, 1])]))
    return LrfScene(ell, np.concatenate(circ, axis=1), np.stack(lines, axis=1))


def simulate_scans(gt: GroundTruth, subject: Subject, setup: SensorSetup, room: Room, rng: np.random.Generator,
                   chunk: int = 128, others: Distractors | None = None) -> tuple[np.ndarray, np.ndarray]:
    """All scans of a session: measured ranges (S, N) float32 and how many beams hit each leg (S, 2)."""
    out = np.empty((len(gt.t), setup.lrf.beams), dtype=np.float32)
    leg_hits = np.empty((len(gt.t), 2), dtype=np.int32)
    others_legs = others.people_legs(gt.t, gt.rollator, gt.rollator_speed) if others is not None else None
    for i0 in range(0, len(gt.t), chunk):
        sl = slice(i0, min(i0 + chunk, len(gt.t)))
        true_r, hit = cast(lrf_scenes(gt, sl, subject, setup.rollator, room, others, others_legs), setup.lrf)
        out[sl] = measure(true_r, setup.lrf, rng)
        leg_hits[sl] = np.stack([(hit == 0).sum(1), (hit == 1).sum(1)], axis=1)
    return out, leg_hits


# ----------------------------------------------------------------------------------------------------------
# Camera geometry
# ----------------------------------------------------------------------------------------------------------
def _camera_frame(points_bl: np.ndarray, cam: Pose) -> np.ndarray:
    """base_link points (..., 3) -> camera optical frame."""
    r = optical_rotation(cam)
    return (points_bl - np.array([cam.x, cam.y, cam.z])) @ r


def body_ellipsoids(kp_bl: dict, subject: Subject, cam: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Trunk, head, upper arms and forearms of every camera frame: centres (F, 6, 3), quadrics (F, 6, 3, 3)
    in the optical frame."""
    s = subject.body.height / 1.65
    r = optical_rotation(cam)
    cpos = np.array([cam.x, cam.y, cam.z])
    pelvis = (kp_bl["left_hip"] + kp_bl["right_hip"]) / 2
    neck = kp_bl["neck"]
    f = len(neck)
    up = neck - pelvis
    trunk_len = np.linalg.norm(up, axis=1)
    up_n = up / trunk_len[:, None]
    lat = np.broadcast_to(np.array([0.0, 1.0, 0.0]), up_n.shape)
    fwd = np.cross(lat, up_n)
    centres = [(pelvis + neck) / 2 + 0.02 * up_n, kp_bl["nose"] + np.array([-0.08 * s, 0.0, 0.03 * s])]
    axes = [np.stack([fwd, lat, up_n], axis=-1), np.broadcast_to(np.eye(3), (f, 3, 3))]
    radii = [np.column_stack([np.full(f, 0.11 * s), np.full(f, subject.body.shoulder_width / 2 + 0.04 * s),
                              trunk_len / 2 + 0.06 * s]),
             np.broadcast_to(np.array([0.095, 0.08, 0.11]) * s, (f, 3))]
    for side in ("left", "right"):
        sh, el, wr = kp_bl[f"{side}_shoulder"], kp_bl[f"{side}_elbow"], kp_bl[f"{side}_wrist"]
        for p0, p1, rad in ((sh, el, 0.045 * s), (el, wr, 0.035 * s)):
            ax, length = segment_frame(p0, p1)
            centres.append((p0 + p1) / 2)
            axes.append(ax)
            radii.append(np.column_stack([length / 2 + rad * 0.5, np.full(f, rad), np.full(f, rad)]))
    c = (np.stack(centres, axis=1) - cpos) @ r                      # (F, 6, 3) optical frame
    ax_c = np.einsum("ji,fkjl->fkil", r, np.stack(axes, axis=1))     # R^T axes
    return c, quadric(ax_c, np.stack(radii, axis=1))


def camera_planes(cam: Pose, room: Room, rollator_y: np.ndarray) -> np.ndarray:
    """Floor and corridor walls as optical-frame planes (F, 3, 4) (n, d with n . x = d)."""
    r = optical_rotation(cam)
    cpos = np.array([cam.x, cam.y, cam.z])
    f = len(rollator_y)
    out = np.empty((f, 3, 4))
    for j, (n, d) in enumerate((((0.0, 0.0, 1.0), np.zeros(f)), ((0.0, 1.0, 0.0), room.half_width - rollator_y),
                                ((0.0, -1.0, 0.0), room.half_width + rollator_y))):
        n = np.array(n)
        out[:, j, :3] = r.T @ n
        out[:, j, 3] = d - n @ cpos
    return out


# ----------------------------------------------------------------------------------------------------------
# Messages
# ----------------------------------------------------------------------------------------------------------
def _yaw_poses(x: np.ndarray, y: np.ndarray, z: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Poses (..., 7): x, y, z and the quaternion (0, 0, sin(yaw / 2), cos(yaw / 2)) of a turn about z."""
    half = [h / 2 for h in np.asarray(yaw, dtype=float).ravel().tolist()]
    q = np.array([[0.0, 0.0, math.sin(h), math.cos(h)] for h in half]).reshape(np.shape(yaw) + (4,))
    return np.concatenate([np.stack(np.broadcast_arrays(x, y, z), axis=-1), q], axis=-1)


# ----------------------------------------------------------------------------------------------------------
# The session
# ----------------------------------------------------------------------------------------------------------
def simulate_session(subject: Subject, duration: float, seed: int, path: Path | str | None = None,
                     setup: SensorSetup = SensorSetup(), progress: Callable[[float], None] | None = None,
                     walk: WalkTrajectory | None = None) -> SessionSummary:
    """Simulate ``duration`` s of ``subject`` with seed ``seed``; write the bag to ``path`` (if given).

    Independent random streams (walk, room, LRF, camera) are spawned from the seed, so the same seed gives
    the same bag and changing a sensor's settings does not change the walk. ``progress`` is called with the
    fraction of the session done. ``walk`` replaces the simulated walk by a given one (the same API as
    ``gait_walker.KinematicWalk``, covering at least [0, duration]; e.g. real motion capture): the sensors
    and the ground truth are made from it as from a simulated walk.
    """
    ss = np.random.SeedSequence(seed)
    rng_walk, rng_room, rng_lrf, rng_cam = (np.random.default_rng(s) for s in ss.spawn(4))
    traj = walk if walk is not None else simulate_walk(subject, duration, rng_walk, laser_x=setup.rollator.laser.x)
    room = make_room(float(traj.rollator[-1, 0]) + 5.0, rng_room)
    t_scan = scan_times(duration, setup.lrf, rng_lrf)
    gt = ground_truth(traj, t_scan, setup)

    cam_t = np.empty(0)
    if setup.camera_enabled:
        cc = setup.camera
        n = int(math.floor(duration * cc.rate))
        cam_t = rng_cam.uniform(0, 1 / cc.rate) + np.arange(n) / cc.rate + rng_cam.normal(0, cc.stamp_jitter, n)
        cam_t = cam_t[(rng_cam.random(n) >= cc.frame_drop) & (cam_t >= 0) & (cam_t < duration)]
        cam_t = np.maximum.accumulate(cam_t) + np.arange(len(cam_t)) * 1e-9

    summary = SessionSummary(
        subject=subject.as_dict(), seed=int(seed), duration=float(duration), lrf_frames=len(t_scan),
        camera_frames=len(cam_t),
        label_counts={"safe": int(np.sum(gt.label == StabilityLabel.SAFE)),
                      "fall_risk": int(np.sum(gt.label == StabilityLabel.FALL_RISK))},
        phase_counts={GaitPhase(p).name: int(np.sum(gt.phase == p)) for p in GaitPhase},
        fall_risk_episodes=len(episodes(gt.label)),
        events={name: int(np.sum(np.diff(np.concatenate([[0], (gt.events & bit) > 0]).astype(int)) == 1))
                for bit, name in EVENT_NAMES.items()},
        bag=str(path) if path is not None else None,
        event_intervals=event_intervals(gt.t, gt.events, setup.epoch))
    others = None
    if setup.scene == "busy":  # a fifth stream: the four above are unchanged
        others = make_distractors(duration, gt.rollator, gt.t, np.random.default_rng(ss.spawn(1)[0]),
                                  room.half_width)
        summary.distractors = others.as_dict()
    if path is None:
        summary._gt = gt  # type: ignore[attr-defined]  (for callers that want the arrays)
        return summary
    _write_bag(Path(path), subject, traj, room, gt, cam_t, setup, rng_lrf, rng_cam, progress, summary, others)
    summary._gt = gt  # type: ignore[attr-defined]
    return summary


def _write_bag(path: Path, subject: Subject, traj: WalkTrajectory, room: Room, gt: GroundTruth, cam_t: np.ndarray,
               setup: SensorSetup, rng_lrf: np.random.Generator, rng_cam: np.random.Generator,
               progress: Callable[[float], None] | None, summary: SessionSummary,
               others: Distractors | None = None) -> None:
    epoch_ns = int(setup.epoch) * 1_000_000_000
    total = len(gt.t) + len(cam_t)
    all_ranges, leg_hits = simulate_scans(gt, subject, setup, room, rng_lrf, others=others)
    streams = _scan_messages(gt, all_ranges, leg_hits, setup, epoch_ns)
    if others is not None:
        streams += _distractor_messages(gt, others, epoch_ns)
    if progress is not None:
        progress(len(gt.t) / total)
    if len(cam_t):
        streams += _camera_messages(subject, traj, room, cam_t, setup, rng_cam, epoch_ns, progress, len(gt.t), total)
    # one bag message per (stamp, order, topic, msgtype, CDR), sorted by stamp, then by the topics' fixed order
    items: list[tuple[int, int, str, str, bytes]] = []
    for order, topic, msgtype, stamps, payloads in streams:
        items += zip(stamps.tolist(), itertools.repeat(order), itertools.repeat(topic), itertools.repeat(msgtype),
                     payloads)
    items.sort(key=operator.itemgetter(0, 1))
    with BagWriter(path, overwrite=True) as w:
        for stamp, _order, topic, msgtype, data in items:
            w.write(topic, msgtype, stamp, data)
        summary.topics = dict(w.counts)
    if progress is not None:
        progress(1.0)


def _scan_messages(gt: GroundTruth, all_ranges: np.ndarray, leg_hits: np.ndarray, setup: SensorSetup,
                   epoch_ns: int) -> list:
    """/scan and the per-scan ground truth of all scans: (order, topic, msgtype, stamps, CDR payloads) per topic."""
    lrf = setup.lrf
    scan = cdr.LaserScan(FRAME_LASER, lrf.beams, lrf.angle_min, lrf.angle_max, lrf.angle_increment,
                         lrf.scan_time / 1024.0, lrf.scan_time, lrf.range_min, lrf.range_max)
    gait, com, margin = cdr.GaitState(FRAME_BASE), cdr.CenterOfMass(FRAME_BASE), cdr.PointStamped(FRAME_BASE)
    feet, rollator = cdr.PoseArray(FRAME_BASE, 2), cdr.PoseStamped(FRAME_ODOM)
    st = epoch_ns + np.round(gt.t * 1e9).astype(np.int64)
    odom = slice(None, None, ODOM_DECIMATION)
    rol = gt.rollator[odom]
    zero = np.zeros(len(rol))
    return [
        (1, TOPIC_SCAN, scan.msgtype, st, scan.encode_many(st, all_ranges)),
        (2, GT_GAIT, gait.msgtype, st, gait.encode_many(st, gt.shank, gt.shank_vel, leg_hits >= 2, gt.phase)),
        (3, GT_COM, com.msgtype, st, com.encode_many(st, gt.com[:, 0], gt.com[:, 1], gt.com_speed)),
        (4, GT_MARGIN, margin.msgtype, st,
         margin.encode_many(st, np.column_stack([gt.margin, gt.label.astype(float), gt.xcom_margin]))),
        (6, GT_FEET, feet.msgtype, st,
         feet.encode_many(st, _yaw_poses(gt.feet[..., 0], gt.feet[..., 1], gt.feet_lift, gt.feet_heading))),
        (8, GT_ROLLATOR, rollator.msgtype, st[odom],
         rollator.encode_many(st[odom], _yaw_poses(rol[:, 0], rol[:, 1], zero, zero))),
    ]


def _distractor_messages(gt: GroundTruth, others: Distractors, epoch_ns: int) -> list:
    """Ground truth of who else is there, per scan, in base_link: other people's legs and furniture legs."""
    st = epoch_ns + np.round(gt.t * 1e9).astype(np.int64)
    out = []
    legs = others.people_legs(gt.t, gt.rollator, gt.rollator_speed) - gt.rollator[:, None, :]
    fur = np.array(others.furniture, float).reshape(-1, 3)[:, :2][None] - gt.rollator[:, None, :]
    for order, topic, xy in ((5, GT_PEOPLE, legs), (7, GT_FURNITURE, fur)):
        msg = cdr.PoseArray(FRAME_BASE, xy.shape[1])
        z = np.zeros(xy.shape[:2])
        out.append((order, topic, msg.msgtype, st, msg.encode_many(st, _yaw_poses(xy[..., 0], xy[..., 1], z, z))))
    return out


def _camera_messages(subject: Subject, traj: WalkTrajectory, room: Room, cam_t: np.ndarray, setup: SensorSetup,
                     rng_cam: np.random.Generator, epoch_ns: int, progress: Callable[[float], None] | None,
                     done: int, total: int) -> list:
    """Depth images, camera infos, keypoints and the torso ground truth of all camera frames, per topic."""
    cc = setup.camera
    cam = setup.rollator.camera
    kp_odom = bodymod.upper_body_at(traj, cam_t, setup.rollator)
    rol = traj.rollator_at(cam_t)
    names = bodymod.KEYPOINT_NAMES
    kp_bl = {n: kp_odom[n] - np.column_stack([rol, np.zeros(len(cam_t))]) for n in names}
    torso_bl = kp_odom["torso_center"] - np.column_stack([rol, np.zeros(len(cam_t))])
    renderer = DepthRenderer(cc)
    detector = KeypointDetector(names, subject.detection, cc, rng_cam)
    dfx, dfy, dcx, dcy = cc.depth_intrinsics()
    image = cdr.Image(FRAME_DEPTH, cc.depth_height, cc.depth_width, "16UC1", cc.depth_width * 2)
    depth_info = cdr.CameraInfo(FRAME_DEPTH, cc.depth_width, cc.depth_height, dfx, dfy, dcx, dcy)
    color_info = cdr.CameraInfo(FRAME_COLOR, cc.width, cc.height, cc.fx, cc.fy, cc.cx, cc.cy)
    keypoints = cdr.BodyKeypoints(FRAME_COLOR, cc.width, cc.height, names)
    torso = cdr.PointStamped(FRAME_BASE)
    pts = np.stack([kp_bl[n] for n in names], axis=1)  # (F, K, 3)
    pts_cam = _camera_frame(pts, cam)
    centres, quads = body_ellipsoids(kp_bl, subject, cam)
    planes = camera_planes(cam, room, rol[:, 1])
    st = epoch_ns + np.round(cam_t * 1e9).astype(np.int64)
    images: list[bytes] = []
    kps: list[bytes] = []
    chunk = 64
    for j in range(0, len(cam_t), chunk):
        # the camera's random numbers: a chunk's depth noise, then its frames' detections
        sl = slice(j, min(j + chunk, len(cam_t)))
        depths = depth_measure(renderer.render(centres[sl], quads[sl], planes[sl]), cc, subject.detection, rng_cam)
        uvc, found = detector.detect_frames(pts_cam[sl])
        images += image.encode_many(st[sl], depths)
        kps += keypoints.encode_many(st[sl], uvc, found)
        if progress is not None:
            progress((done + sl.stop) / total)
    color = slice(None, None, COLOR_INFO_DECIMATION)
    return [
        (10, TOPIC_DEPTH, image.msgtype, st, images),
        (11, TOPIC_DEPTH_INFO, depth_info.msgtype, st, depth_info.encode_many(st)),
        (12, TOPIC_COLOR_INFO, color_info.msgtype, st[color], color_info.encode_many(st[color])),
        (13, TOPIC_KEYPOINTS, keypoints.msgtype, st, kps),
        (14, GT_TORSO, torso.msgtype, st, torso.encode_many(st, torso_bl)),
    ]
