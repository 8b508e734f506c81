"""scripts/controller_example.py: brakes on FALL_RISK, slows on UNKNOWN and on a silent predictor."""

import sys
import time
from pathlib import Path

import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]
SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "controller_example.py"


def test_controller_reacts_to_states_and_silence(ros_env):
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float32

    from gaitstab_msgs.msg import FallRisk

    with node_process(ros_env, sys.executable, SCRIPT) as proc:
        ctx = Context()
        rclpy.init(args=[], context=ctx)
        node = rclpy.create_node("fake_predictor", context=ctx)
        pub = node.create_publisher(FallRisk, "/fall_risk", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                                                        deadline=Duration(seconds=0.2)))
        limits = []
        sub = node.create_subscription(Float32, "/speed_limit", lambda m: limits.append(round(m.data, 3)), 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def spin_until(cond, timeout, publish_state=None):
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                if publish_state is not None:
                    pub.publish(FallRisk(state=publish_state, probability=0.5))
                ex.spin_once(timeout_sec=0.05)
            return cond()

        try:
            assert spin_until(lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0, 30)
            assert spin_until(lambda: limits and limits[-1] == 1.0, 10, FallRisk.SAFE)
            assert spin_until(lambda: limits[-1] == 0.3, 10, FallRisk.UNKNOWN)
            assert spin_until(lambda: limits[-1] == 0.0, 10, FallRisk.FALL_RISK)
            # UNKNOWN after an alarm keeps the brake on: never faster without a fresh SAFE
            spin_until(lambda: False, 0.5, FallRisk.UNKNOWN)
            assert limits[-1] == 0.0
            assert spin_until(lambda: limits[-1] == 1.0, 10, FallRisk.SAFE)
            # the predictor goes silent: the deadline is missed and the limit drops
            assert spin_until(lambda: limits[-1] == 0.3, 5)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)
    out = proc.output()
    assert "deadline missed" in out
