"""Fault injection on the whole launched graph: a node killed mid-replay, a burst of NaN scans, a message
of the wrong type on an input topic. The predictor must say UNKNOWN, never crash, never SAFE on bad input."""

import dataclasses
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.bag import BagReader, BagWriter, read_topic

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(400)]
ROOT = Path(__file__).resolve().parents[2]
UNKNOWN, SAFE = 2, 0
LEGS_STALE = 2


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory) -> Path:
    """20 s of the sample subject, with scans 300..340 replaced by all-NaN ranges (a sensor fault)."""
    from gaitstab_ros.rostools.cdr import from_cdr, to_cdr
    from gaitstab_ros.sim.dataset import sample_subject
    from gaitstab_ros.sim.session import simulate_session

    tmp = tmp_path_factory.mktemp("faults")
    clean = tmp / "clean"
    simulate_session(sample_subject(), 20.0, 5, clean)
    out = tmp / "nan_burst"
    with BagReader(clean) as b, BagWriter(out) as w:
        k = 0
        for m in b.messages():
            data = m.data
            if m.topic == "/scan":
                if 300 <= k < 340:
                    scan = from_cdr(m.data, m.msgtype)
                    scan.ranges = [float("nan")] * len(scan.ranges)
                    data = to_cdr(scan)
                k += 1
            w.write(m.topic, m.msgtype, m.timestamp, data)
    return out


def _graph():
    from gaitstab_ros.launch import load_graph

    return dataclasses.replace(load_graph(ROOT / "config" / "graph.yaml"), use_sim_time=True)


def _contract():
    from gaitstab_ros.replay.contract import load_contract

    return dataclasses.replace(load_contract(ROOT / "config" / "replay.yaml"), timeout=1.0)


def test_kill_nan_burst_and_wrong_type(ros_env, short_walk, tmp_path):
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    from gaitstab_ros.rostools.replay import Replayer
    from gaitstab_ros.launch import Supervisor

    logs = []
    out = tmp_path / "out"
    with Supervisor(_graph(), env=ros_env, log=logs.append) as sup:
        # a foreign publisher of the wrong type on an input topic (DDS will not match it; nothing may crash)
        ctx = Context()
        rclpy.init(args=[], context=ctx)
        intruder = rclpy.create_node("intruder", context=ctx)
        bad_pub = intruder.create_publisher(String, "/com_state_wrong", 10)
        wrong = intruder.create_publisher(String, "/scan", 10)
        stats = {}

        def replay():
            with Replayer(_contract()) as rep:
                stats["s"] = rep.run(short_walk, out, mode="realtime", rate=1.0)

        th = threading.Thread(target=replay)
        th.start()
        # wait until the graph answers, then kill the leg tracker once (kill -9): the launcher respawns it
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not any("gait_state" in l or "[leg_tracker]" in l for l in logs):
            time.sleep(0.1)
        time.sleep(6.0)  # well into the walk, after the NaN burst (scans 300..340 at ~35 Hz = 8.5..9.5 s)
        for _ in range(5):
            wrong.publish(String(data="not a scan"))
        victim = sup.pids()["leg_tracker"]
        os.kill(victim, signal.SIGKILL)
        t_kill = time.monotonic()
        while time.monotonic() - t_kill < 30 and sup.pids().get("leg_tracker") in (None, victim):
            time.sleep(0.05)
        assert sup.pids().get("leg_tracker") not in (None, victim), "leg_tracker was not respawned"
        th.join(timeout=120)
        assert not th.is_alive()
        codes = sup.exit_codes()
        intruder.destroy_node()
        rclpy.shutdown(context=ctx)
        alive = sup.pids()
    assert set(alive) == {"leg_tracker", "com_estimator", "stability_predictor"}, "a node died"
    assert codes["leg_tracker"] == [-9] and not codes.get("com_estimator") and not codes.get("stability_predictor")
    fr = read_topic(out, "/fall_risk")
    gs = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in read_topic(out, "/gait_state")}
    states = np.array([m.state for _, m in fr])
    reasons = np.array([m.reasons for _, m in fr])
    # during the gap the predictor says UNKNOWN because the legs are stale, not SAFE
    assert np.any((states == UNKNOWN) & (reasons & LEGS_STALE > 0))
    # the respawned tracker says so in its messages (a new session_id), and no decision after it uses a
    # window reaching back before the restart
    order = sorted(gs)
    sessions = [gs[k].session_id for k in order]
    assert 0 not in sessions and len(set(sessions)) == 2 and sessions[0] != sessions[-1]
    new = [k for k in order if gs[k].session_id == sessions[-1]]
    since_restart = {k: i + 1 for i, k in enumerate(new)}
    for _, m in fr:
        k = (m.header.stamp.sec, m.header.stamp.nanosec)
        if k in since_restart:
            assert m.frames_in_window <= since_restart[k], (k, m)
    # NaN scans: the tracker reports LOST and the predictor never says SAFE on them
    with BagReader(short_walk) as b:
        scans = [from_scan for from_scan in b.decoded(["/scan"])]
    nan_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in scans[300:340]}
    blind = [gs[k] for k in nan_stamps if k in gs]
    assert blind and all(g.status != 0 and not g.left.visible and not g.right.visible for g in blind)
    # the predictor may trust a coasting tracker for max_input_age (0.25 s), never longer
    first = min(nan_stamps)
    for _, m in fr:
        k = (m.header.stamp.sec, m.header.stamp.nanosec)
        late = (k[0] - first[0]) + (k[1] - first[1]) * 1e-9 > 0.3
        if k in nan_stamps and late:
            assert m.state == UNKNOWN, m
