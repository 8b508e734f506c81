"""Sensor extrinsics from /tf_static (``extrinsics_from_tf_static``), in an isolated DDS domain.

leg_tracker: two latched /tf_static publishers (base_link -> laser_mount, laser_mount -> laser, plus bad
transforms) published *before* the node starts put the laser 17 cm and 9 deg away from the params file's pose;
the node takes the chained pose (diagnostics, INFO and a WARN that the parameters differ), rejects the bad
transforms with a WARN, and legs seen by a laser at that pose come out where they are in base_link (with the
parameters' pose they would be 18 cm off). Its /tf_static subscription has Jazzy's type hash of
tf2_msgs/msg/TFMessage (the venv's own build, msg_defs/tf2_msgs).

com_estimator: until /tf_static has the camera it says so on /diagnostics (the parameters are used); a
camera_link -> optical frame chain published later is taken, as camera_position / camera_rpy of the body frame.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from test_leg_tracker_node import LEG_TRACKER, PARAMS, RosClient  # same folder: the in-process rclpy client

from gaitstab_ros.extrinsics import quaternion_rpy

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

# Jazzy's tf2_msgs/msg/TFMessage (rosbags' Jazzy type store computes the same; see docs/ros2.md)
JAZZY_TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
UP_S = 60.0
LEGS = np.array([[-0.6, 0.1], [-0.65, -0.1]])  # base_link, inside the shipped ROI
# the laser where /tf_static puts it: mount at (-0.30, 0.08, 0.30) yaw pi, laser 0.10 m along the mount's x
# (backwards) and turned by -0.15 rad; the params file says (-0.25, 0, pi)
LASER_TRUE = (-0.40, 0.08, math.pi - 0.15)


def _transform(parent: str, child: str, xyz, rpy=None, q=None):
    from geometry_msgs.msg import TransformStamped

    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in xyz)
    q = quaternion_rpy(*rpy) if q is None else q
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in q)
    return t


def _static_publisher(c: RosClient):
    """A /tf_static publisher as tf2_ros' StaticTransformBroadcaster makes it (transient local, depth 1)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    return c.node.create_publisher(TFMessage, "/tf_static", qos)


def _diagnostics(c: RosClient, name: str, statuses: list):
    from diagnostic_msgs.msg import DiagnosticArray

    c.node.create_subscription(DiagnosticArray, "diagnostics",
                               lambda m: statuses.extend(s for s in m.status if s.name == name), 10)
    return lambda: {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}


def _scan(LaserScan, stamp: float):
    from gaitstab_ros.lab.legs.synthetic import raycast_circles

    s = raycast_circles(LEGS, 0.05, stamp=stamp, laser_xy=LASER_TRUE[:2], laser_yaw=LASER_TRUE[2])
    msg = LaserScan(angle_min=s.angle_min, angle_max=s.angle_max, angle_increment=s.angle_increment,
                    range_min=s.range_min, range_max=s.range_max, ranges=s.ranges.tolist())
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(stamp * 1e9)), 1_000_000_000)
    msg.header.frame_id = "laser"
    return msg


def test_leg_tracker_takes_the_laser_pose_from_latched_tf_static(ros_env):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from tf2_msgs.msg import TFMessage

    from gaitstab_msgs.msg import GaitState
    from gaitstab_nodes.qos import STATE_QOS

    statuses, states = [], []
    with RosClient("test_tf_static_legs") as c:
        # two publishers, as robot_state_publisher and a static_transform_publisher would be; both latched
        # before the node exists
        mount, laser = _static_publisher(c), _static_publisher(c)
        mount.publish(TFMessage(transforms=[_transform("base_link", "laser_mount", (-0.30, 0.08, 0.30),
                                                       (0.0, 0.0, math.pi))]))
        laser.publish(TFMessage(transforms=[
            _transform("base_link", "imu", (0.0, 0.0, 0.2), q=(0.0, 0.0, 1.0, 1.0)),  # not a unit quaternion
            _transform("base_link", "sonar", (math.nan, 0.0, 0.2), (0.0, 0.0, 0.0)),  # not finite
            _transform("laser_mount", "laser", (0.10, 0.0, 0.05), (0.0, 0.0, -0.15))]))
        values = _diagnostics(c, "leg_tracker: scans and tracks", statuses)
        c.node.create_subscription(GaitState, "gait_state", states.append, STATE_QOS)
        pub = c.node.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
        with node_process(ros_env, "--ros-args", "--params-file", str(PARAMS), "-p", "extrinsics_from_tf_static:=true",
                          "-p", "diagnostics_period:=0.25", module=LEG_TRACKER) as proc:
            c.spin_until(lambda: values().get("laser pose source", "").startswith("/tf_static"), UP_S,
                         "the laser pose taken from /tf_static", proc)
            v = values()
            assert v["laser pose source"] == "/tf_static (base_link -> laser_mount -> laser)", v
            assert v["laser pose (x [m], y [m], yaw [rad])"] == \
                f"{LASER_TRUE[0]:.3f}, {LASER_TRUE[1]:.3f}, {LASER_TRUE[2]:.3f}", v
            assert v["/tf_static messages"] == "2" and v["/tf_static transforms rejected"] == "2", v
            infos = [i for i in c.node.get_subscriptions_info_by_topic("/tf_static") if i.node_name == "leg_tracker"]
            assert [str(i.topic_type_hash) for i in infos] == [JAZZY_TFMESSAGE_HASH]
            assert [i.topic_type for i in infos] == ["tf2_msgs/msg/TFMessage"]
            c.spin_until(lambda: pub.get_subscription_count() > 0, UP_S, "the node's scan subscription", proc)
            t0 = time.time() + 2.0  # stamps ahead of the node clock: never late
            for k in range(20):
                pub.publish(_scan(LaserScan, t0 + 0.05 * k))
                c.executor.spin_once(timeout_sec=0.02)
            c.spin_until(lambda: len(states) >= 20, 30, "20 gait_states", proc)
        log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log
    last = states[-1]
    assert last.status == 0, last  # TRACKING
    got = np.array([[last.left.x, last.left.y], [last.right.x, last.right.y]])
    assert np.abs(got - LEGS).max() < 0.03, got  # with the parameters' pose: 0.18 m off
    assert "laser pose from /tf_static (base_link -> laser_mount -> laser): x -0.400 m, y 0.080 m, yaw 2.992 rad" \
        in log, log
    assert "differs from laser_x, laser_y, laser_yaw by 17.0 cm and 8.6 deg" in log, log
    rejected = [line for line in log.splitlines() if "/tf_static: transform rejected" in line]
    assert len(rejected) == 2 and "WARN" in rejected[0], log
    assert "base_link -> imu" in log and "not a unit quaternion" in log
    assert "base_link -> sonar" in log and "non-finite" in log


def test_com_estimator_uses_its_parameters_until_tf_static_has_the_camera(ros_env):
    from tf2_msgs.msg import TFMessage

    statuses = []
    with RosClient("test_tf_static_com") as c:
        values = _diagnostics(c, "com_estimator: inputs", statuses)
        with node_process(ros_env, "--ros-args", "--params-file", str(PARAMS.parent / "com_estimator.yaml"),
                          "-p", "extrinsics_from_tf_static:=true", "-p", "diagnostics_period:=0.25",
                          module="gaitstab_nodes.com_estimator_node") as proc:
            c.spin_until(lambda: values(), UP_S, "the com_estimator's diagnostics", proc)
            v = values()
            assert v["camera pose source"] == "parameters (waiting for /tf_static)", v
            assert v["camera pose (camera_position [m]; camera_rpy [rad])"] == \
                "0.150, 0.000, 1.050; 0.000, -0.060, 3.142", v
            # camera_link (x along the optical axis) and its optical frame, REP 103 (rpy -pi/2, 0, -pi/2)
            pub = _static_publisher(c)
            pub.publish(TFMessage(transforms=[
                _transform("base_link", "camera_link", (0.20, 0.01, 1.00), (0.0, -0.10, math.pi)),
                _transform("camera_link", "camera_color_optical_frame", (0.0, 0.0, 0.0),
                           (-math.pi / 2, 0.0, -math.pi / 2))]))
            c.spin_until(lambda: values().get("camera pose source", "").startswith("/tf_static"), 30,
                         "the camera pose taken from /tf_static", proc)
            v = values()
        log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log
    assert v["camera pose source"] == "/tf_static (base_link -> camera_link -> camera_color_optical_frame)", v
    pose = [float(x) for x in v["camera pose (camera_position [m]; camera_rpy [rad])"].replace(";", ",").split(",")]
    assert np.allclose(pose[:5], [0.20, 0.01, 1.00, 0.0, -0.10], atol=1e-3), v
    assert abs(abs(pose[5]) - math.pi) < 1e-3, v  # yaw pi (or -pi: the same)
    assert "camera pose from /tf_static (base_link -> camera_link -> camera_color_optical_frame)" in log, log
    assert "differs from camera_position, camera_rpy by 7.1 cm and 2.3 deg" in log, log
