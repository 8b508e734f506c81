"""The leg_tracker node over the replay tool in lockstep, in an isolated DDS domain.

One gait_state per scan, stamped with the scan's stamp, bad scans answered with LOST, and two runs of a freshly
started node give byte-identical outputs (seeded random numbers). A misspelt parameter stops the node with a
message and a non-zero exit code.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.bag import BagReader, BagWriter, typestore

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
NODE = [sys.executable, "-m", "gaitstab_nodes.leg_tracker_node", "--ros-args"]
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


def _start(env, *extra) -> subprocess.Popen:
    return subprocess.Popen(NODE + ["-p", "use_sim_time:=true", "--params-file", str(PARAMS), *extra], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(2)  # SIGINT: a clean exit 0
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.stdout.read() if proc.stdout else ""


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
        node = _start(ros_env)
        try:
            res = _replay(ros_env, bag, tmp_path / f"out{k}", tmp_path / f"s{k}.json")
        finally:
            log = _stop(node)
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
