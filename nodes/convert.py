"""Messages <-> core types: the only place where rclpy messages become core objects and back.

Organised by message, one section each; every function is small and total (no hidden defaults). Input
functions accept any object with the message's fields (rclpy or rosbags messages). Core types carry time as
float seconds; an output message that answers an input copies the input's ``builtin_interfaces/Time``
unchanged (never a float round trip, never ``now()``), so stamps match exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from builtin_interfaces.msg import Time

from gaitstab_msgs.msg import GaitState, LegState
from gaitstab_ros.messages.laser import scan_from_msg
from gaitstab_ros.legs.estimate import GaitEstimate, LegEstimate, TrackStatus
from gaitstab_ros.stamps import stamp_seconds
from gaitstab_ros.types import GaitPhase

# ==========================================================================================================
# builtin_interfaces/Time
# ==========================================================================================================


def stamp_to_msg(seconds: float) -> Time:
    """Seconds -> ``builtin_interfaces/Time`` (for outputs that answer no input message)."""
    ns = int(round(seconds * 1e9))
    sec, nsec = divmod(ns, 1_000_000_000)
    return Time(sec=int(sec), nanosec=int(nsec))


# ==========================================================================================================
# sensor_msgs/LaserScan  ->  gaitstab_ros.types.LaserScanData          (leg tracker input)
# ==========================================================================================================


# the core's conversion, shared with the offline tools (duck-typed: rclpy and rosbags messages alike)
laser_scan_from_msg = scan_from_msg


# ==========================================================================================================
# gaitstab_msgs/GaitState  <->  gaitstab_ros.legs.estimate.GaitEstimate   (leg tracker output)
# ==========================================================================================================


def _leg_to_msg(leg: LegEstimate, valid: bool) -> LegState:
    m = LegState()
    if valid:
        m.x, m.y = float(leg.position[0]), float(leg.position[1])
        m.vx, m.vy = float(leg.velocity[0]), float(leg.velocity[1])
        m.position_covariance = [float(v) for v in np.asarray(leg.covariance, float).reshape(4)]
        m.visible = bool(leg.visible)
    return m


def gait_state_to_msg(est: GaitEstimate, stamp: Time, frame_id: str = "base_link", session_id: int = 0) -> GaitState:
    """A GaitState stamped ``stamp`` (the scan's own header stamp). LOST leaves the leg fields zero;
    ``session_id`` is the publishing tracker's (see :func:`new_session_id`)."""
    msg = GaitState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    valid = est.status != TrackStatus.LOST
    msg.left = _leg_to_msg(est.left, valid)
    msg.right = _leg_to_msg(est.right, valid)
    p = np.asarray(est.phase_probabilities, dtype=np.float64)
    p = p / p.sum() if np.isfinite(p).all() and p.sum() > 0 else np.full(4, 0.25)
    msg.phase = int(est.phase)
    msg.phase_probabilities = [float(v) for v in p.astype(np.float32)]
    msg.status = int(est.status)
    msg.session_id = int(session_id)
    return msg


def new_session_id() -> int:
    """A random non-zero uint32 for a node's ``session_id`` (GaitState, CenterOfMass): a restarted node
    draws a new one, so consumers see the restart in the messages themselves."""
    import secrets

    return 1 + secrets.randbelow(2**32 - 1)


def _leg_from_msg(m: Any) -> LegEstimate:
    return LegEstimate(np.array([m.x, m.y], float), np.array([m.vx, m.vy], float),
                       np.asarray(m.position_covariance, float).reshape(2, 2), bool(m.visible))


def gait_estimate_from_msg(msg: Any) -> GaitEstimate:
    """A GaitState as :class:`GaitEstimate` (stamp in float seconds)."""
    return GaitEstimate(stamp_seconds(msg.header.stamp), _leg_from_msg(msg.left), _leg_from_msg(msg.right),
                        GaitPhase(int(msg.phase)), np.asarray(msg.phase_probabilities, float),
                        TrackStatus(int(msg.status)))


# ==========================================================================================================
# CoM estimator and pose detector (issue 5):
#   sensor_msgs/Image (16UC1/32FC1 depth, rgb8/bgr8 colour), sensor_msgs/CameraInfo, gaitstab_msgs/BodyKeypoints
#   -> gaitstab_ros.com types;  keypoints -> BodyKeypoints;  ComEstimate -> gaitstab_msgs/CenterOfMass.
# Input parsing (with its size/encoding checks, ValueError on bad data) is gaitstab_ros.messages.camera, shared
# with the offline evaluation so both decode identically; CoM core stamps are integer nanoseconds.
# ==========================================================================================================
from gaitstab_msgs.msg import BodyKeypoints, CenterOfMass, Keypoint  # noqa: E402
from gaitstab_ros.messages.camera import (  # noqa: E402,F401  (re-exported: the node's converters)
    depth_from_msg, intrinsics_from_msg, keypoints_from_msg, rgb_from_msg, stamp_ns)
from gaitstab_ros.com.types import ComEstimate  # noqa: E402


def body_keypoints_to_msg(names, uv, confidence, width: int, height: int, header: Any) -> BodyKeypoints:
    """BodyKeypoints for one colour image: ``header`` is the image's (stamp and optical frame copied);
    ``uv`` (N, 2) [px], ``confidence`` (N,); ``names`` project keypoint names. Empty arrays: nobody found."""
    msg = BodyKeypoints()
    msg.header.stamp = header.stamp
    msg.header.frame_id = header.frame_id
    msg.image_width, msg.image_height = int(width), int(height)
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    conf = np.asarray(confidence, dtype=float).reshape(-1)
    msg.keypoints = [Keypoint(name=str(n), u=float(p[0]), v=float(p[1]), confidence=float(c))
                     for n, p, c in zip(names, uv, conf)]
    return msg


def center_of_mass_to_msg(est: ComEstimate, stamp: Time, frame_id: str = "base_link",
                          session_id: int = 0) -> CenterOfMass:
    """CenterOfMass stamped ``stamp`` (the gait_state's own Time, copied). Before the first detection the
    position fields are NaN, time_since_measurement is inf and status STALE."""
    msg = CenterOfMass()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.x, msg.y, msg.v, msg.omega = float(est.x), float(est.y), float(est.v), float(est.omega)
    msg.covariance = [float(c) for c in np.asarray(est.covariance, dtype=float).reshape(16)]
    msg.measured = bool(est.measured)
    msg.time_since_measurement = float(est.time_since_measurement)
    msg.status = int(est.status)
    msg.session_id = int(session_id)
    return msg


# ==========================================================================================================
# Stability predictor (issue 6): GaitState / CenterOfMass -> gaitstab_ros.stability.alarm samples;
#   Decision -> gaitstab_msgs/FallRisk.
# ==========================================================================================================
from gaitstab_msgs.msg import FallRisk  # noqa: E402
from gaitstab_ros.stability.alarm import ComSample, Decision, GaitSample  # noqa: E402


def gait_sample_from_msg(msg: Any) -> GaitSample:
    """The predictor's view of a GaitState: leg positions [m] in base_link, phase, tracking status, session.
    (Bags recorded before ``session_id`` existed decode without it: 0.)"""
    return GaitSample(stamp_ns(msg.header.stamp), (float(msg.left.x), float(msg.left.y)),
                      (float(msg.right.x), float(msg.right.y)), int(msg.phase), int(msg.status),
                      bool(msg.left.visible or msg.right.visible), int(getattr(msg, "session_id", 0)))


def com_sample_from_msg(msg: Any) -> ComSample:
    """The predictor's view of a CenterOfMass: position [m] in base_link, status, age [s], session."""
    return ComSample(stamp_ns(msg.header.stamp), (float(msg.x), float(msg.y)), int(msg.status),
                     float(msg.time_since_measurement), int(getattr(msg, "session_id", 0)))


def fall_risk_to_msg(d: Decision, frame_id: str = "base_link") -> FallRisk:
    """FallRisk for one decision, stamped with the newest input's stamp (integer ns: exact)."""
    msg = FallRisk()
    sec, nsec = divmod(int(d.stamp), 1_000_000_000)
    msg.header.stamp = Time(sec=int(sec), nanosec=int(nsec))
    msg.header.frame_id = frame_id
    msg.probability = float(d.probability)
    msg.state = int(d.state)
    msg.reasons = int(d.reasons)
    msg.frames_in_window = int(d.frames_in_window)
    return msg


# ==========================================================================================================
# Visualisation (issue 7): gaitstab_ros.stability.visual.FrameVisual -> visualization_msgs/MarkerArray
# ==========================================================================================================
from geometry_msgs.msg import Point  # noqa: E402
from std_msgs.msg import ColorRGBA  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402


def markers_to_msg(v, stamp: Time, frame_id: str = "base_link", ns: str = "gaitstab") -> MarkerArray:
    """Legs (cylinders), BoS (line strip), CoM (sphere), all in the alarm colour, stamped ``stamp``."""
    colour = ColorRGBA(r=v.colour[0], g=v.colour[1], b=v.colour[2], a=v.colour[3])
    out = MarkerArray()

    def marker(mid: int, kind: int) -> Marker:
        m = Marker()
        m.header.stamp, m.header.frame_id = stamp, frame_id
        m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.color = colour
        m.lifetime.nanosec = 500_000_000  # vanish if the predictor stops
        return m

    for mid, (x, y) in enumerate((v.left_xy, v.right_xy)):
        m = marker(mid, Marker.CYLINDER)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), 0.2
        m.scale.x = m.scale.y = 0.11
        m.scale.z = 0.4
        out.markers.append(m)
    bos = marker(2, Marker.LINE_STRIP)
    bos.scale.x = 0.01
    bos.points = [Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in v.bos]
    out.markers.append(bos)
    com = marker(3, Marker.SPHERE)
    if v.com_xy is not None:
        com.pose.position.x, com.pose.position.y, com.pose.position.z = float(v.com_xy[0]), float(v.com_xy[1]), 0.0
        com.scale.x = com.scale.y = com.scale.z = 0.06
    else:
        com.action = Marker.DELETE
    out.markers.append(com)
    return out


# ==========================================================================================================
# tf2_msgs/TFMessage (/tf_static)  ->  transforms for gaitstab_ros.extrinsics                (sensor extrinsics)
# The nodes import tf2_msgs only when extrinsics_from_tf_static is set (msg_defs/tf2_msgs, docs/ros2.md).
# ==========================================================================================================
from gaitstab_ros.messages.tf import static_transforms_from_msg  # noqa: E402,F401  (re-exported)
