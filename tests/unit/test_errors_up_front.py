"""Errors up front (issue 16, item 6), the pure checks: one-line YAML errors with file and line, params
files as rcl reads them, sections that match no node (with a did-you-mean), cross-parameter checks, output
paths that cannot be written, input bags that are empty, truncated or of the wrong type."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.bag import BagError, BagReader, BagWriter, typestore
from gaitstab_ros.params import (ParameterError, YamlFileError, check_params_file, check_params_sections,
                                 read_params_file, read_yaml)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def one_line(exc: pytest.ExceptionInfo) -> str:
    msg = str(exc.value)
    assert "\n" not in msg, msg
    return msg


# ----------------------------------------------------------------------------- YAML errors: one line, file:line:col
@pytest.mark.parametrize(("text", "line", "problem"), [
    ("/leg_tracker:\n  ros__parameters:\n    a: 1\n   b: 2\n", 4, "expected <block end>"),
    ("/leg_tracker:\n  ros__parameters:\n    a: [1, 2\n", 4, "expected ',' or ']'"),
    ("/leg_tracker:\n  ros__parameters:\n    a: 1\n    a: 2\n", 4, "duplicate key 'a'"),
    ("\tx: 1\n", 1, "cannot start any token"),
])
def test_yaml_error_is_one_line_with_file_and_line(tmp_path, text, line, problem):
    path = write(tmp_path, "p.yaml", text)
    with pytest.raises(ParameterError) as exc:
        read_params_file(path, "leg_tracker")
    msg = one_line(exc)
    assert msg.startswith(f"{path}:{line}:") and "invalid YAML in params file" in msg and problem in msg


def test_read_yaml_names_the_file_for_unreadable_and_non_utf8(tmp_path):
    with pytest.raises(YamlFileError, match="cannot read graph file .*absent.yaml"):
        read_yaml(tmp_path / "absent.yaml", "graph file")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"a: \xe9\n")
    with pytest.raises(YamlFileError, match="not UTF-8 text"):
        read_yaml(bad)


def test_graph_file_and_contract_yaml_errors_are_one_line(tmp_path):
    from gaitstab_ros.launch import GraphError, load_graph
    from gaitstab_ros.replay.contract import ContractError, load_contract

    g = write(tmp_path, "g.yaml", "graph: {name: g}\nnodes:\n  - name: n\n   module: x\n")
    with pytest.raises(GraphError) as exc:
        load_graph(g)
    assert one_line(exc).startswith(f"{g}:4:")
    c = write(tmp_path, "c.yaml", "replay:\n  inputs: [{topic: /scan}\n")
    with pytest.raises(ContractError) as exc:
        load_contract(c)
    assert one_line(exc).startswith(f"{c}:3:") and "invalid YAML in replay contract" in str(exc.value)


def test_exponent_floats_are_floats_as_for_rcl(tmp_path):
    path = write(tmp_path, "p.yaml", "/n:\n  ros__parameters:\n    a: 1e3\n    b: [1.0e-3, 2E2]\n")
    assert read_params_file(path, "n") == {"a": 1000.0, "b": [0.001, 200.0]}


# ----------------------------------------------------------------------------- what rcl's parser rejects
@pytest.mark.parametrize(("body", "line", "fragment"), [
    ("    a: [1, 2.5]\n", 3, "mixes integers and floats"),
    ("    a: [true, x]\n", 3, "mixes bool and str"),
    ("    a: [[1.0], [2.0]]\n", 3, "nested lists"),
    ("    a:\n      b: [1, 0.5]\n", 4, "parameter 'a.b'"),
])
def test_values_rcl_cannot_parse(tmp_path, body, line, fragment):
    path = write(tmp_path, "p.yaml", "/n:\n  ros__parameters:\n" + body)
    with pytest.raises(ParameterError) as exc:
        check_params_file(path)
    msg = one_line(exc)
    assert msg.startswith(f"{path}:{line}:") and fragment in msg


@pytest.mark.parametrize(("text", "fragment"), [
    ("", "got nothing"),
    ("[1, 2]\n", "got a list"),
    ("/n:\n  ros__parameters:\n", "only a 'ros__parameters' mapping"),
    ("/n:\n  ros__parameters: {a: 1}\n  extra: 2\n", "only a 'ros__parameters' mapping"),
    ("/n: 3\n", "must map to 'ros__parameters'"),
])
def test_params_file_structure(tmp_path, text, fragment):
    with pytest.raises(ParameterError) as exc:
        check_params_file(write(tmp_path, "p.yaml", text))
    assert fragment in one_line(exc)


# ----------------------------------------------------------------------------- sections for no node
def test_a_section_for_no_node_is_an_error_with_did_you_mean(tmp_path):
    path = write(tmp_path, "p.yaml", "/stability_predictr:\n  ros__parameters:\n    threads: 1\n")
    with pytest.raises(ParameterError) as exc:
        read_params_file(path, "stability_predictor")
    msg = one_line(exc)
    assert "no section for node '/stability_predictor'" in msg and "'/stability_predictr'" in msg
    assert "did you mean '/stability_predictor'" in msg


@pytest.mark.parametrize("key", ["/stability_predictor", "stability_predictor", "/**", "'**'", "/*"])
def test_own_name_and_wildcards_match(tmp_path, key):
    path = write(tmp_path, "p.yaml", f"{key}:\n  ros__parameters:\n    threads: 2\n")
    assert read_params_file(path, "/stability_predictor") == {"threads": 2}
    assert check_params_sections(path, "stability_predictor")


def test_sections_merge_in_file_order_as_rcl_does(tmp_path):
    path = write(tmp_path, "p.yaml", "/n:\n  ros__parameters: {a: 1, b: 1}\n/**:\n  ros__parameters: {a: 2}\n")
    assert read_params_file(path, "n") == {"a": 2, "b": 1}


def test_launch_checks_each_nodes_params_file_with_did_you_mean(tmp_path):
    from gaitstab_ros.launch import GraphError, load_graph

    (tmp_path / "node.py").write_text("")
    write(tmp_path, "p.yaml", "/com_estimatr:\n  ros__parameters: {depth_min: 0.2}\n")
    g = write(tmp_path, "g.yaml", "graph: {name: g}\nnodes:\n  - {name: com_estimator, executable: node.py, "
                                  "params: p.yaml}\n")
    with pytest.raises(GraphError) as exc:
        load_graph(g)
    msg = one_line(exc)
    assert "no section for node '/com_estimator'" in msg and "did you mean '/com_estimator' for '/com_estimatr'" in msg
    # a section meant for another node of the graph is named, but not taken for a misspelling
    write(tmp_path, "p.yaml", "/leg_tracker:\n  ros__parameters: {seed: 1}\n")
    g.write_text("graph: {name: g}\nnodes:\n  - {name: leg_trackers, executable: node.py, params: p.yaml}\n"
                 "  - {name: leg_tracker, executable: node.py}\n")
    with pytest.raises(GraphError) as exc:
        load_graph(g)
    assert "no section for node '/leg_trackers'" in one_line(exc) and "did you mean" not in str(exc.value)


def test_launch_reports_params_yaml_errors_with_line(tmp_path):
    from gaitstab_ros.launch import GraphError, load_graph

    (tmp_path / "node.py").write_text("")
    p = write(tmp_path, "p.yaml", "/n:\n  ros__parameters:\n    a: [1, 2.5]\n")
    g = write(tmp_path, "g.yaml", "graph: {name: g}\nnodes:\n  - {name: n, executable: node.py, params: p.yaml}\n")
    with pytest.raises(GraphError) as exc:
        load_graph(g)
    assert one_line(exc).startswith(f"{p}:3:")


# ----------------------------------------------------------------------------- the node's own check of its argv
def test_node_argv_params_files_are_checked_before_rclpy(tmp_path):
    from gaitstab_nodes.params import check_params_args, process_node_name, ros_args_params_files

    good = write(tmp_path, "good.yaml", "/n:\n  ros__parameters: {a: 1.0}\n")
    bad = write(tmp_path, "bad.yaml", "/n:\n  ros__parameters:\n    a: 1\n   b: 2\n")
    argv = ["x", "--ros-args", "--params-file", str(good), "-r", "__node:=n", "--", "--params-file", "not-ros"]
    assert ros_args_params_files(argv) == [str(good)]
    assert process_node_name(argv) == "n"
    assert check_params_args(argv) is None
    assert check_params_args(["x", "--params-file", str(bad)]) is None  # not a ROS argument
    msg = check_params_args(["x", "--ros-args", "--params-file", str(bad)])
    assert msg.startswith(f"{bad}:4:") and "\n" not in msg
    msg = check_params_args(["x", "--ros-args", "--params-file", str(tmp_path / "absent.yaml")])
    assert "cannot read params file" in msg
    # what only rcl's own parser rejects comes back as one line too
    msg = check_params_args(["x", "--ros-args", "-r", "bad_remap"])
    assert msg.startswith("invalid ROS arguments:") and "\n" not in msg and "/project/src" not in msg


def test_node_declare_parameters_rejects_a_params_file_without_its_section(tmp_path, monkeypatch):
    import sys

    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from gaitstab_nodes.params import declare_parameters
    from gaitstab_ros.params import ParamSpec

    path = write(tmp_path, "p.yaml", "/test_eup_nod:\n  ros__parameters: {threads: 2}\n")
    monkeypatch.setattr(sys, "argv", ["x", "--ros-args", "--params-file", str(path)])
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        node = Node("test_eup_node", context=ctx)
        with pytest.raises(ParameterError, match="no section for node '/test_eup_node'.*did you mean"):
            declare_parameters(node, [ParamSpec("threads", 1, "threads")])
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


# ----------------------------------------------------------------------------- cross-parameter checks
@pytest.mark.parametrize(("overrides", "fragment"), [
    ({"depth_min": 5.0, "depth_max": 4.0}, "'depth_min' = 5.0 must be below 'depth_max'"),
    ({"depth_min": 4.0, "depth_max": 4.0}, "'depth_min' = 4.0 must be below 'depth_max'"),
    ({"torso_min_height": 2.5, "torso_max_height": 2.2}, "'torso_min_height'"),
    ({"com_roi_x": [-0.2, -1.4]}, "'com_roi_x'"),
    ({"com_roi_y": [0.5, 0.5]}, "'com_roi_y'"),
    ({"sync_tolerance": 0.5, "sync_max_age": 0.2}, "'sync_tolerance'"),
    ({"depth_half_window": 0, "depth_min_valid": 3}, "'depth_min_valid'"),
    ({"time_jump_tolerance": 0.5, "max_measurement_delay": 0.5}, "'time_jump_tolerance'"),
])
def test_com_estimator_cross_checks(overrides, fragment):
    from gaitstab_ros.com import config

    with pytest.raises(ParameterError, match=fragment.replace("(", r"\(")):
        config.load(None, overrides)
    values = {**config.defaults(), **overrides}
    with pytest.raises(ParameterError):
        config.build_pipeline(values)  # what the node runs at start-up


def test_com_estimator_shipped_config_passes():
    from gaitstab_ros.com import config

    config.build_pipeline(config.load(CONFIG / "com_estimator.yaml"))


@pytest.mark.parametrize(("overrides", "fragment"), [
    ({"on_threshold": 0.3, "off_threshold": 0.4}, "off_threshold <= on_threshold"),
    ({"pair_timeout": 0.3, "max_input_age": 0.25}, "'pair_timeout'"),
    ({"heartbeat_period": 0.3, "max_input_age": 0.25}, "heartbeat_period"),
    ({"heartbeat_period": 0.2, "deadline": 0.2, "max_input_age": 0.5}, "deadline"),
])
def test_stability_cross_checks(overrides, fragment):
    from gaitstab_ros.params import validate_all
    from gaitstab_ros.stability.config import PARAMS, monitor_config

    monitor_config(validate_all(PARAMS, {}))
    with pytest.raises(ParameterError, match=fragment):
        monitor_config(validate_all(PARAMS, overrides))


@pytest.mark.parametrize(("overrides", "fragment"), [
    ({"min_leg_separation": 0.5, "max_lateral_separation": 0.4}, "max_lateral_separation"),
    ({"user_x": 1.0, "user_start_radius": 0.5}, "start region"),
    ({"user_y": 2.0, "user_start_radius": 1.0, "user_max_offset": 2.0}, "start region"),
    ({"roi_x_min": 0.0, "roi_x_max": -0.1}, "region of interest is empty"),
])
def test_leg_tracker_cross_checks(overrides, fragment):
    from gaitstab_ros.legs.config import LegTrackerConfig

    with pytest.raises(ParameterError, match=fragment):
        LegTrackerConfig.default(**overrides)


def test_leg_tracker_start_region_reaching_into_the_roi_is_fine():
    from gaitstab_ros.legs.config import LegTrackerConfig

    # the start point outside the ROI, its disc reaching in: tracks can start
    cfg = LegTrackerConfig.default(user_x=-1.6, user_start_radius=0.5, user_max_offset=0.75)
    assert math.isclose(cfg.user_x, -1.6)
    LegTrackerConfig.from_file(CONFIG / "leg_tracker.yaml")
    LegTrackerConfig.from_file(CONFIG / "leg_tracker_room.yaml")


# ----------------------------------------------------------------------------- gaitstab doctor's config checks
def test_doctor_config_checks(tmp_path):
    from gaitstab_ros.cli.doctor_cmd import check_config_files

    write(tmp_path, "com_estimator.yaml", "/com_estimator:\n  ros__parameters:\n    depth_min: 5.0\n"
                                          "    depth_max: 4.0\n")
    write(tmp_path, "broken.yaml", "/leg_tracker:\n  ros__parameters:\n    seed: 1\n   x: 2\n")
    write(tmp_path, "typo.yaml", "/stability_predictr:\n  ros__parameters:\n    threads: 1\n")
    write(tmp_path, "mixed.yaml", "/leg_tracker:\n  ros__parameters:\n    ignore_circles: [0, 0.5, 0.1]\n")
    write(tmp_path, "ok.yaml", "/**:\n  ros__parameters:\n    use_sim_time: true\n")
    results = {r.name: r for r in check_config_files(tmp_path)}
    assert all("\n" not in r.line() for r in results.values())
    r = results["config com_estimator.yaml"]
    assert not r.ok and "'depth_min' = 5.0 must be below 'depth_max'" in r.detail
    r = results["config broken.yaml"]
    assert not r.ok and r.detail.startswith(f"{tmp_path / 'broken.yaml'}:4:")
    r = results["config typo.yaml"]
    assert not r.ok and "'/stability_predictr'" in r.detail and "did you mean '/stability_predictor'" in r.detail
    r = results["config mixed.yaml"]
    assert not r.ok and "mixes integers and floats" in r.detail
    assert results["config ok.yaml"].ok


def test_doctor_passes_the_shipped_configs():
    from gaitstab_ros.cli.doctor_cmd import check_config_files

    bad = [r.line() for r in check_config_files(CONFIG) if not r.ok]
    assert not bad, bad


# ----------------------------------------------------------------------------- output paths
def test_output_paths(tmp_path):
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.cli.replay_cmd import check_outputs, output_problem

    a_file = write(tmp_path, "file.txt", "x")
    assert output_problem(tmp_path / "new" / "deeper" / "out", "bag") is None
    assert output_problem(tmp_path / "s.json", "file") is None
    assert "is not a folder" in output_problem(a_file / "out", "bag")
    assert "is not a folder" in output_problem(a_file / "s.json", "file")
    assert output_problem(tmp_path, "file") == "is a folder, not a file"
    assert output_problem(a_file, "bag") == "exists and is not a folder"
    (tmp_path / "data").mkdir()
    write(tmp_path / "data", "precious.csv", "1")
    assert "is not a bag" in output_problem(tmp_path / "data", "bag")  # never deleted by the writer
    assert output_problem(tmp_path / "data", "folder") is None
    with pytest.raises(CliError) as exc:
        check_outputs([("--out", None, "bag"), ("--summary-json", a_file / "s.json", "file")])
    assert one_line(exc).startswith(f"--summary-json {a_file / 's.json'}: ")
    with pytest.raises(CliError, match="would replace the input bag"):
        check_outputs([("--out", tmp_path / "data", "bag")], [tmp_path / "data"])


def test_a_read_only_folder_is_found_by_trying(tmp_path, monkeypatch):
    import tempfile

    from gaitstab_ros.cli import replay_cmd

    def refuse(*args, **kwargs):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(tempfile, "TemporaryFile", refuse)
    assert replay_cmd.output_problem(tmp_path / "out", "bag") == f"cannot write in {tmp_path}: Read-only file system"


# ----------------------------------------------------------------------------- the input bag against the contract
def _scan(ts, t: int):
    LaserScan, Header, Time = (ts.types[n] for n in
                               ("sensor_msgs/msg/LaserScan", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    sec, nsec = divmod(t, 1_000_000_000)
    return LaserScan(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="laser"), angle_min=-1.5,
                     angle_max=1.5, angle_increment=0.01, time_increment=0.0, scan_time=0.05, range_min=0.05,
                     range_max=5.6, ranges=np.full(300, 2.0, np.float32), intensities=np.zeros(0, np.float32))


def scan_bag(path: Path, n: int = 200, topic: str = "/scan") -> Path:
    ts = typestore()
    with BagWriter(path, compress=False) as w:
        for i in range(n):
            w.write_msg(topic, 1_700_000_000_000_000_000 + i * 50_000_000, _scan(ts, 1_700_000_000_000_000_000 + i * 50_000_000))
    return path


def string_bag(path: Path, topic: str = "/scan") -> Path:
    String = typestore().types["std_msgs/msg/String"]
    with BagWriter(path) as w:
        for i in range(5):
            w.write_msg(topic, 1_700_000_000_000_000_000 + i, String(data="not a scan"))
    return path


@pytest.fixture
def contract():
    from gaitstab_ros.replay.contract import load_contract

    return load_contract(CONFIG / "replay.yaml")


def test_a_good_bag_passes(tmp_path, contract):
    from gaitstab_ros.replay.contract import check_bag

    check = check_bag(scan_bag(tmp_path / "b"), contract)
    assert check.input_types == {"/scan": "sensor_msgs/msg/LaserScan"} and check.counts == {"/scan": 200}
    assert "/camera/depth/image_raw" in check.absent and "200 /scan" in check.line()


def test_empty_bag_and_bag_without_inputs(tmp_path, contract):
    from gaitstab_ros.replay.contract import check_bag

    empty = tmp_path / "empty"
    with BagWriter(empty) as w:
        w.add_topic("/scan", "sensor_msgs/msg/LaserScan")
    with pytest.raises(BagError, match="the bag is empty"):
        check_bag(empty, contract)
    with pytest.raises(BagError, match="none of the replay contract's input topics") as exc:
        check_bag(scan_bag(tmp_path / "other", 3, topic="/front_scan"), contract)
    assert "/front_scan" in one_line(exc)


def test_bag_without_the_driving_input(tmp_path, contract):
    from gaitstab_ros.replay.contract import check_bag

    with pytest.raises(BagError, match="no messages on /scan"):  # found before the (wrong) camera type
        check_bag(string_bag(tmp_path / "cam", topic="/camera/depth/camera_info"), contract)


def test_wrong_type_on_an_input_topic(tmp_path, contract):
    from gaitstab_ros.replay.contract import check_bag

    with pytest.raises(BagError) as exc:
        check_bag(string_bag(tmp_path / "s"), contract)
    assert ("topic /scan: the bag has std_msgs/msg/String, the replay contract "
            f"({CONFIG / 'replay.yaml'}) expects sensor_msgs/msg/LaserScan") in one_line(exc)


def test_contract_input_type_key(tmp_path):
    from gaitstab_ros.replay.contract import ContractError, DEFAULT_INPUT_TYPES, parse_contract

    body = {"outputs": [{"topic": "/o", "type": "std_msgs/msg/String"}]}
    c = parse_contract({"replay": {**body, "inputs": [{"topic": "/scan"}, {"topic": "/x", "type": "a/msg/B"},
                                                      {"topic": "/y"}]}})
    assert [i.msgtype for i in c.inputs] == [DEFAULT_INPUT_TYPES["/scan"], "a/msg/B", None]
    with pytest.raises(ContractError, match="full type name"):
        parse_contract({"replay": {**body, "inputs": [{"topic": "/x", "type": "String"}]}})
    with pytest.raises(ContractError, match="twice"):
        parse_contract({"replay": {**body, "inputs": [{"topic": "/x"}, {"topic": "/x"}]}})


def test_truncated_and_corrupt_bags(tmp_path, contract):
    from gaitstab_ros.replay.contract import check_bag

    good = scan_bag(tmp_path / "good", 400)
    (mcap,) = good.glob("*.mcap")
    data = mcap.read_bytes()
    # cut short (a recording killed mid-write): fails to open
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "metadata.yaml").write_text((good / "metadata.yaml").read_text())
    (cut / mcap.name).write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as exc:
        check_bag(cut, contract)
    assert str(cut) in one_line(exc)
    # a chunk damaged in the middle, index intact: found by reading it through
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text((good / "metadata.yaml").read_text())
    mid = len(data) // 2
    (bad / mcap.name).write_bytes(data[:mid] + bytes(b ^ 0xFF for b in data[mid:mid + 4096]) + data[mid + 4096:])
    with BagReader(bad) as b:  # it opens
        assert b.topics()["/scan"].count == 400
    with pytest.raises(BagError) as exc:
        check_bag(bad, contract)
    assert str(bad) in one_line(exc)
