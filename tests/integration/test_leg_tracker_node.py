"""The leg_tracker node over the replay tool in lockstep, in an isolated DDS domain.

One gait_state per scan, stamped with the scan's stamp, bad scans answered with LOST, and two runs of a freshly
started node give byte-identical outputs (seeded random numbers). A misspelt parameter stops the node with a
message and a non-zero exit code. Its /diagnostics report wrong frames, invalid scans and legs seen only outside
the region of interest as WARN, with counts, and count the scans a flood drops and the scans that come late.

The in-process rclpy client (``RosClient``) is used by the other node tests too; node processes are started and
stopped by tests/fixtures/processes.py (``node_process``).
"""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.bag import BagReader, BagWriter, typestore

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
LEG_TRACKER = "gaitstab_nodes.leg_tracker_node"
NODE = [sys.executable, "-m", LEG_TRACKER, "--ros-args"]
PARAMS = ROOT / "config" / "leg_tracker.yaml"
BAD_EVERY = 40  # every 40th scan is damaged (truncated ranges)


def _simulated_scans(tmp: Path, duration: float = 4.0) -> list:
    """Scans (rosbags messages) of a short session from the project's simulator."""
    out = tmp / "sim"
    res = subprocess.run(GAITSTAB + ["simulate", "--subjects", "1", "--duration", str(duration), "--seed", "3",
                                     "--out", str(out)], capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stdout + res.stderr
    bag = next(p.parent for p in out.rglob("metadata.yaml"))
    with BagReader(bag) as b:
        return [msg for _, msg in b.decoded(["/scan"])]


@pytest.fixture(scope="module")
def scan_bag(tmp_path_factory) -> tuple[Path, list[int], set[int]]:
    """A bag of simulated scans, some of them damaged; returns (bag, stamps in order, damaged stamps)."""
    tmp = tmp_path_factory.mktemp("legs")
    scans = _simulated_scans(tmp)
    path = tmp / "scans"
    stamps, bad = [], set()
    with BagWriter(path) as w:
        for k, msg in enumerate(scans):
            st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if k % BAD_EVERY == BAD_EVERY - 1:
                msg.ranges = np.asarray(msg.ranges)[:-7]  # fewer ranges than beams: unusable
                bad.add(st)
            w.write_msg("/scan", st, msg)
            stamps.append(st)
    return path, stamps, bad


def _start(env, *extra) -> NodeProcess:
    return node_process(env, "--ros-args", "-p", "use_sim_time:=true", "--params-file", str(PARAMS), *extra,
                        module=LEG_TRACKER)


class RosClient:
    """An in-process rclpy node of its own context, on the test's domain (the ``ros_env`` fixture sets
    ROS_DOMAIN_ID in os.environ). ``spin_until`` waits on a condition with a deadline while spinning."""

    def __init__(self, name: str = "test_client"):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self._rclpy = rclpy
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx)
        self.node = Node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def __enter__(self) -> "RosClient":
        return self

    def __exit__(self, *exc) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.ctx)

    def spin_until(self, predicate, timeout: float, what: str, proc: NodeProcess | None = None):
        """Spin until ``predicate()`` is truthy (returns it); fails after ``timeout`` s, or at once if ``proc``
        exits meanwhile (with its output)."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if proc is not None and proc.poll() is not None:
                raise AssertionError(f"waiting for {what}: the process exited with code {proc.returncode}:\n"
                                     f"{proc.output()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def publishes(self, node_name: str, topic: str, namespace: str = "/") -> bool:
        """Whether the graph shows node ``node_name`` publishing ``topic`` (fully qualified)."""
        try:
            topics = self.node.get_publisher_names_and_types_by_node(node_name, namespace)
        except Exception:  # noqa: BLE001 - not (yet) in the graph
            return False
        return any(name == topic for name, _ in topics)


# The leg tracker alone: each scan must cause exactly one gait_state (the graph's contract wants more nodes).
CONTRACT = """replay:
  timeout: 3.0
  discovery_timeout: 30.0
  inputs:
    - topic: /scan
      expect: {/gait_state: 1}
  outputs:
    - {topic: /gait_state, type: gaitstab_msgs/msg/GaitState}
"""


def _replay(env, bag, out, summary) -> subprocess.CompletedProcess:
    contract = summary.parent / "contract.yaml"
    contract.write_text(CONTRACT)
    return subprocess.run(GAITSTAB + ["replay", str(bag), "--out", str(out), "--mode", "lockstep",
                                      "--contract", str(contract), "--summary-json", str(summary)],
                          env=env, capture_output=True, text=True, timeout=180)


def test_one_gait_state_per_scan_reproducibly(ros_env, scan_bag, tmp_path):
    bag, stamps, bad = scan_bag
    runs = []
    for k in range(2):  # a fresh node each time: same seed, same outputs
        with _start(ros_env) as node:
            res = _replay(ros_env, bag, tmp_path / f"out{k}", tmp_path / f"s{k}.json")
        log = node.output()
        assert res.returncode == 0, res.stdout + res.stderr + log
        assert node.returncode == 0, log
        assert "Traceback" not in log
        summary = json.loads((tmp_path / f"s{k}.json").read_text())
        assert summary["messages_in"] == {"/scan": len(stamps)}
        assert summary["messages_out"] == {"/gait_state": len(stamps)}
        assert summary["timeouts"] == 0
        with BagReader(tmp_path / f"out{k}") as b:
            runs.append([(raw.timestamp, raw.data, msg) for raw, msg in b.decoded(["/gait_state"])])
    # byte for byte the same, but for session_id (GaitState's last field, a uint32): drawn anew per start
    assert [(t, d[:-4]) for t, d, _ in runs[0]] == [(t, d[:-4]) for t, d, _ in runs[1]]
    ids = [{m.session_id for _, _, m in r} for r in runs]
    assert all(len(i) == 1 and 0 not in i for i in ids) and ids[0] != ids[1]
    out = runs[0]
    assert [t for t, _, _ in out] == stamps  # one per scan, in order, with the scan's stamp
    for t, _, msg in out:
        assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == t
        assert msg.header.frame_id == "base_link"
        assert abs(sum(msg.phase_probabilities) - 1.0) < 1e-5
        if t in bad:
            assert msg.status == 2  # LOST
    tracking = np.mean([m.status == 0 for t, _, m in out if t not in bad])
    assert tracking > 0.8
    legs = np.array([[m.left.x, m.left.y, m.right.x, m.right.y] for t, _, m in out if m.status != 2])
    assert np.all((legs[:, [0, 2]] < -0.05) & (legs[:, [0, 2]] > -1.5))  # behind the rollator
    assert np.mean(legs[:, 1] > legs[:, 3]) > 0.95  # left is left


def test_misspelt_parameter_stops_the_node_with_a_message(ros_env):
    res = subprocess.run(NODE + ["-p", "particle_per_mode:=10"], env=ros_env, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2
    assert "particle_per_mode" in res.stderr and "particles_per_mode" in res.stderr
    assert "Traceback" not in res.stderr


# ------------------------------------------------------------------------------------------- /diagnostics
DIAG_NAME = "leg_tracker: scans and tracks"
LEGS_IN_ROI = np.array([[-0.6, 0.1], [-0.65, -0.1]])  # base_link, inside the shipped ROI
LEGS_BEHIND_ROI = np.array([[-2.2, 0.1], [-2.25, -0.12]])  # 2 m from the laser, behind the ROI (x < -1.4)


def _scan_msg(LaserScan, centres, stamp: float, frame_id: str = "laser", ranges=None, scan_time: float = 0.0):
    """A sensor_msgs/LaserScan of leg circles seen by the shipped config's laser (x -0.25, facing backwards)."""
    from gaitstab_ros.lab.legs.synthetic import raycast_circles

    s = raycast_circles(centres, 0.05, stamp=stamp, laser_xy=(-0.25, 0.0), laser_yaw=math.pi)
    msg = LaserScan(angle_min=s.angle_min, angle_max=s.angle_max, angle_increment=s.angle_increment,
                    range_min=s.range_min, range_max=s.range_max, scan_time=scan_time,
                    ranges=(s.ranges if ranges is None else ranges(s.ranges)).tolist())
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(stamp * 1e9)), 1_000_000_000)
    msg.header.frame_id = frame_id
    return msg


def _scans_and_diagnostics(c: RosClient, proc: NodeProcess, statuses: list):
    """A scan publisher, and the leg tracker's statuses kept in ``statuses`` as (arrival time, DiagnosticStatus),
    once the node subscribes and has reported; returns (publisher, the latest status's key-values as a function)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    c.node.create_subscription(DiagnosticArray, "diagnostics",
                               lambda m: statuses.extend((time.monotonic(), s) for s in m.status
                                                         if s.name == DIAG_NAME), 10)
    pub = c.node.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
    c.spin_until(lambda: pub.get_subscription_count() > 0 and statuses, 60, "the node's scan subscription and "
                 "first diagnostics", proc)
    return pub, lambda: {kv.key: kv.value for kv in statuses[-1][1].values}


def test_diagnostics_warn_with_counts_on_wrong_frames_invalid_scans_and_legs_outside_the_roi(ros_env):
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import LaserScan

    statuses = []  # (arrival time, DiagnosticStatus) of the leg tracker's status
    with node_process(ros_env, "--ros-args", "--params-file", str(PARAMS), "-p", "diagnostics_period:=0.25",
                      "-p", "roi_warn_after:=1.0", module=LEG_TRACKER) as proc:
        with RosClient("test_leg_diagnostics") as c:
            pub, values = _scans_and_diagnostics(c, proc, statuses)
            t, sent = time.time() + 2.0, 0  # stamps on the node clock (never late here), 50 ms apart

            def send(centres, n, **kw):
                nonlocal t, sent
                for _ in range(n):
                    pub.publish(_scan_msg(LaserScan, centres, t, **kw))
                    t += 0.05
                    sent += 1
                    c.executor.spin_once(timeout_sec=0.02)  # pace the scans (and take diagnostics meanwhile)
                c.spin_until(lambda: int(values()["scans received"]) >= sent, 20, f"{sent} scans counted", proc)

            send(LEGS_IN_ROI, 10)  # a good start
            assert statuses[-1][1].level == DiagnosticStatus.OK, statuses[-1][1].message
            send(LEGS_IN_ROI, 5, frame_id="base_scan")  # the wrong laser
            send(LEGS_IN_ROI, 4, ranges=lambda r: np.full_like(r, np.nan))  # NaN-only
            send(LEGS_IN_ROI, 3, ranges=lambda r: r[:-7])  # fewer ranges than the angles say
            t_out = time.monotonic()
            deadline = time.monotonic() + 30
            while not any(s.level == DiagnosticStatus.WARN and "outside the region of interest" in s.message
                          for at, s in statuses if at > t_out):
                assert time.monotonic() < deadline, "no WARN for legs outside the ROI within 30 s"
                send(LEGS_BEHIND_ROI, 4)  # legs only behind the ROI, at 20 Hz
            v = values()
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log
    assert all(s.hardware_id == "gaitstab" and s.level != DiagnosticStatus.ERROR for _, s in statuses)
    warns = [s.message for _, s in statuses if s.level == DiagnosticStatus.WARN]
    assert any("in frame 'base_scan', but laser_frame is 'laser'" in m for m in warns), warns
    assert any("no finite returns" in m for m in warns) and any("wrong length" in m for m in warns), warns
    assert v["scans received"] == str(sent)
    assert v["frame_id mismatches"] == "5" and v["last frame_id"] == "laser"
    assert v["invalid scans"] == "7"
    assert v["invalid scans: no finite returns"] == "4" and v["invalid scans: wrong length"] == "3"
    assert int(v["checked scans with candidates only outside the ROI"]) >= 3  # counted on one in 4 empty scans
    assert int(v["outside-ROI checks"]) >= int(v["checked scans with candidates only outside the ROI"])
    assert v["scans TRACKING"] != "0" and v["track status"] in ("LOST", "PARTIAL")
    assert sum(int(v[f"scans {k}"]) for k in ("TRACKING", "PARTIAL", "LOST")) == sent
    assert v["scans dropped"] == "0" and v["scans late"] == "0"


def test_diagnostics_count_the_scans_a_flood_drops_and_the_scans_that_come_late(ros_env):
    """A flood the node cannot keep up with (scans 1 ms apart, as fast as the client publishes: most are
    overwritten in the sensor-data queue of depth 5) is counted from the gaps in the stamps, exactly: received +
    dropped = sent. Scans stamped 5 s in the past are late. Both are WARN while they last, and stay counted."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import LaserScan

    statuses = []
    with node_process(ros_env, "--ros-args", "--params-file", str(PARAMS), "-p", "diagnostics_period:=0.25",
                      module=LEG_TRACKER) as proc:
        with RosClient("test_leg_overload") as c:
            pub, values = _scans_and_diagnostics(c, proc, statuses)

            def counted(n: int) -> bool:
                v = values()
                return int(v["scans received"]) + int(v["scans dropped"]) >= n

            # 1. 20 Hz, stamped 0.5 s ahead of their sending (no stall of this loaded machine makes them late):
            # nothing dropped, nothing late
            t0 = time.time() + 0.5
            for k in range(20):
                c.spin_until(lambda: time.time() >= t0 - 0.5 + 0.05 * k, 5, "the next scan's time")
                pub.publish(_scan_msg(LaserScan, LEGS_IN_ROI, t0 + 0.05 * k, scan_time=0.05))
            c.spin_until(lambda: int(values()["scans received"]) >= 20, 20, "20 scans counted", proc)
            v = values()
            assert v["scans dropped"] == "0" and v["scans late"] == "0" and v["scans period [s]"] == "0.0500", v
            # 2. a flood: 400 scans stated 1 ms apart, the first alone (counted before the others go: the chain
            # starts at a scan that arrived), 399 back to back, then 5 more of the same chain slowly (so that the
            # last one surely arrives); stamps 1.5 s ahead: a new chain after a pause, and never late
            t1 = t0 + 0.05 * 19 + 1.5
            flood = [_scan_msg(LaserScan, LEGS_IN_ROI, t1 + 0.001 * k, scan_time=0.001) for k in range(405)]
            pub.publish(flood[0])
            c.spin_until(lambda: int(values()["scans received"]) >= 21, 20, "the flood's first scan counted", proc)
            t_flood = time.monotonic()
            for msg in flood[1:400]:
                pub.publish(msg)
            for k, msg in enumerate(flood[400:]):
                c.spin_until(lambda: time.monotonic() >= t_flood + 0.1 * (k + 1), 5, "the next scan's time")
                pub.publish(msg)
            c.spin_until(lambda: counted(425), 60, "the flood received or counted as dropped", proc)
            v = values()
            flood_warn = [s for at, s in statuses if at > t_flood and s.level == DiagnosticStatus.WARN
                          and "scans dropped" in s.message]
            # 3. 10 scans stamped 5 s in the past (a new chain: time went back), 20 Hz
            t2 = time.time() - 5.0
            t_late = time.monotonic()
            for k in range(10):
                c.spin_until(lambda: time.monotonic() >= t_late + 0.05 * k, 5, "the next scan's time")
                pub.publish(_scan_msg(LaserScan, LEGS_IN_ROI, t2 + 0.05 * k, scan_time=0.05))
            c.spin_until(lambda: int(values()["scans late"]) >= 10, 30, "10 late scans counted", proc)
            c.spin_until(lambda: any(s.level == DiagnosticStatus.WARN and "scans late" in s.message
                                     for at, s in statuses if at > t_late), 10, "the late WARN", proc)
            w = values()
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log
    received, dropped = int(v["scans received"]), int(v["scans dropped"])
    assert received + dropped == 425, v  # every scan sent is accounted for
    assert dropped > 100 and received < 425, v  # the flood was more than the node could take
    assert flood_warn and "node does not keep up" in flood_warn[0].message, [s.message for _, s in statuses]
    assert w["scans late"] == "10" and w["scans dropped"] == str(dropped)  # going back in time is no drop
    assert float(w["scans delay (last) [s]"]) > 4.9 and w["max_input_delay [s]"] == "0.1"
