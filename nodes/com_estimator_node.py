"""ROS 2 node ``com_estimator``: body keypoints + aligned depth in, the user's CoM at the laser rate out.

Subscribes (relative names): ``body_keypoints`` (gaitstab_msgs/BodyKeypoints), ``camera/depth/image_raw``
(sensor_msgs/Image, 16UC1 millimetres or 32FC1 metres, registered to the colour image),
``camera/depth/camera_info`` (sensor_msgs/CameraInfo) - all with sensor-data QoS - and ``gait_state``
(gaitstab_msgs/GaitState, used only for its stamps). Publishes ``com_state`` (gaitstab_msgs/CenterOfMass):
exactly one per gait_state, with that gait_state's stamp, in ``base_frame``.

All logic is :class:`gaitstab_ros.com.pipeline.ComPipeline` (built by ``gaitstab_ros.com.config``); this
file only converts messages (``gaitstab_nodes.convert``) and never dies on input data: a message that
cannot be used is counted and logged (throttled). Parameters: ``gaitstab_ros.com.config.PARAMS``
(``config/com_estimator.yaml``); a bad one stops start-up with a message (exit code 2).

Publishes ``~/consumed`` (std_msgs/Header; reliable, transient local, keep last 100): one per camera message
(camera_info, depth image, body_keypoints) it has taken and fed to the pipeline, used or rejected as bad data,
after feeding it: the message's ``header.stamp`` and, in ``frame_id``, the resolved topic it came on. A lockstep
replay waits for these before it publishes the next scan (``config/replay.yaml``, ``ack``), so a gait_state can
never be served before a camera message that preceded it. Always on: about 7 us per message, no traffic when
nobody subscribes.

Publishes ``diagnostics`` (diagnostic_msgs/DiagnosticArray, status "com_estimator: inputs") every
``diagnostics_period``: per input stream (gait_state, depth images, body_keypoints) the inputs received, dropped
(gaps in their stamps) and late (older than ``max_input_delay`` on the node clock when the callback starts), as
counts and rates, and the pipeline's counters; WARN while a stream drops or is late more than once a second, or
stops (the logic: :mod:`gaitstab_ros.com.input_health`); its key-values also say where the camera pose comes from
("camera pose source") and what it is.

With ``extrinsics_from_tf_static`` (default false) it subscribes ``/tf_static`` (tf2_msgs/TFMessage, tf2's static
QoS) and takes the pose of ``camera_frame`` (the optical frame) in ``base_frame`` from the chain of static
transforms (:mod:`gaitstab_ros.extrinsics`) instead of ``camera_position``, ``camera_rpy``, which are used until it
is found: logged at INFO once per pose taken, a WARN when it differs from the parameters by more than 1 cm or
1 deg; a bad transform (non-finite, not a unit quaternion) is a WARN and changes nothing (docs/ros2.md).

Run: ``python -m gaitstab_nodes.com_estimator_node --ros-args --params-file config/com_estimator.yaml``
(without the leg tracker: ``-r gait_state:=/ground_truth/gait_state`` on a simulated bag).
"""

from __future__ import annotations

import math
import signal
import sys
from typing import Sequence

# SIGINT while the heavy imports below still run: a clean exit (rclpy.init installs its own handler later).
# Started by `gaitstab launch`, the launcher's start wrapper (gaitstab_ros/launch/child.py) has installed a
# handler that is safe inside C-level imports already: keep it.
# ruff: noqa: E402
if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, lambda *_: sys.exit(0))

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from gaitstab_msgs.msg import BodyKeypoints, CenterOfMass, GaitState
from gaitstab_nodes.convert import center_of_mass_to_msg, new_session_id, stamp_ns
from gaitstab_nodes.params import declare_config
from gaitstab_nodes.qos import ACK_QOS, STATE_QOS
from gaitstab_nodes.runner import Component, StartupError, run_nodes
from gaitstab_nodes.tf_static import StaticPose
from gaitstab_ros.com.config import NODE_NAME, PARAMS, ComEstimatorConfig, build_pipeline
from gaitstab_ros.com.input_health import ComInputHealth
from gaitstab_ros.com.transforms import CameraExtrinsics
from gaitstab_ros.com.types import ComEstimate, ComStatus
from gaitstab_ros.extrinsics import WARN_ANGLE, WARN_DISTANCE, camera_body_pose, camera_pose_difference
from gaitstab_ros.messages.camera import CameraInput, feed
from gaitstab_ros.params import ParameterError
from gaitstab_ros.stamps import stamp_seconds

_LOG_EVERY = 2000  # estimates between counter summaries in the log (50 s at 40 Hz)
_BY_NAME = {s.name: s for s in PARAMS}


class ComEstimatorNode(Node):
    def __init__(self, cli_args: Sequence[str] = ()):
        super().__init__(NODE_NAME, cli_args=list(cli_args) or None)
        try:
            # the pipeline's parameters and the node's own (extrinsics_from_tf_static, camera_frame), validated by
            # their specs and the rules between them (ComEstimatorConfig's checks); all read-only
            self.config = declare_config(self, ComEstimatorConfig, cli_args=cli_args)
            self.values = self.config.as_dict()  # the same values by name (arrays as lists)
            self.pipeline = build_pipeline(self.config)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        self.frame_id = self.values["base_frame"]
        self.session_id = new_session_id()  # in every com_state: consumers see a restart
        self.pub = self.create_publisher(CenterOfMass, "com_state", STATE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.health = ComInputHealth(self.values["max_input_delay"], stale_after=self.values["prediction_horizon"])
        self.consumed_pub = self.create_publisher(Header, "~/consumed", ACK_QOS)
        # camera subscriptions first: when several callbacks are ready at once, rclpy serves them in this order,
        # so a detection is fused before the gait_state that follows it (usually: the wait set may report the
        # gait_state alone; a lockstep replay therefore waits for ~/consumed)
        self._topic_of = {  # input -> its resolved topic name (remaps applied), the frame_id of its acks
            kind: self.create_subscription(cls, topic, cb, qos_profile_sensor_data).topic_name
            for kind, cls, topic, cb in ((CameraInput.CAMERA_INFO, CameraInfo, "camera/depth/camera_info",
                                          self.on_camera_info),
                                         (CameraInput.DEPTH, Image, "camera/depth/image_raw", self.on_depth),
                                         (CameraInput.KEYPOINTS, BodyKeypoints, "body_keypoints", self.on_keypoints))}
        self.create_subscription(GaitState, "gait_state", self.on_gait_state, STATE_QOS)
        self.create_timer(self.values["diagnostics_period"], self.on_diagnostics)
        self.tf_pose: StaticPose | None = None  # the camera pose from /tf_static, when asked for
        if self.values["extrinsics_from_tf_static"]:
            self.tf_pose = StaticPose(self, self.frame_id, self.values["camera_frame"], "base_frame and camera_frame",
                                      self._apply_tf_pose)
        v = self.values
        self.get_logger().info(
            f"CoM UKF '{v['motion_model']}' (sigma_v {v['sigma_v']} m/s, sigma_omega {v['sigma_omega']} rad/s, "
            f"obs sigma {v['obs_sigma']} m); camera at {v['camera_position']} m, rpy {v['camera_rpy']} rad in "
            f"{self.frame_id}; predicting through camera gaps up to {v['prediction_horizon']} s (then STALE); "
            f"session {self.session_id}")
        if self.tf_pose is not None:
            self.get_logger().info(
                f"extrinsics_from_tf_static: waiting for {self.frame_id} -> {v['camera_frame']} on /tf_static; the "
                "camera pose of the parameters is used until then")

    # -- camera pose from /tf_static -------------------------------------------------------------------
    def _apply_tf_pose(self, pose, chain: str) -> str | None:
        """Measure with the camera pose of ``pose`` (a /tf_static chain) from the next frame on; None when taken,
        else why not (StaticPose)."""
        log = self.get_logger()
        old = self.pipeline.measurer.extrinsics
        try:
            position, rpy = camera_body_pose(pose)
            position = _BY_NAME["camera_position"].validate(list(position))  # the parameters' ranges
            rpy = _BY_NAME["camera_rpy"].validate(list(rpy))
        except ParameterError as exc:
            log.warning(f"/tf_static: the camera pose {chain} ({pose.describe()}) is not used: {exc}")
            return str(exc)
        self.pipeline.measurer.extrinsics = CameraExtrinsics(tuple(position), tuple(rpy))
        log.info(f"camera pose from /tf_static ({chain}): camera_position [{position[0]:.3f}, {position[1]:.3f}, "
                 f"{position[2]:.3f}] m, camera_rpy [{rpy[0]:.3f}, {rpy[1]:.3f}, {rpy[2]:.3f}] rad (of the body "
                 f"frame; optical frame {pose.describe()}); it was {list(old.position)}, {list(old.rpy)}")
        p = self.values
        d, a = camera_pose_difference(position, rpy, p["camera_position"], p["camera_rpy"])
        if d > WARN_DISTANCE or a > WARN_ANGLE:
            log.warning(f"the camera pose on /tf_static differs from camera_position, camera_rpy by {100 * d:.1f} "
                        f"cm and {math.degrees(a):.1f} deg: the parameters are wrong for this robot (or its URDF "
                        "is); the /tf_static pose is used")
        return None

    def _now(self) -> float:
        """The node clock [s] (simulated time under replay)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _timed(self, stream: str, msg) -> None:
        """Count one input's timing (at the start of its callback: its delay is what it waited for)."""
        try:
            self.health.update(stream, stamp_seconds(msg.header.stamp), self._now())
        except Exception as exc:  # noqa: BLE001 - diagnostics must not take the estimator down
            self._warn(f"{stream} timing", exc)

    def _warn(self, what: str, exc: Exception) -> None:
        self.get_logger().warning(f"{what} rejected: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)

    def on_camera_info(self, msg: CameraInfo) -> None:
        self._feed(CameraInput.CAMERA_INFO, msg)

    def on_depth(self, msg: Image) -> None:
        self._timed("depth images", msg)
        self._feed(CameraInput.DEPTH, msg)

    def on_keypoints(self, msg: BodyKeypoints) -> None:
        self._timed("body_keypoints", msg)
        self._feed(CameraInput.KEYPOINTS, msg)

    _FED_WHAT = {CameraInput.CAMERA_INFO: "camera_info", CameraInput.DEPTH: "depth image",
                 CameraInput.KEYPOINTS: "body_keypoints"}  # how the log names each input

    def _feed(self, kind: CameraInput, msg) -> None:
        """One camera message into the pipeline (:func:`gaitstab_ros.messages.camera.feed`, the offline tools'
        path too), then acknowledged on ``~/consumed``; a malformed one (counted by the feed) or anything else that
        goes wrong is logged, throttled, and acknowledged all the same (it was consumed)."""
        try:
            error = feed(self.pipeline, kind, msg).error
        except Exception as exc:  # noqa: BLE001 - last resort: never die on input data (counted as bad input)
            self.pipeline.bad_input()
            error = exc
        if error is not None:
            self._warn(self._FED_WHAT[kind], error)
        self._acknowledge(kind, msg)

    def _acknowledge(self, kind: CameraInput, msg) -> None:
        """``~/consumed``: the consumed message's stamp, and in frame_id the topic it came on."""
        self.consumed_pub.publish(Header(stamp=msg.header.stamp, frame_id=self._topic_of[kind]))

    def on_gait_state(self, msg: GaitState) -> None:
        self._timed("gait_state", msg)
        try:
            est = self.pipeline.estimate(stamp_ns(msg.header.stamp))
        except Exception as exc:  # noqa: BLE001 - still answer this stamp
            self._warn("gait_state", exc)
            est = ComEstimate(stamp_ns(msg.header.stamp), *([float("nan")] * 4), [float("nan")] * 16, False,
                              float("inf"), ComStatus.STALE)
        self.pub.publish(center_of_mass_to_msg(est, msg.header.stamp, self.frame_id, self.session_id))
        c = self.pipeline.counters
        if c.estimates % _LOG_EVERY == 0:
            self.get_logger().info(f"counters: {c.as_dict()}")

    def on_diagnostics(self) -> None:
        try:
            r = self.health.report(self._now(), self.pipeline.counters.as_dict())
        except Exception as exc:  # noqa: BLE001
            self._warn("diagnostics", exc)
            return
        ext = self.pipeline.measurer.extrinsics
        values = [*r.values, ("camera pose source", "parameters" if self.tf_pose is None else self.tf_pose.source),
                  ("camera pose (camera_position [m]; camera_rpy [rad])",
                   "{:.3f}, {:.3f}, {:.3f}; {:.3f}, {:.3f}, {:.3f}".format(*ext.position, *ext.rpy))]
        if self.tf_pose is not None:
            values += self.tf_pose.diagnostic_values()
        st = DiagnosticStatus(name=f"{self.get_name()}: inputs", hardware_id="gaitstab", level=bytes([int(r.level)]),
                              message=r.message, values=[KeyValue(key=k, value=v) for k, v in values])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def _report(node: ComEstimatorNode) -> None:
    print(f"[{node.get_name()}] counters at exit: {node.pipeline.counters.as_dict()}", file=sys.stderr, flush=True)


COMPONENT = Component(NODE_NAME, ComEstimatorNode, on_exit=_report)


def main(args=None) -> int:
    return run_nodes([COMPONENT], args=args)


if __name__ == "__main__":
    sys.exit(main())
