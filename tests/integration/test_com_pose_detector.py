"""The pose_detector node over real DDS: a colour image in, BodyKeypoints out with the image's stamp and frame,
the project's keypoint names, both shoulders of a real photograph found. Skipped without MediaPipe."""

import os
import time

import numpy as np
import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.com.keypoints import KEYPOINT_NAMES
from gaitstab_ros.com.mediapipe_backend import INSTALL_HINT, mediapipe_available

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180),
              pytest.mark.skipif(not mediapipe_available(), reason=f"MediaPipe not installed ({INSTALL_HINT})")]


def _image_msg(Image, stamp_ns: int):
    import matplotlib
    from matplotlib import image as mpimg

    photo = mpimg.imread(os.path.join(matplotlib.get_data_path(), "sample_data", "grace_hopper.jpg"))
    canvas = np.zeros((600, 640, 3), np.uint8)
    canvas[:, 64:576] = photo
    bgr = np.ascontiguousarray(canvas[:, :, ::-1])
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = "camera_color_optical_frame"
    msg.height, msg.width, msg.encoding, msg.step = 600, 640, "bgr8", 640 * 3
    msg.data = bgr.tobytes()
    return msg


def test_detector_node_publishes_keypoints_with_the_image_stamp(ros_env):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    from gaitstab_msgs.msg import BodyKeypoints

    with node_process(ros_env, module="gaitstab_nodes.pose_detector_node", stop_timeout=15) as proc:
        ctx = Context()
        rclpy.init(args=[], context=ctx)
        try:
            node = Node("test_pose_client", context=ctx)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            got = []
            node.create_subscription(BodyKeypoints, "body_keypoints", got.append, 10)
            pub = node.create_publisher(Image, "camera/color/image_raw", qos_profile_sensor_data)
            deadline = time.monotonic() + 90
            stamp = 1_700_000_000_123_456_789
            while not got and time.monotonic() < deadline:
                if pub.get_subscription_count() > 0:
                    pub.publish(_image_msg(Image, stamp))
                ex.spin_once(timeout_sec=0.5)
            assert got, "no body_keypoints within 90 s"
            msg = got[0]
            assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(stamp, 1_000_000_000)
            assert msg.header.frame_id == "camera_color_optical_frame"
            assert (msg.image_width, msg.image_height) == (640, 600)
            kp = {k.name: k for k in msg.keypoints}
            assert tuple(k.name for k in msg.keypoints) == KEYPOINT_NAMES
            for side, u in (("left_shoulder", 455 + 64), ("right_shoulder", 95 + 64)):
                assert kp[side].confidence > 0.9 and abs(kp[side].u - u) < 45 and abs(kp[side].v - 426) < 45
        finally:
            rclpy.shutdown(context=ctx)
    assert proc.returncode == 0, proc.output()
