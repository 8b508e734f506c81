"""ROS 2 node ``pose_detector``: colour images in, named upper-body keypoints out (MediaPipe Pose).

Subscribes ``camera/color/image_raw`` (sensor_msgs/Image rgb8 or bgr8, sensor-data QoS); publishes
``body_keypoints`` (gaitstab_msgs/BodyKeypoints) with the image's header (stamp and optical frame), the
project's keypoint names (``gaitstab_ros.com.keypoints``), pixels and confidences. When nobody is found it
publishes an empty keypoint list (``publish_empty``). Frames arriving while one is being processed queue in
the subscription (depth 5) and the oldest are dropped, so the detector never falls behind.

The node is optional: a robot that already runs an OpenPose wrapper publishes ``body_keypoints`` itself
(see docs/com.md). MediaPipe is an optional install (``requirements-detector.lock``); without it the node
exits with code 2 and the command that installs it.

Run: ``python -m gaitstab_nodes.pose_detector_node --ros-args --params-file config/pose_detector.yaml``
"""

from __future__ import annotations

import signal
import sys
from typing import Sequence

# SIGINT while the heavy imports below still run: a clean exit (rclpy.init installs its own handler later).
# Started by `gaitstab launch`, the launcher's start wrapper (gaitstab_ros/launch/child.py) has installed a
# handler that is safe inside C-level imports already: keep it.
# ruff: noqa: E402
if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, lambda *_: sys.exit(0))

from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image

from gaitstab_msgs.msg import BodyKeypoints
from gaitstab_nodes.convert import body_keypoints_to_msg, rgb_from_msg
from gaitstab_nodes.params import declare_parameters
from gaitstab_nodes.runner import Component, StartupError, run_nodes
from gaitstab_ros.com.config import DETECTOR_NODE_NAME, DETECTOR_PARAMS
from gaitstab_ros.com.keypoints import KEYPOINT_NAMES
from gaitstab_ros.com.mediapipe_backend import DetectorUnavailable, MediaPipeDetector
from gaitstab_ros.params import ParameterError


class PoseDetectorNode(Node):
    def __init__(self, cli_args: Sequence[str] = ()):
        super().__init__(DETECTOR_NODE_NAME, cli_args=list(cli_args) or None)
        try:
            v = declare_parameters(self, DETECTOR_PARAMS, cli_args=cli_args)
            self.detector = MediaPipeDetector(static_image_mode=v["static_image_mode"],
                                              min_detection_confidence=v["min_detection_confidence"],
                                              min_tracking_confidence=v["min_tracking_confidence"],
                                              smooth_landmarks=v["smooth_landmarks"])
        except (ParameterError, DetectorUnavailable) as exc:
            raise StartupError(str(exc)) from None
        self.publish_empty = v["publish_empty"]
        self.pub = self.create_publisher(BodyKeypoints, "body_keypoints", 10)
        self.create_subscription(Image, "camera/color/image_raw", self.on_image, qos_profile_sensor_data)
        self.frames = self.found = 0
        self.get_logger().info(f"MediaPipe Pose (model_complexity 1, "
                               f"{'static image' if v['static_image_mode'] else 'tracking'} mode) ready")

    def on_image(self, msg: Image) -> None:
        self.frames += 1
        try:
            rgb = rgb_from_msg(msg)
            result = self.detector.detect(rgb)
        except Exception as exc:  # noqa: BLE001 - never die on input data
            self.get_logger().warning(f"image rejected: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
            return
        if result is None:
            if self.publish_empty:
                self.pub.publish(body_keypoints_to_msg([], [], [], msg.width, msg.height, msg.header))
            return
        self.found += 1
        uv, conf = result
        self.pub.publish(body_keypoints_to_msg(KEYPOINT_NAMES, uv, conf, msg.width, msg.height, msg.header))

    def close(self) -> None:
        self.detector.close()


def _report(node: PoseDetectorNode) -> None:
    print(f"[{node.get_name()}] {node.frames} images, a person in {node.found}", file=sys.stderr, flush=True)
    node.close()


COMPONENT = Component(DETECTOR_NODE_NAME, PoseDetectorNode, on_exit=_report)


def main(args=None) -> int:
    return run_nodes([COMPONENT], args=args)


if __name__ == "__main__":
    sys.exit(main())
