"""Doctor checks that need rclpy: RMW, message round trips, DDS discovery on loopback."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid

from gaitstab_ros.checks import CheckResult
from gaitstab_ros.launch.dds import profile_line

_TALKER = r"""
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
n = rclpy.create_node('gaitstab_doctor_talker')
p = n.create_publisher(String, sys.argv[1], 10)
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end and rclpy.ok():
    p.publish(String(data='doctor'))
    rclpy.spin_once(n, timeout_sec=0.05)
rclpy.shutdown()
"""


def check_rclpy() -> CheckResult:
    try:
        import rclpy
        from rclpy.context import Context

        ctx = Context()
        rclpy.init(args=[], context=ctx)
        rmw = rclpy.get_rmw_implementation_identifier()
        rclpy.shutdown(context=ctx)
        return CheckResult("rclpy and RMW load", True, f"RMW {rmw}")
    except Exception as exc:  # doctor reports, never raises
        return CheckResult("rclpy and RMW load", False, f"{type(exc).__name__}: {exc}")


def check_message_roundtrip() -> CheckResult:
    """Every gaitstab_msgs type imports and survives rclpy serialisation and rosbags decoding."""
    try:
        from gaitstab_ros.rostools.cdr import from_cdr, message_class, to_cdr
        from gaitstab_ros.bag.typestore import gaitstab_type_names, typestore

        store = typestore()
        names = gaitstab_type_names()
        for full in names:
            cls = message_class(full)
            msg = cls()
            data = to_cdr(msg)
            if from_cdr(data, full) != msg:
                return CheckResult("gaitstab_msgs round trip", False, f"{full} changed through rclpy")
            store.deserialize_cdr(data, full)  # rosbags reads rclpy's bytes
        return CheckResult("gaitstab_msgs round trip", True, f"{len(names)} types through rclpy and rosbags")
    except Exception as exc:
        return CheckResult("gaitstab_msgs round trip", False, f"{type(exc).__name__}: {exc}")


def check_dds_loopback(timeout: float = 15.0) -> CheckResult:
    """A publisher in another process and a subscriber here find each other over DDS."""
    try:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String
    except Exception as exc:
        return CheckResult("DDS pub/sub on loopback", False, f"rclpy unavailable: {exc}")
    topic = f"/gaitstab_doctor_{uuid.uuid4().hex[:8]}"
    talker = subprocess.Popen([sys.executable, "-c", _TALKER, topic, str(timeout)], env=dict(os.environ),
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    got: list[float] = []
    t0 = time.monotonic()
    try:
        node = rclpy.create_node("gaitstab_doctor_listener", context=ctx)
        node.create_subscription(String, topic, lambda m: got.append(time.monotonic()), 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        while not got and time.monotonic() - t0 < timeout and talker.poll() is None:
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        talker.terminate()
        try:
            _, err = talker.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            talker.kill()
            err = b""
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    if got:
        return CheckResult("DDS pub/sub on loopback", True,
                           f"matched in {got[0] - t0:.2f} s (ROS_DOMAIN_ID={domain}; {profile_line()})")
    why = (err or b"").decode(errors="replace").strip().splitlines()[-1:] or ["no message"]
    return CheckResult("DDS pub/sub on loopback", False, f"nothing received in {timeout:.0f} s: {why[0]}")


def ros_checks() -> list[CheckResult]:
    return [check_rclpy(), check_message_roundtrip(), check_dds_loopback()]
