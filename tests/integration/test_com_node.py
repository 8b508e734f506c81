"""The com_estimator node over real DDS (isolated ROS_DOMAIN_ID): replayed in lockstep on a simulated bag it
publishes exactly one com_state per gait_state, with the same stamp, and acknowledges every camera message on
``~/consumed``; bad parameters stop it with a message; SIGINT ends it cleanly.

Without the leg tracker the gait clock is the simulator's ``/ground_truth/gait_state``, remapped on the node
(``-r gait_state:=/ground_truth/gait_state``), since the replay tool publishes bag topics under their own names.
"""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.bag import BagReader

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
COM_ESTIMATOR = "gaitstab_nodes.com_estimator_node"
NODE = [sys.executable, "-m", COM_ESTIMATOR]
CONTRACT = """
replay:
  timeout: 2.0
  discovery_timeout: 30.0
  inputs:
    - topic: /ground_truth/gait_state
      expect: {/com_state: 1}
    - topic: /camera/depth/camera_info
      ack: /com_estimator/consumed
    - topic: /camera/depth/image_raw
      ack: /com_estimator/consumed
    - topic: /body_keypoints
      ack: /com_estimator/consumed
  outputs:
    - {topic: /com_state, type: gaitstab_msgs/msg/CenterOfMass}
"""


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory) -> Path:
    """Four seconds of one simulated subject (the simulator's own CLI)."""
    out = tmp_path_factory.mktemp("sim")
    res = subprocess.run(GAITSTAB + ["simulate", "--subjects", "1", "--duration", "4", "--seed", "5", "--out",
                                     str(out), "--quiet"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    bags = sorted(p.parent for p in out.rglob("metadata.yaml"))
    assert len(bags) == 1
    return bags[0]


def _start(env, *extra, ready=None) -> NodeProcess:
    return node_process(env, "--ros-args", "-p", "use_sim_time:=true", "-r", "gait_state:=/ground_truth/gait_state",
                        "--params-file", str(ROOT / "config" / "com_estimator.yaml"), *extra, module=COM_ESTIMATOR,
                        ready=ready)


def test_one_com_state_per_gait_state_in_lockstep(ros_env, sim_bag, tmp_path):
    contract = tmp_path / "contract.yaml"
    contract.write_text(CONTRACT)
    with _start(ros_env) as node:
        res = subprocess.run(GAITSTAB + ["replay", str(sim_bag), "--out", str(tmp_path / "out"), "--mode", "lockstep",
                                         "--contract", str(contract), "--summary-json", str(tmp_path / "s.json")],
                             env=ros_env, capture_output=True, text=True, timeout=180)
    rc, log = node.returncode, node.output()
    assert res.returncode == 0, res.stdout + res.stderr + log
    assert rc == 0, log                                   # SIGINT: clean exit
    with BagReader(sim_bag) as b:
        gait = [(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in b.decoded(["/ground_truth/gait_state"])]
    with BagReader(tmp_path / "out") as b:
        outs = [m for _, m in b.decoded(["/com_state"])]
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["timeouts"] == 0 and summary["messages_out"] == {"/com_state": len(gait)}
    # every camera message acknowledged on ~/consumed, by its topic and stamp, before the next gait_state went out
    assert summary["messages_in"]["/camera/depth/image_raw"] > 0 and summary["inputs_not_acknowledged"] == 0
    assert summary["unexpected_acks"] == {}, summary
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in outs] == gait
    assert all(m.header.frame_id == "base_link" for m in outs)
    ok = [m for m in outs if m.status == 0]
    assert len(ok) > 0.5 * len(outs), "the node fused (almost) no camera data"
    for m in ok:
        assert math.isfinite(m.x) and -1.5 < m.x < 0.0 and abs(m.y) < 0.8
        assert m.time_since_measurement <= 1.0 + 1e-9 and len(m.covariance) == 16  # the prediction horizon
    assert any(m.measured for m in ok) and not all(m.measured for m in outs)


def test_bad_parameter_stops_the_node_with_a_message(ros_env):
    proc = subprocess.run(NODE + ["--ros-args", "-p", "motion_model:=bicycle"], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert "motion_model" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("when", ["starting", "running"])
def test_sigint_exits_zero(ros_env, when):
    with _start(ros_env, ready="CoM UKF" if when == "running" else None) as node:  # the start-up log line
        if when == "starting":
            time.sleep(0.5)  # SIGINT half a second into the start-up
    rc, log = node.returncode, node.output()
    assert rc == 0, log
    assert "Traceback" not in log


def test_diagnostics_count_dropped_and_late_inputs(ros_env):
    """gait_state with gaps in its stamps and stamps 2 s in the past, depth images on time: the node's
    /diagnostics count them per stream (counts and rates) and WARN while they last."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image
    from test_leg_tracker_node import RosClient  # same folder: the in-process rclpy client

    from gaitstab_msgs.msg import GaitState
    from gaitstab_nodes.qos import STATE_QOS

    statuses = []
    with node_process(ros_env, "--ros-args", "--params-file", str(ROOT / "config" / "com_estimator.yaml"),
                      "-p", "diagnostics_period:=0.25", module=COM_ESTIMATOR) as proc:
        with RosClient("test_com_diagnostics") as c:
            c.node.create_subscription(DiagnosticArray, "diagnostics",
                                       lambda m: statuses.extend((time.monotonic(), s) for s in m.status
                                                                 if s.name == "com_estimator: inputs"), 10)
            gait_pub = c.node.create_publisher(GaitState, "gait_state", STATE_QOS)
            depth_pub = c.node.create_publisher(Image, "camera/depth/image_raw", qos_profile_sensor_data)
            c.spin_until(lambda: gait_pub.get_subscription_count() > 0 and depth_pub.get_subscription_count() > 0
                         and statuses, 60, "the node's subscriptions and first diagnostics", proc)
            values = lambda: {kv.key: kv.value for kv in statuses[-1][1].values}  # noqa: E731

            def send(stamps, late_by=0.0):
                start = time.monotonic()
                for k, s in enumerate(stamps):
                    c.spin_until(lambda: time.monotonic() >= start + 0.025 * k, 5, "the next message's time")
                    g = GaitState()
                    g.header.stamp.sec, g.header.stamp.nanosec = divmod(int((s - late_by) * 1e9), 1_000_000_000)
                    gait_pub.publish(g)
                    d = Image(height=2, width=2, encoding="16UC1", step=4, data=[0] * 8)
                    d.header.stamp = g.header.stamp
                    depth_pub.publish(d)

            t0 = time.time() + 1.0  # ahead of the clock: never late
            send([t0 + 0.025 * k for k in range(40)])
            c.spin_until(lambda: values()["gait_state received"] == "40", 20, "40 gait_state counted", proc)
            v = values()
            assert v["gait_state dropped"] == "0" and v["gait_state late"] == "0", v
            t_bad = time.monotonic()
            # 20 more of the chain with every other one missing (19 dropped), then 10 stamped 2 s in the past
            send([t0 + 0.025 * k for k in range(41, 80, 2)])
            send([time.time() + 0.025 * k for k in range(10)], late_by=2.0)
            c.spin_until(lambda: values()["gait_state late"] == "10" and values()["gait_state received"] == "70", 20,
                         "the late gait_state counted", proc)
            v = values()
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log
    assert v["gait_state dropped"] == "20", v  # 19 in the chain, and the one between it and the first 40
    assert v["depth images dropped"] == "20" and v["depth images late"] == "10", v
    assert v["gait_state period [s]"] == "0.0250" and float(v["gait_state delay (last) [s]"]) > 1.9
    warns = [s.message for at, s in statuses if at > t_bad and s.level == DiagnosticStatus.WARN]
    assert any("gait_state dropped" in m for m in warns) and any("gait_state late" in m for m in warns), warns
    assert all(s.level != DiagnosticStatus.ERROR and s.hardware_id == "gaitstab" for _, s in statuses)
