"""Sensor extrinsics from static transforms (what ``/tf_static`` carries), without rclpy.

A robot publishes its fixed frames once, latched, on ``/tf_static`` (tf2_msgs/msg/TFMessage: each transform
gives a child frame's pose in its parent frame, translation [m] and quaternion x, y, z, w). This module chains
them as tf2 does, to the pose of one sensor frame in the robot frame (``base_link``), through any number of
hops (``base_link -> laser_mount -> laser``) and with the robot frame anywhere in the tree (``base_footprint ->
base_link`` beside ``base_footprint -> laser``):

- :func:`check_transform` accepts one transform or raises :class:`ExtrinsicsError` (frame names empty or
  equal, non-finite numbers, a quaternion whose norm is off 1 by more than tf2's 0.01; a leading ``/`` is
  dropped and the quaternion normalised, as tf2 does);
- :class:`StaticTransformTree` keeps the latest transform per child frame (tf2's rule: one parent per frame;
  several publishers' messages add up) and :meth:`~StaticTransformTree.lookup` resolves a pose, or raises
  :class:`ExtrinsicsError` naming the missing link or the cycle;
- :func:`resolve_pose` is that for a plain list of ``(parent, child, (x, y, z), (qx, qy, qz, qw))``;
- :func:`planar_laser_pose` and :func:`camera_body_pose` turn a pose into the leg tracker's ``laser_x``,
  ``laser_y``, ``laser_yaw`` and the CoM estimator's ``camera_position``, ``camera_rpy``;
- :class:`TfStaticExtrinsics` is a node's whole logic: feed it each ``/tf_static`` message's transforms, it
  says what it rejected and when the sensor's pose is (newly) known.

Angles follow URDF and tf2: ``rpy`` is roll about x, then pitch about y, then yaw about z (fixed axes), so
R = Rz(yaw) Ry(pitch) Rx(roll). The nodes' parameters stay the fallback until a pose is found (docs/ros2.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple, Sequence

import numpy as np

from gaitstab_ros.params import ParamSpec

# tf2 (buffer_core.cpp) rejects a transform whose quaternion norm differs from 1 by more than this
QUATERNION_NORM_TOLERANCE = 0.01
# The leg tracker's laser pose is planar (x, y, yaw): a laser tilted more than this (the angle between its z
# axis and base_link's) is rejected; up to it the scan plane's horizontal distances shrink by < 1.6 %.
MAX_LASER_TILT = math.radians(10.0)
# A pose from /tf_static this far from the parameters' is worth a WARN (the parameters were wrong).
WARN_DISTANCE = 0.01  # [m]
WARN_ANGLE = math.radians(1.0)  # [rad]

# Columns: the camera optical frame's x (right), y (down), z (forward) in the camera body frame (REP 103; the CoM
# estimator composes it with camera_rpy: gaitstab_ros.com.transforms).
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0],
                           [-1.0, 0.0, 0.0],
                           [0.0, -1.0, 0.0]])


def tf_static_param(sensor: str, frame_param: str, base_param: str, pose_params: str) -> ParamSpec:
    """The ``extrinsics_from_tf_static`` parameter of a node whose sensor frame is parameter ``frame_param``,
    robot frame ``base_param`` and parameter pose ``pose_params`` (for the description)."""
    return ParamSpec("extrinsics_from_tf_static", False, f"take the {sensor}'s pose from /tf_static (the chain "
                     f"of static transforms from {base_param} to {frame_param}; transient-local, reliable, depth "
                     f"100 as tf2's static listener) instead of {pose_params}, which are used until it is found "
                     "(and when it cannot be: logged, and shown on /diagnostics)")


# The leg tracker reuses its frame_id (base_link) and laser_frame parameters.
LEG_TRACKER_PARAMS: list[ParamSpec] = [
    tf_static_param("laser", "laser_frame", "frame_id", "laser_x, laser_y, laser_yaw"),
]
# The CoM estimator reuses base_frame; camera_frame is new.
COM_ESTIMATOR_PARAMS: list[ParamSpec] = [
    tf_static_param("camera", "camera_frame", "base_frame", "camera_position, camera_rpy"),
    ParamSpec("camera_frame", "camera_color_optical_frame", "the camera's optical frame (REP 103: z out of the "
              "lens, x right, y down; the frame of the colour image the keypoints and the registered depth are "
              "in) looked up on /tf_static when extrinsics_from_tf_static is set"),
]


def with_specs(specs: Sequence[ParamSpec], extra: Sequence[ParamSpec]) -> list[ParamSpec]:
    """``specs`` followed by those of ``extra`` whose names it does not have yet."""
    names = {s.name for s in specs}
    return [*specs, *(s for s in extra if s.name not in names)]


class ExtrinsicsError(ValueError):
    """A transform that cannot be used, or a pose that cannot be resolved (the message says why)."""


@dataclass(frozen=True)
class StaticTransform:
    """The pose of frame ``child`` in frame ``parent``: ``translation`` [m], unit quaternion ``rotation``
    (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


class SensorPose(NamedTuple):
    """A frame's pose in another: position [m] and URDF roll, pitch, yaw [rad]."""

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @property
    def rotation(self) -> np.ndarray:
        """R (3, 3): the frame's axes (columns) in the parent frame."""
        return rotation_rpy(self.roll, self.pitch, self.yaw)

    def describe(self) -> str:
        return (f"x {self.x:.3f} m, y {self.y:.3f} m, z {self.z:.3f} m, roll {self.roll:.3f}, pitch "
                f"{self.pitch:.3f}, yaw {self.yaw:.3f} rad")


# ---------------------------------------------------------------------------------------------- rotations
def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (URDF ``rpy``: roll about x, then pitch about y, then yaw about z, fixed
    axes): the project's one roll-pitch-yaw rotation, used by the CoM estimator's camera pose
    (:class:`gaitstab_ros.com.transforms.CameraExtrinsics`), the simulator's sensor mounts
    (:meth:`gaitstab_ros.sim.scene.Pose.rotation`) and the /tf_static checks here. It is computed as that product of
    the three elementary rotations, in that order: the CoM estimates and the simulated bags were made with its
    rounding (a closed-form matrix differs in the last bit)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def rpy_from_rotation(r: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with ``rotation_rpy(roll, pitch, yaw) == r``; pitch in [-pi/2, pi/2], roll and yaw in
    (-pi, pi]. At pitch +-pi/2 (gimbal lock) roll is 0."""
    r = np.asarray(r, dtype=float)
    sp = -float(np.clip(r[2, 0], -1.0, 1.0))
    pitch = math.asin(sp)
    if math.hypot(r[0, 0], r[1, 0]) < 1e-9:  # x axis vertical: only roll +- yaw is defined
        return 0.0, pitch, math.atan2(-r[0, 1], r[1, 1])
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


def rotation_quaternion(q: Sequence[float]) -> np.ndarray:
    """R (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_yaw(q) -> float:
    """The yaw [rad] of a quaternion, atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)) (the heading of the rotated x axis for a
    rotation about z): ``q`` is anything with fields ``x``, ``y``, ``z``, ``w`` (a geometry_msgs/Quaternion of rclpy
    or rosbags) or a sequence (x, y, z, w)."""
    x, y, z, w = (q.x, q.y, q.z, q.w) if hasattr(q, "w") else q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of URDF ``rpy`` (as tf2's ``Quaternion.setRPY``)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle [rad] of the rotation taking ``a`` to ``b`` (both (3, 3) rotation matrices), in [0, pi]."""
    c = (float(np.trace(np.asarray(a, float).T @ np.asarray(b, float))) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def wrap_angle(a: float) -> float:
    """``a`` [rad] in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


# --------------------------------------------------------------------------------------------- transforms
def _frame(name: object, what: str) -> str:
    if not isinstance(name, str):
        raise ExtrinsicsError(f"{what} is not a string: {name!r}")
    name = name.strip().lstrip("/")  # tf2 drops a leading slash
    if not name:
        raise ExtrinsicsError(f"{what} is empty")
    return name


def check_transform(parent: object, child: object, translation: Sequence[float],
                    rotation: Sequence[float]) -> StaticTransform:
    """One transform as :class:`StaticTransform` (quaternion normalised), or ExtrinsicsError saying why not."""
    p, c = _frame(parent, "parent frame_id"), _frame(child, "child_frame_id")
    what = f"transform {p} -> {c}"
    if p == c:
        raise ExtrinsicsError(f"{what}: parent and child are the same frame")
    try:
        t = tuple(float(v) for v in translation)
        q = tuple(float(v) for v in rotation)
    except (TypeError, ValueError) as exc:
        raise ExtrinsicsError(f"{what}: not numbers ({exc})") from None
    if len(t) != 3 or len(q) != 4:
        raise ExtrinsicsError(f"{what}: need 3 translation and 4 quaternion values, got {len(t)} and {len(q)}")
    if not all(math.isfinite(v) for v in (*t, *q)):
        raise ExtrinsicsError(f"{what}: non-finite value in translation {t} or rotation {q}")
    norm = math.sqrt(sum(v * v for v in q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ExtrinsicsError(f"{what}: quaternion (x, y, z, w) = {q} is not a unit quaternion (norm {norm:.4g})")
    return StaticTransform(p, c, t, tuple(v / norm for v in q))  # type: ignore[arg-type]


class StaticTransformTree:
    """Static transforms by child frame (the latest wins), and pose look-ups through them."""

    def __init__(self, transforms: Iterable[StaticTransform] = ()):
        self._by_child: dict[str, StaticTransform] = {}
        for t in transforms:
            self.add(t)

    def __len__(self) -> int:
        return len(self._by_child)

    def add(self, t: StaticTransform) -> bool:
        """Keep ``t`` (replacing the child's earlier transform); whether anything changed."""
        if self._by_child.get(t.child) == t:
            return False
        self._by_child[t.child] = t
        return True

    def _ancestors(self, frame: str) -> list[str]:
        """``frame``, its parent, ..., up to a frame without a parent (ExtrinsicsError on a cycle)."""
        chain, seen = [frame], {frame}
        while chain[-1] in self._by_child:
            parent = self._by_child[chain[-1]].parent
            if parent in seen:
                loop = chain[chain.index(parent):] + [parent]
                raise ExtrinsicsError(f"the static transforms form a cycle: {' -> '.join(reversed(loop))}")
            chain.append(parent)
            seen.add(parent)
        return chain

    def _chains(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """(target ... common ancestor, source ... common ancestor): the walks up from both frames to the
        nearest frame they share; ExtrinsicsError if they share none or a cycle is in the way."""
        target, source = _frame(target, "target frame"), _frame(source, "source frame")
        up_s, up_t = self._ancestors(source), self._ancestors(target)
        in_t = set(up_t)
        common = next((f for f in up_s if f in in_t), None)
        if common is None:
            frames = sorted({*self._by_child, *(t.parent for t in self._by_child.values())})
            known = f"frames known: {', '.join(frames)}" if frames else "no static transforms yet"
            why = [f"'{f}' has no parent" if len(up) == 1 else f"'{f}' goes up to '{up[-1]}'"
                   for f, up in ((source, up_s), (target, up_t))]
            raise ExtrinsicsError(f"no chain of static transforms from '{target}' to '{source}': "
                                  f"{'; '.join(why)} ({known})")
        return up_t[:up_t.index(common) + 1], up_s[:up_s.index(common) + 1]

    def path(self, target: str, source: str) -> list[str]:
        """The frames from ``target`` to ``source`` (both included) through their nearest common ancestor."""
        up_t, up_s = self._chains(target, source)
        return up_t + list(reversed(up_s[:-1]))

    def _in_ancestor(self, chain: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) of ``chain[0]`` in ``chain[-1]``, for a chain that walks up from a frame to an ancestor."""
        r, t = np.eye(3), np.zeros(3)
        for child in chain[:-1]:
            tf = self._by_child[child]
            rp = rotation_quaternion(tf.rotation)
            r, t = rp @ r, rp @ t + np.asarray(tf.translation)
        return r, t

    def lookup(self, target: str, source: str) -> SensorPose:
        """The pose of frame ``source`` (a sensor) in frame ``target`` (base_link), what ``ros2 run tf2_ros
        tf2_echo target source`` prints; ExtrinsicsError if it cannot be resolved."""
        up_t, up_s = self._chains(target, source)
        r_s, t_s = self._in_ancestor(up_s)  # source in the common ancestor
        r_t, t_t = self._in_ancestor(up_t)  # target in the common ancestor
        r = r_t.T @ r_s
        t = r_t.T @ (t_s - t_t)
        return SensorPose(float(t[0]), float(t[1]), float(t[2]), *rpy_from_rotation(r))


def resolve_pose(transforms: Iterable[StaticTransform | tuple], base_frame: str, sensor_frame: str) -> SensorPose:
    """The pose of ``sensor_frame`` in ``base_frame`` from ``transforms``: :class:`StaticTransform` objects or
    ``(parent, child, (x, y, z), (qx, qy, qz, qw))`` tuples, later ones replacing earlier ones of the same child.
    ExtrinsicsError for a bad transform, a cycle or a missing link."""
    tree = StaticTransformTree()
    for t in transforms:
        tree.add(t if isinstance(t, StaticTransform) else check_transform(*t))
    return tree.lookup(base_frame, sensor_frame)


# ------------------------------------------------------------------------------------------ sensor views
def planar_laser_pose(pose: SensorPose, max_tilt: float = MAX_LASER_TILT) -> tuple[float, float, float]:
    """(laser_x, laser_y, laser_yaw) of a laser pose in base_link: the position's x, y and the heading of the
    laser's x axis; ExtrinsicsError if the laser is tilted (or upside down) by more than ``max_tilt``, which
    those three cannot express."""
    r = pose.rotation
    tilt = math.acos(max(-1.0, min(1.0, float(r[2, 2]))))
    if tilt > max_tilt:
        raise ExtrinsicsError(f"the laser's z axis is {math.degrees(tilt):.1f} deg from vertical (more than "
                              f"{math.degrees(max_tilt):.0f} deg: tilted or upside down); the tracker takes a level "
                              "laser (laser_x, laser_y, laser_yaw)")
    return pose.x, pose.y, math.atan2(r[1, 0], r[0, 0])


def laser_pose_difference(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """(distance [m], |yaw difference| [rad]) between two (x, y, yaw) laser poses."""
    return math.hypot(a[0] - b[0], a[1] - b[1]), abs(wrap_angle(a[2] - b[2]))


def camera_body_pose(optical: SensorPose) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(camera_position, camera_rpy) of the CoM estimator from the pose of the camera's *optical* frame in
    base_link: the position is the optical centre, the rpy that of the body frame (x along the optical axis)."""
    r_body = optical.rotation @ R_BODY_OPTICAL.T
    return (optical.x, optical.y, optical.z), rpy_from_rotation(r_body)


def camera_pose_difference(position_a: Sequence[float], rpy_a: Sequence[float], position_b: Sequence[float],
                           rpy_b: Sequence[float]) -> tuple[float, float]:
    """(distance [m], rotation angle [rad]) between two camera poses (position, body rpy)."""
    d = float(np.linalg.norm(np.asarray(position_a, float) - np.asarray(position_b, float)))
    return d, rotation_angle(rotation_rpy(*rpy_a), rotation_rpy(*rpy_b))


# ------------------------------------------------------------------------------------------ node logic
@dataclass(frozen=True)
class TfStaticUpdate:
    """What one /tf_static message did: transforms ``rejected`` (one line each, for a WARN), the sensor's
    ``pose`` when it is newly resolved or changed (None otherwise), and ``problem``: why the pose is not
    resolved (yet), None when it is."""

    rejected: tuple[str, ...]
    pose: SensorPose | None
    problem: str | None


class TfStaticExtrinsics:
    """The pose of ``sensor_frame`` in ``base_frame`` from the /tf_static messages seen so far."""

    def __init__(self, base_frame: str, sensor_frame: str):
        self.base_frame = _frame(base_frame, "base frame")
        self.sensor_frame = _frame(sensor_frame, "sensor frame")
        self.tree = StaticTransformTree()
        self.pose: SensorPose | None = None
        self.path: list[str] = []
        self.problem: str | None = "no /tf_static message yet"
        self.messages = 0
        self.rejected = 0

    def add(self, transforms: Iterable[tuple]) -> TfStaticUpdate:
        """One message's transforms, each ``(parent, child, translation, rotation)`` as in :func:`check_transform`."""
        self.messages += 1
        rejected = []
        for t in transforms:
            try:
                self.tree.add(check_transform(*t))
            except ExtrinsicsError as exc:
                rejected.append(str(exc))
            except TypeError as exc:  # not a 4-tuple
                rejected.append(f"malformed transform {t!r}: {exc}")
        self.rejected += len(rejected)
        new = None
        try:
            pose = self.tree.lookup(self.base_frame, self.sensor_frame)
            self.path = self.tree.path(self.base_frame, self.sensor_frame)
        except ExtrinsicsError as exc:
            self.problem = str(exc)
            if self.pose is not None:  # it was resolved: a later transform broke the chain; keep the last pose
                self.problem = f"kept the last pose: {exc}"
        else:
            self.problem = None
            if self.pose is None or not np.allclose(pose, self.pose, rtol=0.0, atol=1e-9):
                self.pose = new = pose
        return TfStaticUpdate(tuple(rejected), new, self.problem)

    @property
    def chain(self) -> str:
        """The frames the pose was chained through, ``base_link -> laser_mount -> laser``."""
        return " -> ".join(self.path)
