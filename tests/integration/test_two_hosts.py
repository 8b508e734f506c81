"""The graph split over two hosts (issue 18, item 3): ``scripts/two_hosts.py`` in two network namespaces joined
by a veth pair, the camera box's com_estimator talking DDS to the main PC's leg_tracker and predictor.

One run of the script (the first 20 s of the sample walk, about 35 s here): it must exit 0, give outputs equal
to the one-host replay of the same bag (``compare_bags --rtol 0``), report the cross-host latencies, keep the
traffic on the veth, and leave no namespace, veth or process behind. Skipped (with the reason) without root or
where ``ip netns`` does not work (the script exits 77 there).

The race that once made the outputs differ under load (docs/two_hosts.md, "Lockstep across hosts": the
com_estimator's executor serving a gait_state before camera messages that had reached it microseconds earlier)
is closed: the replay publishes a scan only once the com_estimator has acknowledged every camera message before
it. The run uses ``--trace-com``, which logs the order the com_estimator serves its inputs in: no camera message
may be served after the gait_state it precedes, and the outputs must be equal, loaded machine or not.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "two_hosts.py"
SKIPPED = 77

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(240)]


def _netns() -> list[str]:
    res = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True)
    return [line.split()[0] for line in res.stdout.splitlines() if line.strip()]


def _links() -> str:
    return subprocess.run(["ip", "-o", "link", "show"], capture_output=True, text=True).stdout


def _processes_mentioning(text: str) -> list[str]:
    out = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            cmd = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmd and int(cmdline.parent.name) != os.getpid():
            out.append(f"{cmdline.parent.name}: {cmd[:200]}")
    return out


@pytest.fixture(scope="module")
def two_hosts_run(tmp_path_factory):
    if os.geteuid() != 0:
        pytest.skip("needs root: the script creates network namespaces and a veth pair")
    if shutil.which("ip") is None:
        pytest.skip("needs the ip command (iproute2)")
    tmp = tmp_path_factory.mktemp("two_hosts")
    summary = tmp / "summary.json"
    before = set(_netns())
    cmd = [sys.executable, str(SCRIPT), "--seconds", "20", "--timeout", "200", "--out", str(tmp / "out"),
           "--json", str(summary), "--trace-com"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=230, cwd=str(ROOT))
    output = res.stdout[-6000:] + res.stderr[-3000:]
    if res.returncode == SKIPPED:
        pytest.skip(res.stdout.strip().splitlines()[-1] if res.stdout.strip() else "scripts/two_hosts.py exit 77")
    data = json.loads(summary.read_text()) if summary.is_file() else {}
    return res, output, data, before


def _ran(data, output) -> None:
    """The run itself went through (a replay failure or a timeout is never excused)."""
    assert data.get("status") in ("ok", "failed"), output
    assert data["replay_two_hosts"]["exit"] == 0 and data["replay_one_host"]["exit"] == 0, output


def test_exit_0_and_outputs_equal_to_one_host(two_hosts_run):
    res, output, data, _ = two_hosts_run
    _ran(data, output)
    trace = data["com_trace"]
    # the camera messages ahead of a scan are consumed (acknowledged) before its gait_state exists
    assert trace["callbacks"] > 1000 and trace["served_after_the_gait_state"] == 0, trace
    assert trace["received_after_the_gait_state"] == 0, trace
    assert data["compare"]["equal"], (data["compare"]["output"], trace)
    assert res.returncode == 0, output
    assert data["status"] == "ok", output
    for key in ("replay_two_hosts", "replay_one_host"):
        s = data[key]["summary"]
        assert data[key]["exit"] == 0, output
        assert s["timeouts"] == 0 and s["inputs_without_outputs"] == 0, s
        assert s["inputs_not_acknowledged"] == 0 and s["messages_in"]["/camera/depth/image_raw"] > 0, s
        assert s["messages_out"]["/com_state"] == s["messages_in"]["/scan"] > 600, s


def test_cross_host_latencies_reported(two_hosts_run):
    res, output, data, _ = two_hosts_run
    _ran(data, output)
    lat = data["latency"]
    for key in ("com_state", "fall_risk", "gait_state_main_to_camera", "com_state_camera_to_main"):
        s = lat[key]
        assert s is not None and s["n"] > 600, (key, s)
        for q in ("median_ms", "p95_ms", "max_ms"):
            assert math.isfinite(s[q]) and s[q] < 10_000, (key, s)
        assert s["median_ms"] <= s["p95_ms"] <= s["max_ms"], (key, s)
    # the com_state's way back is part of the fall_risk's: a fall_risk needs the com_state of its scan
    assert lat["fall_risk"]["median_ms"] > lat["com_state_camera_to_main"]["median_ms"]
    assert "latency [ms]" in res.stdout and "com_state" in res.stdout and "fall_risk" in res.stdout


def test_traffic_kept_on_the_veth(two_hosts_run):
    res, output, data, _ = two_hosts_run
    _ran(data, output)
    t = data["traffic"]
    assert t["kept_on_veth"], t
    assert t["shm_segments_mapped"] == []
    assert t["udp_socket_addresses"] == {"camera_box": ["10.213.0.1"], "main_pc": ["10.213.0.2"]}
    assert t["during_replay"]["main_to_camera_bytes"] >= sum(t["camera_payload_bytes_in_bag"].values()) > 0
    assert data["nodes_seen_ok"], data["nodes_seen"]
    for host in ("camera_box", "main_pc"):
        assert sorted(data["topology"][host]["links"]) == sorted(["lo", data["veth"][host]])


def test_namespaces_veth_and_processes_gone(two_hosts_run):
    res, output, data, before = two_hosts_run
    assert data, output
    assert data.get("cleanup", {}).get("ok"), data.get("cleanup")
    names = data["cleanup"]["namespaces"]
    veths = data["cleanup"]["veth"]
    assert names and veths
    left = set(_netns()) - before
    assert not [n for n in names if n in left or n in _netns()], _netns()
    links = _links()
    assert not [v for v in veths if v in links], links
    assert not _processes_mentioning(data["tmp"]), _processes_mentioning(data["tmp"])
    assert not Path(data["tmp"]).exists()
