"""The /tf_static subscription of a node that takes a sensor's pose from the robot's static transforms.

``subscribe_tf_static(node, base_frame, sensor_frame, names, callback)`` imports ``tf2_msgs`` (only then: it is
built by ``make setup`` from ``msg_defs/tf2_msgs``), makes the core's :class:`TfStaticExtrinsics` for the chain
``base_frame -> sensor_frame`` and subscribes ``callback`` with tf2's static QoS. A missing message package or
an unusable frame name ends the node's start-up with a :class:`StartupError` naming the parameters
(``names``, e.g. ``"frame_id and laser_frame"``).
"""

from __future__ import annotations

from typing import Callable

from rclpy.node import Node

from gaitstab_nodes.qos import TF_STATIC_QOS
from gaitstab_nodes.runner import StartupError
from gaitstab_ros.extrinsics import ExtrinsicsError, TfStaticExtrinsics


def subscribe_tf_static(node: Node, base_frame: str, sensor_frame: str, names: str,
                        callback: Callable) -> TfStaticExtrinsics:
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError as exc:
        raise StartupError(f"extrinsics_from_tf_static needs the tf2_msgs messages ({exc}): run `make setup`, "
                           "which builds them (msg_defs/tf2_msgs)") from None
    try:
        extrinsics = TfStaticExtrinsics(base_frame, sensor_frame)
    except ExtrinsicsError as exc:
        raise StartupError(f"extrinsics_from_tf_static needs {names}: {exc}") from None
    node.create_subscription(TFMessage, "/tf_static", callback, TF_STATIC_QOS)
    return extrinsics
