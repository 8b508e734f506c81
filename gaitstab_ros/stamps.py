"""``builtin_interfaces/Time`` fields (rclpy or rosbags messages, duck-typed) as numbers: one place for both."""

from __future__ import annotations

from typing import Any


def stamp_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds (exact: for matching messages by stamp)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_seconds(stamp: Any) -> float:
    """``builtin_interfaces/Time`` -> seconds (float)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)
