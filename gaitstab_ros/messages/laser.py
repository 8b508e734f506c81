"""sensor_msgs/LaserScan fields -> :class:`~gaitstab_ros.types.LaserScanData` (the leg tracker's input)."""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitstab_ros.stamps import stamp_seconds
from gaitstab_ros.types import LaserScanData


def scan_from_msg(msg: Any) -> LaserScanData:
    """A sensor_msgs/LaserScan (rosbags or rclpy object) as :class:`LaserScanData`: stamp [s], angles [rad],
    ranges [m] as float32 with dropouts (NaN, inf, out of range) left in for the detector."""
    return LaserScanData(stamp=stamp_seconds(msg.header.stamp), angle_min=float(msg.angle_min),
                         angle_max=float(msg.angle_max), angle_increment=float(msg.angle_increment),
                         range_min=float(msg.range_min), range_max=float(msg.range_max),
                         ranges=np.asarray(msg.ranges, dtype=np.float32), frame_id=str(msg.header.frame_id))
