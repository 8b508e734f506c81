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
for ``roi_warn_after`` (the logic: :mod:`gaitstab_ros.legs.scan_health`; docs/legs.md).

Run: ``python -m gaitstab_nodes.leg_tracker_node --ros-args --params-file config/leg_tracker.yaml``
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

from gaitstab_msgs.msg import GaitState
from gaitstab_nodes.convert import gait_state_to_msg, laser_scan_from_msg, new_session_id
from gaitstab_nodes.params import declare_parameters
from gaitstab_nodes.qos import STATE_QOS
from gaitstab_nodes.runner import StartupError, run_node
from gaitstab_ros.legs.config import NODE_NAME, PARAMS, LegTrackerConfig
from gaitstab_ros.legs.estimate import GaitEstimate
from gaitstab_ros.legs.scan_health import ScanHealth, scan_problem
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.params import ParameterError
from gaitstab_ros.stamps import stamp_seconds


class LegTrackerNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        try:
            self.config = LegTrackerConfig.from_values(declare_parameters(self, PARAMS))
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        self.tracker = LegTracker(self.config, np.random.default_rng(self.config.seed))
        self.pub = self.create_publisher(GaitState, "gait_state", STATE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.health = ScanHealth(self.config.laser_frame, self.config.roi_warn_after,
                                 stale_after=self.config.max_time_gap, max_input_delay=self.config.max_input_delay)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
        self.create_timer(self.config.diagnostics_period, self.on_diagnostics)
        self.scans = 0
        self.session_id = new_session_id()  # in every gait_state: consumers see a restart
        self.get_logger().info(
            f"tracking legs: {self.config.particles_per_mode} particles per leg and phase, laser at "
            f"({self.config.laser_x:.3f}, {self.config.laser_y:.3f}, yaw {self.config.laser_yaw:.3f}) in "
            f"{self.config.frame_id}; session {self.session_id}")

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
        st = DiagnosticStatus(name=f"{self.get_name()}: scans and tracks", hardware_id="gaitstab",
                              level=bytes([int(r.level)]), message=r.message,
                              values=[KeyValue(key=k, value=v) for k, v in r.values])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    return run_node(LegTrackerNode, NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
