"""Sensor extrinsics from static transforms (gaitstab_ros.extrinsics): chaining, errors, sensor views."""

import math

import numpy as np
import pytest

from gaitstab_ros.com.transforms import CameraExtrinsics
from gaitstab_ros.com.transforms import rotation_rpy as com_rotation_rpy
from gaitstab_ros.extrinsics import (COM_ESTIMATOR_PARAMS, LEG_TRACKER_PARAMS, ExtrinsicsError, SensorPose,
                                     StaticTransform, StaticTransformTree, TfStaticExtrinsics, camera_body_pose,
                                     camera_pose_difference, check_transform, laser_pose_difference,
                                     planar_laser_pose, quaternion_rpy, resolve_pose, rotation_angle,
                                     rotation_quaternion, rotation_rpy, rpy_from_rotation, with_specs)

TOL = 1e-9


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix's unit quaternion (x, y, z, w), independently of the module (Shepperd)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        return ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
    q[i] = 0.25 * s
    q[j] = (r[j, i] + r[i, j]) / s
    q[k] = (r[k, i] + r[i, k]) / s
    return tuple(q)


def _matrix(xyz, rpy) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = com_rotation_rpy(*rpy)
    m[:3, 3] = xyz
    return m


def _tf(parent, child, xyz, rpy):
    return (parent, child, tuple(xyz), quaternion_rpy(*rpy))


def _pose_matrix(p: SensorPose) -> np.ndarray:
    return _matrix(p.position, (p.roll, p.pitch, p.yaw))


# ------------------------------------------------------------------------------------------------ rotations
def test_rotations_agree_with_the_com_estimators_convention_and_quaternions():
    rng = np.random.default_rng(0)
    for _ in range(200):
        rpy = rng.uniform([-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi])
        r = rotation_rpy(*rpy)
        np.testing.assert_allclose(r, com_rotation_rpy(*rpy), atol=1e-12)
        np.testing.assert_allclose(rotation_quaternion(quaternion_rpy(*rpy)), r, atol=1e-12)
        np.testing.assert_allclose(rotation_rpy(*rpy_from_rotation(r)), r, atol=1e-9)
        np.testing.assert_allclose(rpy_from_rotation(r), rpy, atol=1e-9)


def test_rpy_at_gimbal_lock_still_gives_the_rotation():
    for pitch in (math.pi / 2, -math.pi / 2):
        r = rotation_rpy(0.3, pitch, -1.1)
        roll, p, yaw = rpy_from_rotation(r)
        assert roll == 0.0 and p == pytest.approx(pitch)
        np.testing.assert_allclose(rotation_rpy(roll, p, yaw), r, atol=1e-9)


# ------------------------------------------------------------------------------------------------ chaining
def test_one_transform_is_the_sensor_pose():
    pose = resolve_pose([_tf("base_link", "laser", (-0.25, 0.02, 0.35), (0.0, 0.0, math.pi))], "base_link", "laser")
    assert pose.x == pytest.approx(-0.25) and pose.y == pytest.approx(0.02) and pose.z == pytest.approx(0.35)
    assert abs(pose.roll) < TOL and abs(pose.pitch) < TOL and abs(abs(pose.yaw) - math.pi) < TOL


def test_several_hops_compose_as_homogeneous_matrices():
    hops = [("base_link", "laser_mount", (-0.2, 0.05, 0.3), (0.0, 0.0, math.pi / 2)),
            ("laser_mount", "laser_bracket", (0.1, 0.0, 0.05), (0.02, -0.03, 0.4)),
            ("laser_bracket", "laser", (0.01, -0.02, 0.0), (0.0, 0.0, 1.2))]
    pose = resolve_pose([_tf(*h) for h in hops], "base_link", "laser")
    want = _matrix(*hops[0][2:]) @ _matrix(*hops[1][2:]) @ _matrix(*hops[2][2:])
    np.testing.assert_allclose(_pose_matrix(pose), want, atol=1e-9)
    # base_link -> laser_mount (yaw 90 deg) -> laser: the mount's x is base_link's y
    simple = resolve_pose([_tf("base_link", "laser_mount", (-0.2, 0.05, 0.3), (0, 0, math.pi / 2)),
                           _tf("laser_mount", "laser", (0.1, 0.0, 0.05), (0, 0, math.pi / 2))], "base_link", "laser")
    np.testing.assert_allclose(simple[:3], (-0.2, 0.15, 0.35), atol=1e-12)
    assert abs(abs(simple.yaw) - math.pi) < TOL


def test_the_robot_frame_need_not_be_the_root_and_the_order_does_not_matter():
    """base_footprint -> base_link beside base_footprint -> mast -> camera (as robot_state_publisher gives)."""
    tfs = [_tf("mast", "camera", (0.0, 0.0, 0.8), (0.0, 0.1, math.pi)),
           _tf("base_footprint", "base_link", (0.0, 0.0, 0.1), (0.0, 0.0, 0.0)),
           _tf("base_footprint", "mast", (0.15, 0.0, 0.2), (0.0, 0.0, 0.05))]
    pose = resolve_pose(tfs, "base_link", "camera")
    want = np.linalg.inv(_matrix((0, 0, 0.1), (0, 0, 0))) @ _matrix((0.15, 0, 0.2), (0, 0, 0.05)) \
        @ _matrix((0, 0, 0.8), (0, 0.1, math.pi))
    np.testing.assert_allclose(_pose_matrix(pose), want, atol=1e-9)
    assert resolve_pose(reversed(tfs), "base_link", "camera") == pytest.approx(pose, abs=1e-12)
    tree = StaticTransformTree(check_transform(*t) for t in tfs)
    assert tree.path("base_link", "camera") == ["base_link", "base_footprint", "mast", "camera"]
    back = tree.lookup("camera", "base_link")  # the inverse look-up is the inverse pose
    np.testing.assert_allclose(_pose_matrix(back) @ _pose_matrix(pose), np.eye(4), atol=1e-9)
    assert tree.lookup("mast", "mast") == pytest.approx((0,) * 6)


def test_a_later_transform_of_the_same_child_replaces_the_earlier():
    tfs = [_tf("base_link", "laser", (1.0, 0.0, 0.0), (0, 0, 0)),
           _tf("base_link", "laser", (-0.3, 0.1, 0.2), (0, 0, 0.5))]
    assert resolve_pose(tfs, "base_link", "laser") == pytest.approx((-0.3, 0.1, 0.2, 0.0, 0.0, 0.5), abs=1e-12)


def test_missing_links_and_cycles_are_clear_errors():
    tfs = [_tf("base_link", "laser_mount", (0, 0, 0.3), (0, 0, 0))]
    with pytest.raises(ExtrinsicsError, match=r"no chain of static transforms from 'base_link' to 'laser': "
                                              r"'laser' has no parent"):
        resolve_pose(tfs, "base_link", "laser")
    with pytest.raises(ExtrinsicsError, match=r"'laser' goes up to 'odom'; 'base_link' has no parent "
                                              r"\(frames known: base_link, laser, laser_mount, odom\)"):
        resolve_pose(tfs + [_tf("odom", "laser", (0, 0, 0), (0, 0, 0))], "base_link", "laser")
    with pytest.raises(ExtrinsicsError, match="no static transforms yet"):
        resolve_pose([], "base_link", "laser")
    cycle = [_tf("a", "b", (1, 0, 0), (0, 0, 0)), _tf("b", "c", (1, 0, 0), (0, 0, 0)),
             _tf("c", "a", (1, 0, 0), (0, 0, 0))]
    with pytest.raises(ExtrinsicsError, match=r"cycle: (a -> b -> c -> a|b -> c -> a -> b|c -> a -> b -> c)"):
        resolve_pose(cycle + [_tf("c", "laser", (0, 0, 0), (0, 0, 0))], "base_link", "laser")
    # a cycle away from both frames is none of their business
    ok = resolve_pose(cycle + tfs + [_tf("laser_mount", "laser", (0.1, 0, 0), (0, 0, 0))], "base_link", "laser")
    assert ok == pytest.approx((0.1, 0, 0.3, 0, 0, 0), abs=1e-12)


@pytest.mark.parametrize("transform, words", [
    (("base_link", "laser", (math.nan, 0, 0), (0, 0, 0, 1)), "non-finite"),
    (("base_link", "laser", (0, 0, 0), (0, 0, math.inf, 1)), "non-finite"),
    (("base_link", "laser", (0, 0, 0), (0, 0, 0, 0)), "not a unit quaternion"),
    (("base_link", "laser", (0, 0, 0), (0, 0, 1, 1)), r"not a unit quaternion \(norm 1.414"),
    (("", "laser", (0, 0, 0), (0, 0, 0, 1)), "parent frame_id is empty"),
    (("base_link", "/", (0, 0, 0), (0, 0, 0, 1)), "child_frame_id is empty"),
    (("laser", "/laser", (0, 0, 0), (0, 0, 0, 1)), "the same frame"),
    (("base_link", "laser", (0, 0), (0, 0, 0, 1)), "need 3 translation and 4 quaternion"),
    (("base_link", "laser", ("a", 0, 0), (0, 0, 0, 1)), "not numbers"),
])
def test_bad_transforms_are_rejected_with_the_reason(transform, words):
    with pytest.raises(ExtrinsicsError, match=words):
        check_transform(*transform)


def test_slightly_off_quaternions_are_normalised_and_slashes_dropped_as_tf2_does():
    t = check_transform("/base_link", "laser", (1, 2, 3), (0.0, 0.0, 0.0, 1.005))
    assert t == StaticTransform("base_link", "laser", (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))


# ------------------------------------------------------------------------------------------------ sensors
def test_planar_laser_pose_takes_x_y_and_heading_and_rejects_tilted_lasers():
    assert planar_laser_pose(SensorPose(-0.3, 0.05, 0.35, 0.0, 0.0, 3.0)) == pytest.approx((-0.3, 0.05, 3.0))
    x, y, yaw = planar_laser_pose(SensorPose(-0.3, 0.05, 0.35, 0.05, -0.08, 3.0))  # tilted 5.4 deg: accepted
    assert (x, y) == (-0.3, 0.05) and yaw == pytest.approx(3.0, abs=0.01)
    with pytest.raises(ExtrinsicsError, match="upside down"):
        planar_laser_pose(SensorPose(-0.3, 0.0, 0.35, math.pi, 0.0, 0.0))
    with pytest.raises(ExtrinsicsError, match=r"20.0 deg from vertical"):
        planar_laser_pose(SensorPose(-0.3, 0.0, 0.35, 0.0, math.radians(20), 0.0))
    d = laser_pose_difference((0, 0, math.pi - 0.01), (0.003, 0.004, -math.pi + 0.01))
    assert d == pytest.approx((0.005, 0.02))


def test_camera_params_round_trip_through_the_optical_frames_pose():
    """The optical frame's pose in base_link, as a camera driver's URDF publishes it, gives back the
    com_estimator's camera_position and camera_rpy (the body frame's)."""
    for position, rpy in (((0.15, 0.0, 1.05), (0.0, -0.06, math.pi)), ((0.1, -0.2, 0.9), (0.05, 0.2, 2.5))):
        ext = CameraExtrinsics(position, rpy)
        tf = ("base_link", "camera_color_optical_frame", position, _quaternion(ext.rotation))
        optical = resolve_pose([tf], "base_link", "camera_color_optical_frame")
        pos, got = camera_body_pose(optical)
        np.testing.assert_allclose(pos, position, atol=1e-12)
        np.testing.assert_allclose(got, rpy, atol=1e-9)
        np.testing.assert_allclose(CameraExtrinsics(pos, got).rotation, ext.rotation, atol=1e-9)
    d, a = camera_pose_difference((0, 0, 1), (0, 0, math.pi), (0, 0.02, 1), (0, 0.03, math.pi))
    assert d == pytest.approx(0.02) and a == pytest.approx(0.03)
    assert rotation_angle(np.eye(3), rotation_rpy(0, 0, 3.0)) == pytest.approx(3.0)


# ------------------------------------------------------------------------------------------------ node logic
def test_tf_static_extrinsics_resolve_once_the_chain_is_complete_and_report_rejects():
    ext = TfStaticExtrinsics("base_link", "laser")
    u = ext.add([_tf("base_link", "laser_mount", (-0.2, 0.0, 0.3), (0, 0, math.pi))])  # one publisher's message
    assert u.pose is None and "'laser' has no parent" in u.problem and ext.pose is None
    u = ext.add([("base_link", "camera", (0, 0, 0), (0, 0, 0, 2)),  # somebody's bad transform: rejected
                 _tf("laser_mount", "laser", (0.05, 0.0, 0.05), (0, 0, 0))])  # another publisher's
    assert len(u.rejected) == 1 and "base_link -> camera" in u.rejected[0] and u.problem is None
    assert u.pose == pytest.approx((-0.25, 0.0, 0.35, 0.0, 0.0, math.pi), abs=1e-9) or \
        u.pose == pytest.approx((-0.25, 0.0, 0.35, 0.0, 0.0, -math.pi), abs=1e-9)
    assert ext.chain == "base_link -> laser_mount -> laser" and ext.messages == 2 and ext.rejected == 1
    assert ext.add([_tf("laser_mount", "laser", (0.05, 0.0, 0.05), (0, 0, 0))]).pose is None  # nothing new
    moved = ext.add([_tf("laser_mount", "laser", (0.1, 0.0, 0.05), (0, 0, 0))]).pose
    assert moved is not None and moved.x == pytest.approx(-0.3)
    broken = ext.add([_tf("odom", "laser_mount", (0, 0, 0), (0, 0, 0))])  # the chain breaks: keep the last pose
    assert broken.pose is None and broken.problem.startswith("kept the last pose") and ext.pose == moved
    assert ext.add([object()]).rejected[0].startswith("malformed transform")


def test_parameter_specs_are_documented_and_merge_without_duplicates():
    from gaitstab_ros.com.config import PARAMS as COM
    from gaitstab_ros.legs.config import PARAMS as LEGS

    for spec in (*LEG_TRACKER_PARAMS, *COM_ESTIMATOR_PARAMS):
        assert spec.description and spec.validate(spec.default) == spec.default
    assert {s.name for s in LEGS} >= {"frame_id", "laser_frame"}  # reused by the leg tracker
    assert "base_frame" in {s.name for s in COM}
    merged = with_specs(LEGS, LEG_TRACKER_PARAMS)
    assert [s.name for s in merged].count("extrinsics_from_tf_static") == 1
    assert with_specs(merged, LEG_TRACKER_PARAMS) == merged


def test_the_optical_frame_is_rep103s_and_the_com_estimators():
    from gaitstab_ros.com.transforms import R_BODY_OPTICAL as COM_R
    from gaitstab_ros.extrinsics import R_BODY_OPTICAL

    np.testing.assert_array_equal(R_BODY_OPTICAL, COM_R)
    np.testing.assert_allclose(rotation_rpy(-math.pi / 2, 0.0, -math.pi / 2), R_BODY_OPTICAL, atol=1e-15)


def test_a_tfmessage_converts_to_the_cores_transforms():
    """nodes/convert.py: an rclpy tf2_msgs/TFMessage (the venv's msg_defs/tf2_msgs build) to the core's tuples."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from gaitstab_nodes.convert import static_transforms_from_msg

    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = "base_link", "laser"
    t.transform.translation.x, t.transform.translation.z = -0.25, 0.35
    t.transform.rotation.z, t.transform.rotation.w = 1.0, 0.0
    got = static_transforms_from_msg(TFMessage(transforms=[t]))
    assert got == [("base_link", "laser", (-0.25, 0.0, 0.35), (0.0, 0.0, 1.0, 0.0))]
    assert planar_laser_pose(resolve_pose(got, "base_link", "laser")) == pytest.approx((-0.25, 0.0, math.pi))
