"""The /tf_static subscription of a node that takes a sensor's pose from the robot's static transforms.

``subscribe_tf_static(node, base_frame, sensor_frame, names, callback)`` imports ``tf2_msgs`` (only then: it is
built by ``make setup`` from ``msg_defs/tf2_msgs``), makes the core's :class:`TfStaticExtrinsics` for the chain
``base_frame -> sensor_frame`` and subscribes ``callback`` with tf2's static QoS. A missing message package or
an unusable frame name ends the node's start-up with a :class:`StartupError` naming the parameters
(``names``, e.g. ``"frame_id and laser_frame"``). :class:`StaticPose` is what both nodes build on it: the
message handling, the WARNs and the pose's source for ``/diagnostics``; the node only applies the pose.
"""

from __future__ import annotations

from typing import Callable

from rclpy.node import Node

from gaitstab_nodes.convert import static_transforms_from_msg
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


class StaticPose:
    """A sensor pose taken from ``/tf_static`` for a node, with what its ``/diagnostics`` say about it.

    Each message is added to the core's :class:`TfStaticExtrinsics`; rejected transforms are WARNed, and once
    the chain ``base_frame -> sensor_frame`` resolves, ``apply(pose, chain)`` hands the pose to the node, which
    returns None when it took it or the reason it did not (after logging its own WARN). ``source`` says where
    the pose in use comes from. No message ever raises out of the callback.
    """

    def __init__(self, node: Node, base_frame: str, sensor_frame: str, names: str,
                 apply: Callable[[object, str], str | None]):
        self._log = node.get_logger()
        self._apply = apply
        self._taken: str | None = None  # the chain of the /tf_static pose in use, if any
        self.source = "parameters (waiting for /tf_static)"
        self.extrinsics = subscribe_tf_static(node, base_frame, sensor_frame, names, self.on_message)

    def diagnostic_values(self) -> list[tuple[str, str]]:
        return [("/tf_static messages", str(self.extrinsics.messages)),
                ("/tf_static transforms rejected", str(self.extrinsics.rejected))]

    def on_message(self, msg) -> None:
        try:
            update = self.extrinsics.add(static_transforms_from_msg(msg))
            for why in update.rejected:
                self._log.warning(f"/tf_static: transform rejected: {why}")
            if update.pose is None:
                if self.extrinsics.pose is None:
                    self.source = f"parameters (not on /tf_static yet: {update.problem})"
                return
            chain = self.extrinsics.chain
            problem = self._apply(update.pose, chain)
            if problem is not None:
                self.source = (f"/tf_static ({self._taken}); a newer pose was rejected: {problem}" if self._taken
                               else f"parameters (the /tf_static pose was rejected: {problem})")
                return
            self._taken = chain
            self.source = f"/tf_static ({chain})"
        except Exception as exc:  # noqa: BLE001 - never die on a /tf_static message
            self._log.warning(f"/tf_static message rejected: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
