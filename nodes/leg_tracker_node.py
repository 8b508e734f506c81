"""ROS 2 node ``leg_tracker``: laser scans in, both legs and the gait phase out.

Subscribes ``scan`` (sensor_msgs/LaserScan, sensor-data QoS); publishes ``gait_state`` (gaitstab_msgs/GaitState)
once per scan, stamped with that scan's stamp, in ``frame_id`` (base_link). All work is one call into the core
(:class:`gaitstab_ros.legs.tracker.LegTracker`); a scan that cannot be used, or any error while handling one,
gives a LOST gait_state, never a crash. Parameters: ``gaitstab_ros.legs.config.PARAMS``
(``config/leg_tracker.yaml``); a misspelt or out-of-range one stops start-up with a message (exit code 2).

Publishes ``diagnostics`` (diagnostic_msgs/DiagnosticArray, status "leg_tracker: scans and tracks") every
``diagnostics_period``: WARN with what to fix when scans are invalid, come in another frame than
``laser_frame``, stop, are dropped (gaps in their stamps) or late (older than ``max_input_delay`` on the node
clock when the callback starts), or when leg candidates are seen outside the region of interest but none inside
for ``roi_warn_after`` (the logic: :mod:`gaitstab_ros.legs.scan_health`; docs/legs.md). Its key-values also say
where the laser pose comes from ("laser pose source") and what it is.

With ``extrinsics_from_tf_static`` (default false) it subscribes ``/tf_static`` (tf2_msgs/TFMessage, tf2's static
QoS) and takes the laser's pose in ``frame_id`` from the chain of static transforms to ``laser_frame``
(:mod:`gaitstab_ros.extrinsics`) instead of ``laser_x``, ``laser_y``, ``laser_yaw``, which are used until it is
found: logged at INFO once per pose taken, a WARN when it differs from the parameters by more than 1 cm or
1 deg; a bad transform (non-finite, not a unit quaternion) or a tilted laser is a WARN and changes nothing.
Taking a new pose restarts the tracks (docs/ros2.md).

Run: ``python -m gaitstab_nodes.leg_tracker_node --ros-args --params-file config/leg_tracker.yaml``
"""

from __future__ import annotations

import math
import sys
from typing import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

from gaitstab_msgs.msg import GaitState
from gaitstab_nodes.convert import gait_state_to_msg, laser_scan_from_msg, new_session_id
from gaitstab_nodes.params import declare_config
from gaitstab_nodes.qos import STATE_QOS
from gaitstab_nodes.runner import Component, StartupError, run_nodes
from gaitstab_nodes.tf_static import StaticPose
from gaitstab_ros.extrinsics import (WARN_ANGLE, WARN_DISTANCE, ExtrinsicsError, laser_pose_difference,
                                     planar_laser_pose)
from gaitstab_ros.legs.config import NODE_NAME, LegTrackerConfig
from gaitstab_ros.legs.estimate import GaitEstimate
from gaitstab_ros.legs.scan_health import ScanHealth, scan_problem
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.params import ParameterError
from gaitstab_ros.stamps import stamp_seconds


class LegTrackerNode(Node):
    def __init__(self, cli_args: Sequence[str] = ()):
        super().__init__(NODE_NAME, cli_args=list(cli_args) or None)
        try:
            # the tracker's parameters and the node's own (extrinsics_from_tf_static), validated by their specs and
            # the rules between them (LegTrackerConfig's checks); all read-only
            self.config = declare_config(self, LegTrackerConfig, cli_args=cli_args)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        self.params_laser_pose = (self.config.laser_x, self.config.laser_y, self.config.laser_yaw)
        self.rng = np.random.default_rng(self.config.seed)
        self.tracker = LegTracker(self.config, self.rng)
        self.pub = self.create_publisher(GaitState, "gait_state", STATE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.health = ScanHealth(self.config.laser_frame, self.config.roi_warn_after,
                                 stale_after=self.config.max_time_gap, max_input_delay=self.config.max_input_delay)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
        self.create_timer(self.config.diagnostics_period, self.on_diagnostics)
        self.scans = 0
        self.session_id = new_session_id()  # in every gait_state: consumers see a restart
        self.tf_pose: StaticPose | None = None  # the laser pose from /tf_static, when asked for
        if self.config.extrinsics_from_tf_static:
            self.tf_pose = StaticPose(self, self.config.frame_id, self.config.laser_frame, "frame_id and laser_frame",
                                      self._apply_tf_pose)
        self.get_logger().info(
            f"tracking legs: {self.config.particles_per_mode} particles per leg and phase, laser at "
            f"({self.config.laser_x:.3f}, {self.config.laser_y:.3f}, yaw {self.config.laser_yaw:.3f}) in "
            f"{self.config.frame_id}; session {self.session_id}")
        if self.tf_pose is not None:
            self.get_logger().info(
                f"extrinsics_from_tf_static: waiting for {self.config.frame_id} -> {self.config.laser_frame} on "
                "/tf_static; the laser pose of the parameters is used until then")

    # -- laser pose from /tf_static --------------------------------------------------------------------
    def _apply_tf_pose(self, pose, chain: str) -> str | None:
        """Track with the laser pose of ``pose`` (a /tf_static chain) from the next scan on; None when taken, else why
        not (StaticPose)."""
        log = self.get_logger()
        try:
            x, y, yaw = planar_laser_pose(pose)
            config = self.config.replace(laser_x=x, laser_y=y, laser_yaw=yaw)  # validated as parameters
        except (ExtrinsicsError, ParameterError) as exc:
            log.warning(f"/tf_static: the laser pose {chain} ({pose.describe()}) is not used: {exc}; "
                        f"keeping ({self.config.laser_x:.3f}, {self.config.laser_y:.3f}, yaw "
                        f"{self.config.laser_yaw:.3f})")
            return str(exc)
        self._use_config(config)
        log.info(f"laser pose from /tf_static ({chain}): x {x:.3f} m, y {y:.3f} m, yaw {yaw:.3f} rad (full "
                 f"pose {pose.describe()}); the parameters had ({self.params_laser_pose[0]:.3f}, "
                 f"{self.params_laser_pose[1]:.3f}, yaw {self.params_laser_pose[2]:.3f}); tracks restart")
        d, a = laser_pose_difference((x, y, yaw), self.params_laser_pose)
        if d > WARN_DISTANCE or a > WARN_ANGLE:
            log.warning(f"the laser pose on /tf_static differs from laser_x, laser_y, laser_yaw by {100 * d:.1f} "
                        f"cm and {math.degrees(a):.1f} deg: the parameters are wrong for this robot (or its URDF "
                        "is); the /tf_static pose is used")
        return None

    def _use_config(self, config: LegTrackerConfig) -> None:
        """Track with ``config`` (another laser pose) from the next scan on: a fresh tracker on the same random
        stream, with the restart counts so far."""
        restarts = self.tracker.resets
        self.config = config
        self.tracker = LegTracker(config, self.rng)
        self.tracker.resets.update(restarts)

    def _now(self) -> float:
        """The node clock [s] (simulated time under replay)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_scan(self, msg: LaserScan) -> None:
        arrived = self._now()  # before any work: the scan's delay is what it waited for, not what it cost
        self.scans += 1
        problem = None
        try:
            scan = laser_scan_from_msg(msg)
            problem = scan_problem(scan)
            est = self.tracker.step(scan)
            out = gait_state_to_msg(est, msg.header.stamp, self.config.frame_id, self.session_id)
        except Exception as exc:  # never die on input data: answer the scan with LOST
            self.get_logger().error(f"scan rejected: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
            est = GaitEstimate.lost(float("nan"))
            out = gait_state_to_msg(est, msg.header.stamp, self.config.frame_id, self.session_id)
            problem = problem or "error while tracking"
            scan = None
        self.pub.publish(out)
        try:
            self._count(msg, scan, problem, est, arrived)
        except Exception as exc:  # diagnostics must not take the tracker down either
            self.get_logger().error(f"diagnostics failed: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)

    def _count(self, msg: LaserScan, scan, problem: str | None, est: GaitEstimate, arrived: float) -> None:
        """Feed one scan's outcome to the health counters (a cheap outside-ROI count now and then); ``arrived``:
        the node clock when its callback started."""
        det = self.tracker.last_detections
        inside = len(det) if problem is None and det is not None and det.valid else 0
        outside = None
        if problem is None and self.health.wants_outside_count(inside):
            outside = self.tracker.detector.count_outside_roi(scan)
        self.health.update(self._now(), str(msg.header.frame_id), problem, inside, outside, est.status,
                           self.tracker.resets, stamp=stamp_seconds(msg.header.stamp), arrived=arrived,
                           period=float(msg.scan_time))

    def on_diagnostics(self) -> None:
        r = self.health.report(self._now())
        values = [*r.values, ("laser pose source", "parameters" if self.tf_pose is None else self.tf_pose.source),
                  ("laser pose (x [m], y [m], yaw [rad])",
                   f"{self.config.laser_x:.3f}, {self.config.laser_y:.3f}, {self.config.laser_yaw:.3f}")]
        if self.tf_pose is not None:
            values += self.tf_pose.diagnostic_values()
        st = DiagnosticStatus(name=f"{self.get_name()}: scans and tracks", hardware_id="gaitstab",
                              level=bytes([int(r.level)]), message=r.message,
                              values=[KeyValue(key=k, value=v) for k, v in values])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


COMPONENT = Component(NODE_NAME, LegTrackerNode)


def main(args=None) -> int:
    return run_nodes([COMPONENT], args=args)


if __name__ == "__main__":
    sys.exit(main())
