"""The stability_predictor's alarm set while it runs, over DDS: the rcl_interfaces SetParameters services of a real
node process change its decisions at once; a set that breaks off_threshold <= on_threshold, and one of a read-only
parameter, are refused with the reason and change nothing; every accepted set is logged at INFO, old -> new."""

from __future__ import annotations

from contextlib import closing

import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from test_stability_node import Harness, _forced_bundle  # same folder: the stability node's harness

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]

NODE = "/stability_predictor"


class Parameters:
    """rclpy clients of a node's parameter services, spun by the harness's executor; frames keep going out while
    a call is pending (a pause longer than max_input_age would clear the node's window)."""

    def __init__(self, h: Harness, node: str = NODE):
        from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically

        self.h = h
        self.set_client = h.node.create_client(SetParameters, f"{node}/set_parameters")
        self.atomic_client = h.node.create_client(SetParametersAtomically, f"{node}/set_parameters_atomically")
        self.get_client = h.node.create_client(GetParameters, f"{node}/get_parameters")
        self.SetParameters, self.SetParametersAtomically, self.GetParameters = (SetParameters, SetParametersAtomically,
                                                                                GetParameters)

    def ready(self) -> bool:
        return all(c.service_is_ready() for c in (self.set_client, self.atomic_client, self.get_client))

    def _call(self, client, request, timeout: float = 10.0):
        future = client.call_async(request)
        assert self.h.spin_until(lambda: self.h.send() and future.done(), timeout), \
            f"no answer from {client.srv_name} within {timeout} s"
        return future.result()

    @staticmethod
    def _msgs(values: dict):
        from rclpy.parameter import Parameter

        return [Parameter(name, value=value).to_parameter_msg() for name, value in values.items()]

    def set(self, **values):
        """SetParameters: one result per parameter (each set on its own, in order)."""
        return self._call(self.set_client, self.SetParameters.Request(parameters=self._msgs(values))).results

    def set_atomically(self, **values):
        """SetParametersAtomically: one result for all of them."""
        return self._call(self.atomic_client,
                          self.SetParametersAtomically.Request(parameters=self._msgs(values))).result

    def get(self, *names):
        from rclpy.parameter import parameter_value_to_python

        values = self._call(self.get_client, self.GetParameters.Request(names=list(names))).values
        return [parameter_value_to_python(v) for v in values]


def test_the_alarm_threshold_set_at_run_time_changes_the_decision(ros_env, tmp_path):
    from gaitstab_msgs.msg import FallRisk

    # P(Fall Risk) = 0.45 for every frame: SAFE under the default alarm (on 0.5, off 0.4). max_input_age 5 s: a
    # stall of this process on a loaded machine must not let a heartbeat clear the window and the alarm (right
    # for the node, but not what this test is about)
    with node_process(ros_env, "--ros-args", "-p", f"model_file:={_forced_bundle(tmp_path, 0.45)}", "-p",
                      "warmup_frames:=5", "-p", "max_input_age:=5.0", module="gaitstab_nodes.stability_node") as proc, \
            closing(Harness()) as h:
        params = Parameters(h)
        assert h.spin_until(lambda: h.connected() and params.ready(), 30), "node did not come up"
        # prime the link with gait-only frames until a decision comes back (DDS matching is asymmetric)
        assert h.spin_until(lambda: (h.send(with_com=False) and False) or h.received, 15)
        h.spin_until(lambda: False, 0.3)

        def batch(n):
            keys = {(s.sec, s.nanosec) for s in (h.send() for _ in range(n))}

            def ours():
                return [m for m in h.received if (m.header.stamp.sec, m.header.stamp.nanosec) in keys]

            assert h.spin_until(lambda: len(ours()) >= n, 10)
            return ours()

        got = batch(10)
        assert got[-1].state == FallRisk.SAFE and abs(got[-1].probability - 0.45) < 1e-3
        assert params.get("on_threshold", "off_threshold") == [0.5, 0.4]

        # a lower on_threshold: the same probability is now an alarm, from the next frame on (the window is kept)
        (result,) = params.set(on_threshold=0.42)
        assert result.successful, result.reason
        got = batch(3)
        assert all(m.state == FallRisk.FALL_RISK and m.reasons == 0 for m in got)
        assert got[0].frames_in_window > 10

        # refused with the reason, nothing changed: below off_threshold, then a read-only parameter
        (result,) = params.set(on_threshold=0.3)
        assert not result.successful and "off_threshold <= on_threshold" in result.reason, result.reason
        (result,) = params.set(threads=2)
        assert not result.successful and "read-only" in result.reason, result.reason
        (result,) = params.set(on_threshold=1.5)  # out of its range
        assert not result.successful
        assert params.get("on_threshold", "off_threshold", "threads") == [0.42, 0.4, 1]
        assert all(m.state == FallRisk.FALL_RISK for m in batch(3))

        # threshold and hysteresis together (a set valid only as a whole): p = 0.45 is below the new off_threshold,
        # so the alarm turns off after min_off_frames frames (under the old off_threshold it never would)
        assert not params.set_atomically(off_threshold=0.47).successful  # alone it breaks off <= on
        mark = len(h.received)
        result = params.set_atomically(on_threshold=0.5, off_threshold=0.47, min_off_frames=20)
        assert result.successful, result.reason
        batch(30)
        # every frame decided since the call began, in order: frames keep going out while the call is pending, so
        # the switch falls somewhere among them; before it (old off_threshold) the alarm holds, after it the 20th
        # frame below the new off_threshold turns it off — at least 19 FALL_RISK, then SAFE for good
        states = [m.state for m in h.received[mark:] if m.state != FallRisk.UNKNOWN]
        off = states.index(FallRisk.SAFE)
        assert off >= 19 and set(states[:off]) == {FallRisk.FALL_RISK} and set(states[off:]) == {FallRisk.SAFE}, \
            states
        assert params.get("on_threshold", "off_threshold", "min_off_frames") == [0.5, 0.47, 20]
    log = proc.output()
    assert proc.returncode == 0, log
    assert "parameters set at run time: on_threshold 0.5 -> 0.42" in log, log
    assert ("parameters set at run time: on_threshold 0.42 -> 0.5, off_threshold 0.4 -> 0.47, min_off_frames 8 -> 20"
            in log), log
    assert log.count("parameters set at run time") == 2 and "Traceback" not in log, log
