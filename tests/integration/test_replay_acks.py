"""Lockstep waits for the graph to acknowledge camera messages (issue 16, item 2) over real DDS.

The stand-in is tests/fixtures/slow_camera_node.py: it takes 30 ms over each camera message, serves a scan that
is ready beside a camera message first (the executor race of docs/two_hosts.md, "Lockstep across hosts", made
certain), and answers each scan with the number of camera messages it has consumed. A replay that publishes a
scan only once every camera message before it is acknowledged gets, for every scan, exactly the count of camera
messages ahead of it in the bag - repeated stamps and a burst longer than the node's sensor-data queue included;
without the acknowledgements the same bag gives smaller counts. A missing acknowledgement fails the run (exit
1) and is named in the summary.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.bag import BagReader, BagWriter, typestore
from test_replay import FIXTURES, GAITSTAB, write_scan_bag

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

CONTRACT = FIXTURES / "replay_camera_ack.yaml"
ACK = "/slow_camera/consumed"
CAMERA = "/camera/depth/camera_info"
N_SCANS = 30
BURST_AT, BURST = 10, 8  # before scan 10, 8 camera messages: more than the node's keep-last 5 queue
SHARED_STAMP = 2  # before every 5th scan from the 2nd, the two camera messages carry one stamp


@pytest.fixture(scope="module")
def camera_bag(tmp_path_factory) -> tuple[Path, list[int], list[int]]:
    """Scans at 20 Hz, each preceded by 2 camera_info messages (8 before scan 10; a pair with one stamp before
    scans 2, 7, 12, ...). Returns the bag, the camera messages ahead of each scan, and the camera stamps."""
    tmp = tmp_path_factory.mktemp("bags")
    write_scan_bag(tmp / "scans", n=N_SCANS)
    ts = typestore()
    Info, Header, Time, Roi = (ts.types[t] for t in ("sensor_msgs/msg/CameraInfo", "std_msgs/msg/Header",
                                                     "builtin_interfaces/msg/Time", "sensor_msgs/msg/RegionOfInterest"))
    path = tmp / "camera_and_scans"
    ahead, stamps = [], []
    with BagReader(tmp / "scans") as scans, BagWriter(path) as w:
        for i, raw in enumerate(scans.messages(["/scan"])):
            n = BURST if i == BURST_AT else 2
            for k in range(n):
                t = raw.timestamp - (n - k) * 1_000_000  # 1 ms apart, before the scan
                stamp = raw.timestamp - 20_000_000 if i % 5 == SHARED_STAMP else t
                sec, nsec = divmod(stamp, 1_000_000_000)
                msg = Info(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="camera_depth_optical_frame"),
                           height=48, width=64, distortion_model="plumb_bob", d=np.zeros(5),
                           k=np.array([50.0, 0, 32, 0, 50, 24, 0, 0, 1]), r=np.eye(3).ravel(),
                           p=np.array([50.0, 0, 32, 0, 0, 50, 24, 0, 0, 0, 1, 0]), binning_x=0, binning_y=0,
                           roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
                w.write_msg(CAMERA, t, msg)
                stamps.append(stamp)
            w.write(raw.topic, raw.msgtype, raw.timestamp, raw.data)
            ahead.append(len(stamps))
    return path, ahead, stamps


def _replay(env, bag, tmp_path, *extra, contract=CONTRACT, timeout=180) -> tuple[subprocess.CompletedProcess, dict]:
    summary = tmp_path / "s.json"
    res = subprocess.run(GAITSTAB + ["replay", str(bag), "--out", str(tmp_path / "out"), "--contract", str(contract),
                                     "--summary-json", str(summary), *extra],
                         env=env, capture_output=True, text=True, timeout=timeout)
    assert summary.exists(), res.stdout[-3000:] + res.stderr[-3000:]
    return res, json.loads(summary.read_text())


def _consumed_per_scan(bag: Path) -> list[int]:
    """Each gait_state's ``left.x`` (camera messages the node had consumed), in stamp order."""
    with BagReader(bag) as b:
        return [int(m.left.x) for _, m in b.decoded(["/gait_state"])]


def _node(env, *params) -> NodeProcess:
    cmd = [sys.executable, str(FIXTURES / "slow_camera_node.py"), "--ros-args", "-p", "use_sim_time:=true"]
    for p in params:
        cmd += ["-p", p]
    return node_process(env, *cmd, ready="ready: acknowledging")


def test_each_scan_waits_until_the_camera_messages_before_it_are_acknowledged(ros_env, camera_bag, tmp_path):
    bag, ahead, stamps = camera_bag
    res, s = _replay(ros_env, bag, tmp_path, "--graph", str(FIXTURES / "graph_camera_ack.yaml"))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert s["messages_in"] == {CAMERA: len(stamps), "/scan": N_SCANS}
    assert s["messages_out"] == {"/gait_state": N_SCANS}
    assert s["timeouts"] == 0 and s["inputs_without_outputs"] == 0 and s["inputs_not_acknowledged"] == 0, s
    assert s["unexpected_acks"] == {} and s["undelivered_inputs"] == {}
    assert "inputs not acknowledged: 0" in res.stdout
    # every camera message ahead of a scan was consumed before the scan was served, none lost to the queue
    assert _consumed_per_scan(tmp_path / "out") == ahead


def test_without_acknowledgements_the_race_shows(ros_env, camera_bag, tmp_path):
    """The control: the same bag and node, the contract without ``ack``: scans overtake camera messages."""
    bag, ahead, _ = camera_bag
    contract = tmp_path / "no_ack.yaml"
    contract.write_text(CONTRACT.read_text().replace(f"      ack: {ACK}\n", ""))
    with _node(ros_env):
        res, s = _replay(ros_env, bag, tmp_path, contract=contract)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    got = _consumed_per_scan(tmp_path / "out")
    assert len(got) == N_SCANS and any(g < a for g, a in zip(got, ahead)), (got, ahead)


def test_a_missing_acknowledgement_fails_the_run_and_is_named(ros_env, camera_bag, tmp_path):
    bag, ahead, stamps = camera_bag
    with _node(ros_env, "skip_ack_every:=7"):
        res, s = _replay(ros_env, bag, tmp_path)
        skipped = sorted(stamps[k - 1] for k in range(7, len(stamps) + 1, 7))  # the node consumes in bag order
        assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
        assert s["inputs_not_acknowledged"] == len(skipped)
        assert [e["stamp_ns"] for e in s["inputs_not_acknowledged_examples"]] == skipped
        assert all(e == {"input": CAMERA, "stamp_ns": e["stamp_ns"], "missing": {ACK: 1}}
                   for e in s["inputs_not_acknowledged_examples"])
        assert s["timeouts"] == len(skipped)  # each waited for once (the contract's 1 s of silence), then left
        assert s["inputs_without_outputs"] == 0 and s["messages_out"] == {"/gait_state": N_SCANS}
        assert f"inputs not acknowledged: {len(skipped)}" in res.stdout
        assert f"{CAMERA} stamp {skipped[0]}: missing {{'{ACK}': 1}}" in res.stdout
        assert _consumed_per_scan(tmp_path / "out") == ahead  # the waits still held every scan back
        # realtime neither waits for acknowledgements nor counts them
        res, s = _replay(ros_env, bag, tmp_path, "--mode", "realtime")
        assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
        assert s["inputs_not_acknowledged"] == 0 and s["timeouts"] == 0 and s["unexpected_acks"] == {}


def test_no_publisher_of_the_ack_topic_fails_clearly(ros_env, camera_bag, tmp_path):
    """A graph that does not acknowledge (here: the scan_to_gait fixture) is an error at discovery, named."""
    bag, _, _ = camera_bag
    contract = tmp_path / "c.yaml"
    contract.write_text(CONTRACT.read_text().replace("discovery_timeout: 30.0", "discovery_timeout: 3.0"))
    with node_process(ros_env, sys.executable, str(FIXTURES / "scan_to_gait_node.py"), "--ros-args", "-p",
                      "use_sim_time:=true"):
        res = subprocess.run(GAITSTAB + ["replay", str(bag), "--out", str(tmp_path / "o"), "--contract",
                                         str(contract)], env=ros_env, capture_output=True, text=True, timeout=90)
    assert res.returncode == 2, res.stdout[-3000:] + res.stderr[-3000:]
    assert f"no publisher of {ACK} (acknowledges {CAMERA})" in res.stderr and "Traceback" not in res.stderr
