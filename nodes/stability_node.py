"""``stability_predictor``: gait_state + com_state → fall_risk (one per frame) and diagnostics.

Thin: parameters, message conversion, timing; the decisions are ``gaitstab_ros.stability.alarm``. The
model bundle is loaded and verified at start; a missing or corrupt model ends the node with a clear
message and a non-zero exit, so the launcher reports it (a required node).

Parameters: ``gaitstab_ros.stability.config`` (``StabilityConfig``, ``config/stability_predictor.yaml``), all
read-only but the alarm's threshold and hysteresis (on_threshold, off_threshold, min_off_frames, min_on_frames,
evidence_level, evidence_threshold):
``ros2 param set /stability_predictor on_threshold 0.45`` is validated by the same specs and checks as at start
(a value that breaks off_threshold <= on_threshold is refused with the reason), logged at INFO (old -> new) and
applied to the running monitor at once, from the next frame on.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from pathlib import Path
from typing import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from gaitstab_msgs.msg import CenterOfMass, FallRisk, GaitState
from gaitstab_nodes.convert import com_sample_from_msg, fall_risk_to_msg, gait_sample_from_msg, markers_to_msg
from gaitstab_nodes.params import declare_config
from gaitstab_nodes.qos import STATE_QOS
from gaitstab_nodes.runner import Component, StartupError, run_nodes
from gaitstab_ros.params import ParameterError
from gaitstab_ros.paths import models_dir
from gaitstab_ros.stability.alarm import FallRiskMonitor
from gaitstab_ros.stability.artifact import ModelFileError, load_bundle
from gaitstab_ros.stability.config import HEARTBEAT_CHECKS_PER_PERIOD, NODE_NAME, StabilityConfig
from gaitstab_ros.stability.inference import make_predictor
from gaitstab_ros.stability.visual import frame_visual



class StabilityNode(Node):
    def __init__(self, cli_args: Sequence[str] = ()):
        super().__init__(NODE_NAME, cli_args=list(cli_args) or None)
        try:
            # every parameter validated by its spec and the rules between them (StabilityConfig's checks); the
            # alarm's threshold and hysteresis may be set at run time (on_params_set), the rest are read-only
            p = self.config = declare_config(self, StabilityConfig, cli_args=cli_args, on_change=self.on_params_set)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
        model_path = Path(p.model_file)
        if not model_path.is_absolute():
            model_path = models_dir() / model_path
        try:
            self.bundle = load_bundle(model_path)
        except ModelFileError as exc:
            raise StartupError(str(exc)) from None
        self.monitor = FallRiskMonitor(make_predictor(self.bundle, p.inference, p.threads), p.monitor)
        self.frame_id = p.frame_id
        qos_out = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                             deadline=Duration(seconds=p.deadline))
        self.pub = self.create_publisher(FallRisk, "fall_risk", qos_out)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.marker_pub = self.create_publisher(MarkerArray, "markers", 5) if p.publish_markers else None
        self._last_gait = {}  # stamp -> GaitSample, for the markers of the frame just decided
        self._last_com = None
        self.create_subscription(GaitState, "gait_state", self.on_gait, STATE_QOS)
        self.create_subscription(CenterOfMass, "com_state", self.on_com, STATE_QOS)
        # checked several times per period: the longest silence is heartbeat_period (1 + 1/checks), inside
        # the deadline (StabilityConfig checks it)
        self.create_timer(p.heartbeat_period / HEARTBEAT_CHECKS_PER_PERIOD, self.on_heartbeat)
        self.create_timer(p.diagnostics_period, self.on_diagnostics)
        self.latency = deque(maxlen=2000)  # [s] wall time of one decision's callback (inference included)
        self.decision_age = deque(maxlen=2000)  # [s] node clock at publishing minus the frame's (scan's) stamp
        self.arrivals = {"gait_state": deque(maxlen=200), "com_state": deque(maxlen=200)}
        self.published = 0
        self.get_logger().info(
            f"model {model_path.name} (window {self.bundle.window}, {p.inference} inference) loaded")

    def on_params_set(self, old: StabilityConfig, new: StabilityConfig) -> None:
        """A run-time set of the alarm's parameters, validated (specs, off_threshold <= on_threshold) and logged by
        declare_config: the monitor takes the new threshold and hysteresis, all at once, from the next frame on."""
        self.config = new
        self.monitor.reconfigure(new.monitor)

    def _now(self) -> int:
        """The node clock [ns] (simulated time under replay)."""
        return self.get_clock().now().nanoseconds

    def _publish(self, decisions, from_input: bool = True) -> None:
        for d in decisions:
            now = self._now()
            d = self.monitor.at_publish(d, now)  # never SAFE for a frame older than max_input_age by now
            msg = fall_risk_to_msg(d, self.frame_id)
            self.pub.publish(msg)
            self.published += 1
            if from_input:  # a heartbeat's stamp is the last input's: its age is the silence, not a latency
                self.decision_age.append((now - d.stamp) * 1e-9)
            g = self._last_gait.pop(d.stamp, None)
            if self.marker_pub is not None and g is not None:
                v = frame_visual(g, self._last_com, d.state)
                if v is not None:
                    self.marker_pub.publish(markers_to_msg(v, msg.header.stamp, self.frame_id))

    def on_gait(self, msg: GaitState) -> None:
        t0 = time.perf_counter()
        self.arrivals["gait_state"].append(time.monotonic())
        try:
            g = gait_sample_from_msg(msg)
            if self.marker_pub is not None:
                self._last_gait = {k: v for k, v in self._last_gait.items() if k >= g.stamp - 1_000_000_000}
                self._last_gait[g.stamp] = g
            decisions = self.monitor.on_gait(g, self._now())
        except Exception as exc:  # never die on input data
            self.get_logger().error(f"gait_state rejected: {exc}", throttle_duration_sec=5.0)
            return
        self._publish(decisions)
        if decisions:
            self.latency.append(time.perf_counter() - t0)

    def on_com(self, msg: CenterOfMass) -> None:
        t0 = time.perf_counter()
        self.arrivals["com_state"].append(time.monotonic())
        try:
            c = com_sample_from_msg(msg)
            self._last_com = c
            decisions = self.monitor.on_com(c, self._now())
        except Exception as exc:
            self.get_logger().error(f"com_state rejected: {exc}", throttle_duration_sec=5.0)
            return
        self._publish(decisions)
        if decisions:
            self.latency.append(time.perf_counter() - t0)

    def on_heartbeat(self) -> None:
        d = self.monitor.heartbeat(self._now())
        if d is not None:
            self._publish([d], from_input=False)

    def on_diagnostics(self) -> None:
        now = self._now()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        st = DiagnosticStatus(name=f"{self.get_name()}: inputs and inference", hardware_id="gaitstab")
        values = []
        for topic, q in self.arrivals.items():
            recent = [t for t in q if t > time.monotonic() - 5.0]
            rate = (len(recent) - 1) / (recent[-1] - recent[0]) if len(recent) > 1 and recent[-1] > recent[0] else 0.0
            values.append(KeyValue(key=f"{topic} rate [Hz]", value=f"{rate:.1f}"))
        values.append(KeyValue(key="gait_state age [s]", value=f"{(now - self.monitor.last_gait_stamp) * 1e-9:.3f}"))
        values.append(KeyValue(key="com_state age [s]", value=f"{(now - self.monitor.last_com_stamp) * 1e-9:.3f}"))
        if self.decision_age:  # from the scan's stamp to publishing (backlogs upstream and here included)
            age = np.asarray(self.decision_age) * 1e3
            values.append(KeyValue(key="decision latency p50 [ms]", value=f"{np.percentile(age, 50):.3f}"))
            values.append(KeyValue(key="decision latency p99 [ms]", value=f"{np.percentile(age, 99):.3f}"))
            values.append(KeyValue(key="decision latency max [ms]", value=f"{age.max():.3f}"))
        if self.latency:
            lat = np.asarray(self.latency) * 1e3
            values.append(KeyValue(key="callback time p50 [ms]", value=f"{np.percentile(lat, 50):.3f}"))
            values.append(KeyValue(key="callback time p99 [ms]", value=f"{np.percentile(lat, 99):.3f}"))
        for k, v in self.monitor.counters.items():
            values.append(KeyValue(key=k, value=str(v)))
        values.append(KeyValue(key="published", value=str(self.published)))
        max_age = self.monitor.cfg.max_input_age * 1e9
        stale = (now - self.monitor.last_gait_stamp > max_age or now - self.monitor.last_com_stamp > max_age)
        st.level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
        st.message = "inputs stale" if stale else "ok"
        st.values = values
        arr.status = [st]
        self.diag_pub.publish(arr)


COMPONENT = Component(NODE_NAME, StabilityNode)


def main(args=None) -> int:
    return run_nodes([COMPONENT], args=args)


if __name__ == "__main__":
    sys.exit(main())
