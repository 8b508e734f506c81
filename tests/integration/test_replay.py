"""The replay tool in lockstep through a fixture node over real DDS, in an isolated ROS_DOMAIN_ID."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.bag import BagReader, BagWriter, typestore

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
N_SCANS = 60


def write_scan_bag(path: Path, n: int = N_SCANS, stamps: list[int] | None = None, seed: int = 1) -> list[int]:
    """``n`` scans at 20 Hz with varying content and some dropouts (NaN/inf/0 like real drivers); bag time
    t0 + 50 ms steps, header stamps the same unless ``stamps`` gives them. Returns the header stamps."""
    ts = typestore()
    LaserScan, Header, Time = (ts.types[t] for t in
                               ("sensor_msgs/msg/LaserScan", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    rng = np.random.default_rng(seed)
    t0 = 1_700_000_000_000_000_000
    bag_times = [t0 + i * 50_000_000 for i in range(n)]
    stamps = list(bag_times if stamps is None else stamps)
    with BagWriter(path) as w:
        for t, stamp in zip(bag_times, stamps):
            r = rng.uniform(0.2, 4.0, 360).astype(np.float32)
            r[rng.random(360) < 0.05] = np.nan
            r[rng.random(360) < 0.05] = np.inf
            r[rng.random(360) < 0.05] = 0.0
            sec, nsec = divmod(stamp, 1_000_000_000)
            msg = LaserScan(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="laser"),
                            angle_min=-np.pi / 2, angle_max=np.pi / 2, angle_increment=np.pi / 359,
                            time_increment=0.0, scan_time=0.05, range_min=0.05, range_max=5.6,
                            ranges=r, intensities=np.zeros(0, np.float32))
            w.write_msg("/scan", t, msg)
    return stamps


@pytest.fixture(scope="module")
def scan_bag(tmp_path_factory) -> Path:
    """60 scans at 20 Hz (:func:`write_scan_bag`)."""
    path = tmp_path_factory.mktemp("bags") / "scans"
    write_scan_bag(path)
    return path


# repeated stamps (a driver that stamps two scans alike), and a scan stamped 0 (a driver without a clock yet)
REPEATS = {11: 10, 31: 30, 32: 30}
ZERO_AT = 40


@pytest.fixture(scope="module")
def odd_stamp_bag(tmp_path_factory) -> tuple[Path, list[int]]:
    path = tmp_path_factory.mktemp("bags") / "odd_stamps"
    stamps = [1_700_000_000_000_000_000 + i * 50_000_000 for i in range(N_SCANS)]
    for i, j in REPEATS.items():
        stamps[i] = stamps[j]
    stamps[ZERO_AT] = 0
    write_scan_bag(path, stamps=stamps)
    return path, stamps


def _start_node(env, *params) -> NodeProcess:
    """The scan_to_gait fixture node (tests/fixtures) with parameters ``params`` ("name:=value")."""
    cmd = [sys.executable, str(FIXTURES / "scan_to_gait_node.py"), "--ros-args", "-p", "use_sim_time:=true"]
    for p in params:
        cmd += ["-p", p]
    return node_process(env, *cmd)


def _replay(env, bag, out, summary, *extra, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run(GAITSTAB + ["replay", str(bag), "--out", str(out), "--mode", "lockstep",
                                      "--contract", str(FIXTURES / "replay_scan.yaml"),
                                      "--summary-json", str(summary), *extra],
                          env=env, capture_output=True, text=True, timeout=timeout)


def _contents(bag: Path) -> list[tuple[str, int, bytes]]:
    with BagReader(bag) as b:
        return [(m.topic, m.timestamp, m.data) for m in b.messages()]


def _header_stamps(bag: Path, topic: str) -> list[int]:
    with BagReader(bag) as b:
        return [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in b.decoded([topic])]


def test_lockstep_twice_gives_identical_outputs(ros_env, scan_bag, tmp_path):
    with _start_node(ros_env):
        runs = []
        for k in range(2):
            res = _replay(ros_env, scan_bag, tmp_path / f"out{k}", tmp_path / f"s{k}.json")
            assert res.returncode == 0, res.stdout + res.stderr
            runs.append(_contents(tmp_path / f"out{k}"))
            summary = json.loads((tmp_path / f"s{k}.json").read_text())
            assert summary["messages_in"] == {"/scan": N_SCANS}
            assert summary["messages_out"] == {"/gait_state": N_SCANS}
            assert summary["timeouts"] == 0
            assert summary["latency"]["/gait_state"]["n"] == N_SCANS
            assert "latency p50" in res.stdout
    assert runs[0] == runs[1]
    assert len(runs[0]) == N_SCANS
    # one output per scan, stamped with the scan's stamp, in order
    with BagReader(scan_bag) as b:
        in_stamps = [m.timestamp for m in b.messages()]
    assert [t for _, t, _ in runs[0]] == in_stamps


def test_lockstep_timeout_is_reported_not_hung(ros_env, scan_bag, tmp_path):
    with _start_node(ros_env, "drop_every:=10"):
        t0 = time.monotonic()
        res = _replay(ros_env, scan_bag, tmp_path / "out", tmp_path / "s.json")
        elapsed = time.monotonic() - t0
    assert res.returncode == 1, res.stdout + res.stderr  # timeouts make the run fail unless allowed
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["timeouts"] == N_SCANS // 10
    assert summary["timeout_examples"][0]["missing"] == {"/gait_state": 1}
    assert summary["messages_out"]["/gait_state"] == N_SCANS - N_SCANS // 10
    assert "lockstep timeouts: 6" in res.stdout
    assert elapsed < 60  # 6 timeouts of 1 s each, plus start-up


def test_replay_without_graph_fails_clearly(ros_env, scan_bag, tmp_path):
    contract = tmp_path / "c.yaml"
    contract.write_text((FIXTURES / "replay_scan.yaml").read_text().replace("discovery_timeout: 30.0",
                                                                            "discovery_timeout: 2.0"))
    res = subprocess.run(GAITSTAB + ["replay", str(scan_bag), "--out", str(tmp_path / "o"), "--contract",
                                     str(contract)], env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "graph not ready" in res.stderr and "subscriber of /scan" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


def test_replay_of_corrupt_bag_fails_clearly(ros_env, scan_bag, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9\n")
    res = subprocess.run(GAITSTAB + ["replay", str(bad), "--out", str(tmp_path / "o"), "--contract",
                                     str(FIXTURES / "replay_scan.yaml")], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2 and "bad" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


def test_replay_starts_the_graph_itself(ros_env, scan_bag, tmp_path):
    res = _replay(ros_env, scan_bag, tmp_path / "out", tmp_path / "s.json", "--graph",
                  str(FIXTURES / "graph_scan.yaml"))
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads((tmp_path / "s.json").read_text())["messages_out"] == {"/gait_state": N_SCANS}
    assert len(_contents(tmp_path / "out")) == N_SCANS


# -- lockstep that never lies (issue 16, item 2) ---------------------------------------------------------------
def _replay_through_node(env, bag, tmp_path, *params) -> tuple[subprocess.CompletedProcess, dict]:
    """A lockstep replay of ``bag`` through a fresh fixture node: the run and its summary."""
    with _start_node(env, *params):
        res = _replay(env, bag, tmp_path / "out", tmp_path / "s.json")
    assert (tmp_path / "s.json").exists(), res.stdout + res.stderr
    return res, json.loads((tmp_path / "s.json").read_text())


def test_repeated_stamps_and_stamp_zero_get_outputs_of_their_own(ros_env, odd_stamp_bag, tmp_path):
    """Each scan waits for its own gait_state, also when its stamp repeats an earlier one or is 0."""
    bag, stamps = odd_stamp_bag
    res, summary = _replay_through_node(ros_env, bag, tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    assert summary["messages_in"] == {"/scan": N_SCANS} and summary["messages_out"] == {"/gait_state": N_SCANS}
    assert summary["timeouts"] == 0 and summary["inputs_without_outputs"] == 0
    assert summary["unexpected_outputs"] == {}
    assert sorted(_header_stamps(tmp_path / "out", "/gait_state")) == sorted(stamps)


def test_a_lost_output_of_a_repeated_stamp_fails_loudly(ros_env, odd_stamp_bag, tmp_path):
    """The node drops every 12th scan: the 12th (index 11) repeats the stamp of the 11th, whose gait_state came.
    That scan must be a timeout and an input without its output, not be matched by its twin's output."""
    bag, stamps = odd_stamp_bag
    res, summary = _replay_through_node(ros_env, bag, tmp_path, "drop_every:=12")
    assert res.returncode == 1, res.stdout + res.stderr
    dropped = [stamps[i] for i in range(11, N_SCANS, 12)]
    assert summary["timeouts"] == len(dropped) and summary["inputs_without_outputs"] == len(dropped)
    assert [t["stamp_ns"] for t in summary["timeout_examples"]] == dropped
    assert [t["stamp_ns"] for t in summary["inputs_without_outputs_examples"]] == sorted(dropped)
    assert all(t["missing"] == {"/gait_state": 1} for t in summary["inputs_without_outputs_examples"])
    assert summary["messages_out"] == {"/gait_state": N_SCANS - len(dropped)}
    assert f"inputs without their outputs: {len(dropped)}" in res.stdout


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory) -> Path:
    """6 s of the simulated sample subject (scans, depth, camera_info, keypoints): the whole graph in seconds."""
    from gaitstab_ros.sim.dataset import sample_subject
    from gaitstab_ros.sim.session import simulate_session

    path = tmp_path_factory.mktemp("walk") / "walk6"
    simulate_session(sample_subject(), 6.0, 7, path)
    return path


def _hogs(n: int) -> list[NodeProcess]:
    return [node_process(os.environ, sys.executable, "-c", "while True: pass", name=f"cpu_hog_{k}") for k in range(n)]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_cpu_hogs_slow_the_replay_but_change_nothing(ros_env, short_walk, tmp_path):
    """The whole graph with the camera, in lockstep, alone and with a busy loop on every core: the same outputs
    (but the session ids, drawn anew at each start), no timeout, no input without its outputs."""
    from gaitstab_ros.replay import regression

    runs = []
    for k, hogged in enumerate((False, True)):
        hogs = _hogs(max(2, os.cpu_count() or 2)) if hogged else []
        try:
            res = subprocess.run(GAITSTAB + ["replay", str(short_walk), "--out", str(tmp_path / f"out{k}"),
                                             "--graph", str(ROOT / "config" / "graph.yaml"),
                                             "--summary-json", str(tmp_path / f"s{k}.json")],
                                 env=ros_env, capture_output=True, text=True, timeout=420)
        finally:
            for h in hogs:
                h.stop()
        assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
        summary = json.loads((tmp_path / f"s{k}.json").read_text())
        assert summary["timeouts"] == 0 and summary["inputs_without_outputs"] == 0, summary
        assert summary["undelivered_inputs"] == {}
        runs.append((summary, regression.extract(tmp_path / f"out{k}")))
    (alone, out_alone), (hogged, out_hogged) = runs
    n = alone["messages_in"]["/scan"]
    assert alone["messages_out"] == hogged["messages_out"] == {"/gait_state": n, "/com_state": n, "/fall_risk": n}
    assert regression.compare(out_alone, out_hogged) == []
    for key, values in out_alone.items():  # not only within tolerance: the same numbers
        assert np.array_equal(values, out_hogged[key], equal_nan=True), key
    assert out_alone["/com_state:measured"].sum() > 0.3 * n, "the camera was not used"


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_whole_graph_answers_repeated_stamps_and_stamp_zero_or_says_so(ros_env, short_walk, tmp_path):
    """The short walk with three scans repeating the previous scan's stamp and one stamped 0, through the whole
    graph (camera included): every scan gets its gait_state, com_state and fall_risk, or the run fails (exit 1)
    naming the inputs left without them."""
    odd = tmp_path / "walk_odd_stamps"
    n = 0
    stamps, prev = [], None
    with BagReader(short_walk) as b, BagWriter(odd) as w:
        inputs = ["/scan", "/camera/depth/image_raw", "/camera/depth/camera_info", "/body_keypoints"]
        for raw in b.messages(inputs):
            if raw.topic != "/scan":
                w.write(raw.topic, raw.msgtype, raw.timestamp, raw.data)
                continue
            msg = b.deserialize(raw)
            if n in (50, 120, 121):
                msg.header.stamp.sec, msg.header.stamp.nanosec = prev
            elif n == 160:
                msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 0
            prev = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            stamps.append(prev[0] * 1_000_000_000 + prev[1])
            n += 1
            w.write_msg("/scan", raw.timestamp, msg)
    res = subprocess.run(GAITSTAB + ["replay", str(odd), "--out", str(tmp_path / "out"),
                                     "--graph", str(ROOT / "config" / "graph.yaml"),
                                     "--summary-json", str(tmp_path / "s.json")],
                         env=ros_env, capture_output=True, text=True, timeout=420)
    summary = json.loads((tmp_path / "s.json").read_text())
    if res.returncode == 0:
        assert summary["messages_out"] == {"/gait_state": n, "/com_state": n, "/fall_risk": n}
        assert summary["inputs_without_outputs"] == 0 and summary["timeouts"] == 0
        for topic in ("/gait_state", "/com_state", "/fall_risk"):
            assert sorted(_header_stamps(tmp_path / "out", topic)) == sorted(stamps), topic
    else:  # loudly: exit 1, and the inputs without their outputs named
        assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
        assert summary["inputs_without_outputs"] > 0
        assert f"inputs without their outputs: {summary['inputs_without_outputs']}" in res.stdout
