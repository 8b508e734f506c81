"""Raw CDR bytes (as stored in bags) to rclpy message objects and back.

The bytes of ``rclpy.serialization.serialize_message`` are the same CDR that rosbags reads and writes,
so a bag's payload can be published as is and a received message recorded as is.
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from typing import Any

from rclpy.serialization import deserialize_message, serialize_message

from gaitstab_ros.stamps import stamp_ns as stamp_of


@lru_cache(maxsize=None)
def message_class(msgtype: str) -> type:
    """``sensor_msgs/msg/LaserScan`` → the rclpy class. Raises ValueError for an unknown type."""
    parts = msgtype.split("/")
    if len(parts) == 2:  # ROS 1 style pkg/Type
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"not a message type name: {msgtype!r}")
    pkg, kind, name = parts
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {msgtype} is not installed for rclpy ({exc})") from None


def from_cdr(data: bytes, msgtype: str) -> Any:
    """Decode CDR bytes into an rclpy message."""
    return deserialize_message(data, message_class(msgtype))


def to_cdr(msg: Any) -> bytes:
    """Encode an rclpy message as CDR bytes."""
    return serialize_message(msg)


def type_name(msg_or_class: Any) -> str:
    """The full type name (``pkg/msg/Type``) of an rclpy message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    module = cls.__module__.split(".")  # e.g. sensor_msgs.msg._laser_scan
    return f"{module[0]}/{module[1]}/{cls.__name__}"


def stamp_ns(msg: Any) -> int | None:
    """``header.stamp`` in nanoseconds, or None for a message without a header."""
    header = getattr(msg, "header", None)
    return None if header is None else stamp_of(header.stamp)
