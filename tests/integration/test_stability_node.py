"""The stability_predictor node over DDS: warm-up, decisions, staleness, a corrupt model at start, no torch."""

import math
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
import torch

from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.stability.artifact import save_bundle
from gaitstab_ros.stability.features import N_FEATURES, Standardizer
from gaitstab_ros.stability.model import ModelConfig, build_model

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]


def _forced_bundle(folder, p_fall: float):
    """A tiny model whose output is P(Fall Risk) = p_fall whatever the input (head weights zeroed)."""
    cfg = ModelConfig(hidden=8)
    torch.manual_seed(0)
    m = build_model(cfg).eval()
    with torch.no_grad():
        m.head.weight.zero_()
        logit = float(np.log(p_fall / (1 - p_fall)))
        m.head.bias.copy_(torch.tensor([0.0, logit]))
    save_bundle(folder, "forced", m, cfg, Standardizer(np.zeros(N_FEATURES), np.ones(N_FEATURES)), 20)
    return folder / "forced.json"


class Harness:
    """Publishes gait_state/com_state pairs and collects fall_risk, in its own rclpy context."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from gaitstab_msgs.msg import CenterOfMass, FallRisk, GaitState

        self.rclpy, self.GaitState, self.CenterOfMass = rclpy, GaitState, CenterOfMass
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx)
        self.node = rclpy.create_node("stability_test_harness", context=self.ctx)
        from gaitstab_nodes.qos import STATE_QOS  # the graph's state topics are transient local

        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.gait_pub = self.node.create_publisher(GaitState, "/gait_state", STATE_QOS)
        self.com_pub = self.node.create_publisher(CenterOfMass, "/com_state", STATE_QOS)
        self.received = []
        self.arrivals = []  # time.monotonic() of each fall_risk, in order

        def on_fall_risk(m):
            self.received.append(m)
            self.arrivals.append(time.monotonic())

        self.sub = self.node.create_subscription(FallRisk, "/fall_risk", on_fall_risk, qos)
        from visualization_msgs.msg import MarkerArray

        self.markers = []
        self.node.create_subscription(MarkerArray, "/markers", self.markers.append, 10)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def spin_until(self, cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.02)
        return cond()

    def connected(self):
        return (self.gait_pub.get_subscription_count() > 0 and self.com_pub.get_subscription_count() > 0
                and self.sub.get_publisher_count() > 0)  # matched, not only discovered

    def send(self, with_com=True, ahead=0.0, session=1, com_age=0.0):
        """One frame stamped now (+ ``ahead`` [s]); ``session``: the leg tracker's session_id."""
        from rclpy.duration import Duration

        stamp = (self.node.get_clock().now() + Duration(nanoseconds=int(ahead * 1e9))).to_msg()
        g = self.GaitState()
        g.session_id = session
        g.header.stamp, g.header.frame_id = stamp, "base_link"
        g.left.x, g.left.y, g.right.x, g.right.y = -0.5, 0.1, -0.55, -0.1
        g.phase, g.status = 1, self.GaitState.TRACKING
        g.left.visible = g.right.visible = True
        self.gait_pub.publish(g)
        if with_com:
            c = self.CenterOfMass()
            c.header.stamp, c.header.frame_id = stamp, "base_link"
            c.x, c.y, c.status = -0.45, 0.0, self.CenterOfMass.OK
            c.time_since_measurement, c.session_id = com_age, 1
            self.com_pub.publish(c)
        self.ex.spin_once(timeout_sec=0.025)
        return stamp

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _frame_decisions(msgs):
    """``msgs`` without heartbeats. A heartbeat carries the newest input stamp (so a stall of the harness longer
    than heartbeat_period gives one stamped like a sent frame) with no probability and only the stale reasons;
    the frames of these tests are decided SAFE / FALL_RISK, WARMING_UP (with a probability) or CLOCK_AHEAD."""
    from gaitstab_msgs.msg import FallRisk

    stale = FallRisk.REASON_LEGS_STALE | FallRisk.REASON_COM_STALE
    return [m for m in msgs if not (math.isnan(m.probability) and m.reasons and not m.reasons & ~stale)]


def _start(env, model, *params) -> NodeProcess:
    cmd = ["--ros-args", "-p", f"model_file:={model}", "-p", "warmup_frames:=5"]
    for p in params:
        cmd += ["-p", p]
    return node_process(env, *cmd, module="gaitstab_nodes.stability_node")


@pytest.mark.parametrize("p_fall, expected", [(0.9, 1), (0.1, 0)], ids=["fall_risk", "safe"])
def test_warmup_then_decision_then_unknown_when_com_stops(ros_env, tmp_path, p_fall, expected):
    from gaitstab_msgs.msg import FallRisk

    with _start(ros_env, _forced_bundle(tmp_path, p_fall)), closing(Harness()) as h:
        assert h.spin_until(h.connected, 30), "node did not come up"
        # prime the link with gait-only frames until a decision comes back: DDS matching is asymmetric,
        # so the first samples after "connected" may still be in flight. They leave the window empty.
        assert h.spin_until(lambda: (h.send(with_com=False) and False) or h.received, 15)
        h.spin_until(lambda: False, 0.3)
        h.received.clear()
        stamps = [h.send() for _ in range(12)]
        keys = {(s.sec, s.nanosec) for s in stamps}

        def ours():
            return _frame_decisions([m for m in h.received if (m.header.stamp.sec, m.header.stamp.nanosec) in keys])

        assert h.spin_until(lambda: len(ours()) >= 12, 10)
        # primer frames still pending are decided UNKNOWN | COM_STALE, never anything else
        assert all(m.state == FallRisk.UNKNOWN and m.reasons & FallRisk.REASON_COM_STALE
                   for m in h.received if m not in ours())
        got = ours()
        # one FallRisk per frame, stamped with the frame's stamp
        assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in got] == [(s.sec, s.nanosec) for s in stamps]
        assert all(m.state == FallRisk.UNKNOWN and m.reasons == FallRisk.REASON_WARMING_UP for m in got[:4]), [(m.state, m.reasons, m.frames_in_window) for m in got]
        assert all(m.state == expected and m.reasons == 0 for m in got[4:])
        assert got[-1].probability == pytest.approx(p_fall, abs=1e-3)
        # markers for RViz: two legs, the BoS outline, the CoM, coloured by the state
        assert h.spin_until(lambda: len(h.markers) > 0, 5)
        m = h.markers[-1].markers
        assert len(m) == 4 and len(m[2].points) >= 5
        assert (m[0].color.r > 0.5) == (expected == 1)
        # the camera side goes silent: gait frames keep coming, decisions must turn UNKNOWN
        n0 = len(h.received)
        t_stop = time.monotonic()
        for _ in range(20):
            h.send(with_com=False)
        assert h.spin_until(lambda: any(m.state == FallRisk.UNKNOWN for m in h.received[n0:]), 5)
        first = next(m for m in h.received[n0:] if m.state == FallRisk.UNKNOWN)
        assert first.reasons & FallRisk.REASON_COM_STALE
        assert not any(m.state == FallRisk.SAFE for m in h.received[n0 + 8:])
        # everything stops: the heartbeat says UNKNOWN with both reasons
        n1 = len(h.received)
        assert h.spin_until(lambda: any(m.reasons & FallRisk.REASON_LEGS_STALE for m in h.received[n1:]), 5)
        assert time.monotonic() - t_stop < 10


def test_restart_clock_ahead_camera_gap_and_heartbeat_cadence(ros_env, tmp_path):
    """Issue 14's safety holes over DDS: a new session_id restarts the warm-up; stamps 5 s ahead of the clock
    are UNKNOWN | CLOCK_AHEAD (never SAFE); a CoM predicted through a camera gap within the horizon stays
    SAFE; when the inputs stop the heartbeat comes every heartbeat_period, inside the 0.2 s deadline."""
    from gaitstab_msgs.msg import FallRisk

    with _start(ros_env, _forced_bundle(tmp_path, 0.1)), closing(Harness()) as h:
        assert h.spin_until(h.connected, 30), "node did not come up"
        assert h.spin_until(lambda: (h.send(with_com=False) and False) or h.received, 15)
        h.spin_until(lambda: False, 0.3)

        def batch(n, **kw):
            keys = {(s.sec, s.nanosec) for s in (h.send(**kw) for _ in range(n))}

            def decided():
                return _frame_decisions([m for m in h.received if (m.header.stamp.sec, m.header.stamp.nanosec) in keys])

            assert h.spin_until(lambda: len(decided()) >= n, 10)
            return decided()

        got = batch(10)
        assert got[-1].state == FallRisk.SAFE
        got = batch(10, com_age=0.6)  # camera gap within the 1 s horizon: SAFE, the window kept
        assert all(m.state == FallRisk.SAFE for m in got) and got[-1].frames_in_window > 10
        got = batch(10, session=2)  # the leg tracker restarted
        assert got[0].state == FallRisk.UNKNOWN and got[0].reasons == FallRisk.REASON_WARMING_UP
        assert got[0].frames_in_window == 1 and got[-1].state == FallRisk.SAFE
        got = batch(20, session=2, ahead=5.0)  # a sender whose clock is 5 s ahead
        assert all(m.state == FallRisk.UNKNOWN and m.reasons & FallRisk.REASON_CLOCK_AHEAD for m in got)
        # the inputs stop: heartbeats every heartbeat_period (0.1 s), never a silence near the deadline
        t_stop = time.monotonic()
        n0 = len(h.arrivals)
        h.spin_until(lambda: False, 1.5)
        beats = h.arrivals[n0:]
        assert len(beats) >= 8, beats
        assert all(m.state == FallRisk.UNKNOWN for m in h.received[n0:])
        gaps = np.diff([t_stop] + beats)
        assert np.median(gaps) < 0.14 and np.mean(gaps <= 0.2) >= 0.9, gaps


def test_corrupt_model_fails_at_start(ros_env, tmp_path):
    card = _forced_bundle(tmp_path, 0.5)
    (tmp_path / "forced.pt").write_bytes(b"not a torch file")
    res = subprocess.run([sys.executable, "-m", "gaitstab_nodes.stability_node", "--ros-args", "-p",
                          f"model_file:={card}"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "cannot start" in res.stderr and "checksum" in res.stderr and "gaitstab train" in res.stderr
    assert "Traceback" not in res.stderr


def test_misspelled_parameter_fails_at_start(ros_env, tmp_path):
    card = _forced_bundle(tmp_path, 0.5)
    res = subprocess.run([sys.executable, "-m", "gaitstab_nodes.stability_node", "--ros-args", "-p",
                          f"model_file:={card}", "-p", "warmup_frame:=3"], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2 and "warmup_frame" in res.stderr and "did you mean" in res.stderr


def _mapped_files(pid: int) -> set[str]:
    """The files mapped into a process (its shared libraries and extension modules among them)."""
    with open(f"/proc/{pid}/maps") as f:
        return {parts[5].strip() for parts in (line.split(maxsplit=5) for line in f) if len(parts) == 6}


def _rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:")) / 1024


def test_running_node_has_no_torch_loaded(ros_env):
    """Issue 16: the node as configured (config/stability_predictor.yaml, the shipped model) decides frames with
    numpy inference and never loads torch: no libtorch / torch extension module mapped into the process while it
    publishes decisions; its resident memory stays within the 120 MB budget."""
    from gaitstab_msgs.msg import FallRisk
    from gaitstab_ros.paths import config_dir

    with node_process(ros_env, "--ros-args", "--params-file", config_dir() / "stability_predictor.yaml",
                      module="gaitstab_nodes.stability_node") as node, closing(Harness()) as h:
        assert h.spin_until(h.connected, 30), "node did not come up"
        # past the configured warm-up (40 frames): decisions from the model itself
        deadline = time.monotonic() + 30
        while not any(m.state != FallRisk.UNKNOWN for m in h.received) and time.monotonic() < deadline:
            h.send()
        decided = [m for m in h.received if m.state != FallRisk.UNKNOWN]
        assert decided and decided[-1].frames_in_window >= 40, [(m.state, m.reasons) for m in h.received[-5:]]
        assert node.poll() is None
        torch_files = sorted(f for f in _mapped_files(node.pid) if "torch" in Path(f).name or "/torch/" in f)
        assert not torch_files, torch_files
        assert _rss_mib(node.pid) * 1.048576 <= 120, f"{_rss_mib(node.pid):.1f} MiB resident"
