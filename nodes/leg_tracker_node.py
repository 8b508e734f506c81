"""ROS 2 node ``leg_tracker``: laser scans in, both legs and the gait phase out.

Subscribes ``scan`` (sensor_msgs/LaserScan, sensor-data QoS); publishes ``gait_state`` (gaitstab_msgs/GaitState)
once per scan, stamped with that scan's stamp, in ``frame_id`` (base_link). All work is one call into the core
(:class:`gaitstab_ros.legs.tracker.LegTracker`); a scan that cannot be used, or any error while handling one,
gives a LOST gait_state, never a crash. Parameters: ``gaitstab_ros.legs.config.PARAMS``
(``config/leg_tracker.yaml``); a misspelt or out-of-range one stops start-up with a message (exit code 2).

Run: ``python -m gaitstab_nodes.leg_tracker_node --ros-args --params-file config/leg_tracker.yaml``
"""

from __future__ import annotations

import sys

import numpy as np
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
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.params import ParameterError


class LegTrackerNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        try:
            self.config = LegTrackerConfig.from_values(declare_parameters(self, PARAMS))
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        self.tracker = LegTracker(self.config, np.random.default_rng(self.config.seed))
        self.pub = self.create_publisher(GaitState, "gait_state", STATE_QOS)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
        self.scans = 0
        self.session_id = new_session_id()  # in every gait_state: consumers see a restart
        self.get_logger().info(
            f"tracking legs: {self.config.particles_per_mode} particles per leg and phase, laser at "
            f"({self.config.laser_x:.3f}, {self.config.laser_y:.3f}, yaw {self.config.laser_yaw:.3f}) in "
            f"{self.config.frame_id}; session {self.session_id}")

    def on_scan(self, msg: LaserScan) -> None:
        self.scans += 1
        try:
            out = gait_state_to_msg(self.tracker.step(laser_scan_from_msg(msg)), msg.header.stamp,
                                    self.config.frame_id, self.session_id)
        except Exception as exc:  # never die on input data: answer the scan with LOST
            self.get_logger().error(f"scan rejected: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
            out = gait_state_to_msg(GaitEstimate.lost(float("nan")), msg.header.stamp, self.config.frame_id,
                                    self.session_id)
        self.pub.publish(out)


def main(args=None) -> int:
    return run_node(LegTrackerNode, NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
