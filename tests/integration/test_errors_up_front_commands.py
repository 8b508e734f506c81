"""Errors up front (issue 16, item 6) through the real commands: ``gaitstab replay`` / ``demo`` check their
output paths and input bag before any graph starts, ``gaitstab launch`` checks every node's params file
before starting anything, a node started with ``--ros-args --params-file`` checks the file itself before
rclpy parses it, and a graph subscribing an input topic as another type than the bag's is reported within
10 s. Each failure is one line, exit code 2, no traceback, and (where a graph could start) no node started:
the graphs here run a marker node that writes a file the moment it starts. Isolated ROS_DOMAIN_ID each."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.bag import BagWriter, typestore
from test_replay import _start_node  # same folder: the replay tests' fixture node

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
T0 = 1_700_000_000_000_000_000


# ----------------------------------------------------------------------------- helpers
def scan_bag(path: Path, n: int = 40) -> Path:
    ts = typestore()
    LaserScan, Header, Time = (ts.types[t] for t in
                               ("sensor_msgs/msg/LaserScan", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    with BagWriter(path) as w:
        for i in range(n):
            t = T0 + i * 50_000_000
            sec, nsec = divmod(t, 1_000_000_000)
            w.write_msg("/scan", t, LaserScan(
                header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="laser"), angle_min=-1.5, angle_max=1.5,
                angle_increment=0.01, time_increment=0.0, scan_time=0.05, range_min=0.05, range_max=5.6,
                ranges=np.full(300, 2.0, np.float32), intensities=np.zeros(0, np.float32)))
    return path


def string_bag(path: Path) -> Path:
    String = typestore().types["std_msgs/msg/String"]
    with BagWriter(path) as w:
        for i in range(20):
            w.write_msg("/scan", T0 + i * 50_000_000, String(data="not a scan"))
    return path


def truncated(good: Path, path: Path) -> Path:
    path.mkdir()
    (path / "metadata.yaml").write_text((good / "metadata.yaml").read_text())
    (mcap,) = good.glob("*.mcap")
    data = mcap.read_bytes()
    (path / mcap.name).write_bytes(data[: len(data) * 2 // 3])
    return path


@pytest.fixture
def marker_graph(tmp_path) -> tuple[Path, Path]:
    """(graph file, marker file): the graph's one node writes the marker as soon as it runs."""
    marker = tmp_path / "graph-started"
    node = tmp_path / "marker_node.py"
    node.write_text(f"import pathlib, time\npathlib.Path({str(marker)!r}).write_text('started')\ntime.sleep(60)\n")
    graph = tmp_path / "graph.yaml"
    graph.write_text("graph: {name: marker}\nnodes:\n  - {name: marker, executable: marker_node.py, required: true}\n")
    return graph, marker


def run(env, *args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([*args], env=env, capture_output=True, text=True, timeout=timeout)


def one_line_error(res: subprocess.CompletedProcess, prefix: str) -> str:
    """The single stderr line of a failed command, checked: exit code 2, no traceback."""
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr and "Traceback" not in res.stdout, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def replay(env, bag, *extra, contract=FIXTURES / "replay_scan.yaml", timeout=120):
    return run(env, *GAITSTAB, "replay", str(bag), "--contract", str(contract), *map(str, extra), timeout=timeout)


# ----------------------------------------------------------------------------- gaitstab replay
def test_replay_unwritable_out_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    bag = scan_bag(tmp_path / "in")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    t0 = time.monotonic()
    res = replay(ros_env, bag, "--out", blocker / "out", "--graph", graph)
    line = one_line_error(res, "gaitstab replay: error: --out ")
    assert f"{blocker} is not a folder" in line
    assert not marker.exists() and "DDS domain" not in res.stdout
    assert time.monotonic() - t0 < 30


def test_replay_unwritable_summary_json_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    res = replay(ros_env, scan_bag(tmp_path / "in"), "--out", tmp_path / "out", "--summary-json", tmp_path,
                 "--graph", graph)
    line = one_line_error(res, "gaitstab replay: error: --summary-json ")
    assert "is a folder, not a file" in line
    assert not marker.exists() and not (tmp_path / "out").exists()


def test_replay_refuses_to_replace_a_folder_that_is_not_a_bag(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    data = tmp_path / "data"
    data.mkdir()
    (data / "precious.csv").write_text("1,2,3\n")
    res = replay(ros_env, scan_bag(tmp_path / "in"), "--out", data, "--graph", graph)
    assert "is not a bag" in one_line_error(res, "gaitstab replay: error: --out ")
    assert (data / "precious.csv").is_file() and not marker.exists()


def test_replay_truncated_bag_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    bad = truncated(scan_bag(tmp_path / "in"), tmp_path / "cut")
    res = replay(ros_env, bad, "--out", tmp_path / "out", "--graph", graph)
    line = one_line_error(res, "gaitstab replay: error: ")
    assert str(bad) in line and "KeyboardInterrupt" not in res.stderr
    assert not marker.exists() and not (tmp_path / "out").exists()


def test_replay_empty_bag_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    empty = tmp_path / "empty"
    with BagWriter(empty) as w:
        w.add_topic("/scan", "sensor_msgs/msg/LaserScan")
    res = replay(ros_env, empty, "--out", tmp_path / "out", "--graph", graph)
    assert "the bag is empty" in one_line_error(res, "gaitstab replay: error: ")
    assert not marker.exists()


def test_replay_bag_of_the_wrong_type_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    res = replay(ros_env, string_bag(tmp_path / "s"), "--out", tmp_path / "out", "--graph", graph,
                 contract=ROOT / "config" / "replay.yaml")
    line = one_line_error(res, "gaitstab replay: error: ")
    assert "topic /scan: the bag has std_msgs/msg/String" in line and "expects sensor_msgs/msg/LaserScan" in line
    assert not marker.exists()


def _wait_for_subscriber(topic: str, timeout: float = 60.0) -> None:
    """Until some node in this test's domain subscribes ``topic`` (the ros_env fixture set the domain)."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        node = rclpy.create_node("test_eup_probe", context=ctx, start_parameter_services=False)
        deadline = time.monotonic() + timeout
        while not node.get_subscriptions_info_by_topic(topic):
            assert time.monotonic() < deadline, f"nobody subscribed {topic} within {timeout} s"
            time.sleep(0.05)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_replay_reports_a_graph_subscribing_another_type_within_10_s(ros_env, tmp_path):
    # the contract lets std_msgs/String through on /scan: the graph's LaserScan subscriber must catch it
    contract = tmp_path / "c.yaml"
    contract.write_text((FIXTURES / "replay_scan.yaml").read_text().replace(
        "- topic: /scan", "- topic: /scan\n      type: std_msgs/msg/String"))
    with _start_node(ros_env):  # the fixture node: subscribes /scan as sensor_msgs/LaserScan
        _wait_for_subscriber("/scan")
        t0 = time.monotonic()
        res = replay(ros_env, string_bag(tmp_path / "s"), "--out", tmp_path / "out", contract=contract)
        elapsed = time.monotonic() - t0
    line = one_line_error(res, "gaitstab replay: error: ")
    assert "topic /scan: the bag has std_msgs/msg/String, the graph subscribes sensor_msgs/msg/LaserScan" in line
    assert "no subscriber" not in line
    assert elapsed < 10, elapsed  # the discovery timeout is 30 s: it was not waited for
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- gaitstab demo
def test_demo_unwritable_out_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    res = run(ros_env, *GAITSTAB, "demo", "--bag", str(scan_bag(tmp_path / "in")), "--out", str(blocker / "demo"),
              "--graph", str(graph), "--contract", str(FIXTURES / "replay_scan.yaml"))
    assert f"{blocker} is not a folder" in one_line_error(res, "gaitstab demo: error: --out ")
    assert not marker.exists()


def test_demo_truncated_bag_fails_before_the_graph(ros_env, tmp_path, marker_graph):
    graph, marker = marker_graph
    bad = truncated(scan_bag(tmp_path / "in"), tmp_path / "cut")
    res = run(ros_env, *GAITSTAB, "demo", "--bag", str(bad), "--out", str(tmp_path / "demo"), "--graph", str(graph),
              "--contract", str(FIXTURES / "replay_scan.yaml"))
    assert str(bad) in one_line_error(res, "gaitstab demo: error: ")
    assert not marker.exists() and not (tmp_path / "demo").exists()


# ----------------------------------------------------------------------------- gaitstab launch
@pytest.mark.parametrize(("params", "fragment"), [
    ("/stability_predictr:\n  ros__parameters:\n    threads: 1\n",
     "did you mean '/stability_predictor' for '/stability_predictr'?"),
    ("/stability_predictor:\n  ros__parameters:\n    threads: 1\n   x: 2\n", "p.yaml:4:"),
    ("/stability_predictor:\n  ros__parameters:\n    on_off: [1, 0.5]\n", "mixes integers and floats"),
])
def test_launch_checks_params_files_before_starting_anything(ros_env, tmp_path, marker_graph, params, fragment):
    graph, marker = marker_graph
    (tmp_path / "p.yaml").write_text(params)
    graph.write_text("graph: {name: marker}\nnodes:\n"
                     "  - {name: first, executable: marker_node.py}\n"
                     "  - {name: stability_predictor, executable: marker_node.py, params: p.yaml}\n")
    res = run(ros_env, *GAITSTAB, "launch", str(graph), timeout=60)
    assert fragment in one_line_error(res, "gaitstab launch: error: ")
    assert not marker.exists()


# ----------------------------------------------------------------------------- a node and its params file
def node(env, module: str, params: Path, name: str, timeout=120) -> subprocess.CompletedProcess:
    return run(env, sys.executable, "-m", module, "--ros-args", "--params-file", str(params), "-r",
               f"__node:={name}", timeout=timeout)


@pytest.mark.parametrize(("text", "fragment"), [
    ("/leg_tracker:\n  ros__parameters:\n    seed: 1\n   laser_x: 0.0\n", "p.yaml:4:4: invalid YAML in params file"),
    ("/leg_tracker:\n  ros__parameters:\n    ignore_circles: [0, 0.5, 0.1]\n", "p.yaml:3: parameter 'ignore_circles'"),
    ("/leg_tracker:\n  ros__parameters:\n", "p.yaml:2: section '/leg_tracker' must contain only"),
])
def test_node_rejects_a_params_file_rcl_cannot_parse_in_one_line(ros_env, tmp_path, text, fragment):
    params = tmp_path / "p.yaml"
    params.write_text(text)
    res = node(ros_env, "gaitstab_nodes.leg_tracker_node", params, "leg_tracker")
    line = one_line_error(res, "[leg_tracker] cannot start: ")
    assert fragment in line and "RCLError" not in res.stderr


def test_node_rejects_a_params_file_without_its_section(ros_env, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/com_estimatr:\n  ros__parameters:\n    depth_min: 0.2\n")
    res = node(ros_env, "gaitstab_nodes.com_estimator_node", params, "com_estimator")
    line = one_line_error(res, "[com_estimator] cannot start: ")
    assert "no section for node '/com_estimator'" in line and "did you mean '/com_estimator' for '/com_estimatr'" in line


def test_node_rejects_depth_min_above_depth_max(ros_env, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/com_estimator:\n  ros__parameters:\n    depth_min: 5.0\n    depth_max: 4.0\n")
    res = node(ros_env, "gaitstab_nodes.com_estimator_node", params, "com_estimator")
    assert "'depth_min' = 5.0 must be below 'depth_max' = 4.0" in one_line_error(res, "[com_estimator] cannot start: ")


def test_stability_predictor_rejects_a_misspelt_section(ros_env, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text((ROOT / "config" / "stability_predictor.yaml").read_text().replace(
        "/stability_predictor:", "/stability_predictr:"))
    assert "/stability_predictr:" in params.read_text()
    res = node(ros_env, "gaitstab_nodes.stability_node", params, "stability_predictor", timeout=180)
    line = one_line_error(res, "[stability_predictor] cannot start: ")
    assert "did you mean '/stability_predictor' for '/stability_predictr'?" in line
