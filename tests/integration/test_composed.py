"""Composed mode (issue 18 item 1): the graph's nodes in one process on one executor (``--compose``).

* The lockstep replay of a walk of the sample subject gives the same outputs composed as with one process per node:
  every message of /gait_state, /com_state and /fall_risk, in order per topic, with the same stamps and the same
  value in every field (floats bit for bit; ``scripts/compare_bags.py --rtol 0``). ``session_id`` is drawn anew each
  time a node starts, so it is checked to be one value per run instead.
* A misspelt parameter in a params file stops the composed graph with the same ``cannot start`` message as the
  node's own process gives, and one node's parameters (even a ``/**`` section) and remaps reach no other node.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from gaitstab_ros.bag import BagReader
from gaitstab_ros.launch.graph import CONTAINER_NAME

pytestmark = [pytest.mark.dds, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
GAITSTAB = [sys.executable, "-m", "gaitstab_ros.cli"]
WALK_S = 20.0  # of the sample subject: ~710 scans, past the predictor's 100-frame window; ~1 min for both runs
OUTPUTS = ("/gait_state", "/com_state", "/fall_risk")
WAIT_S = 90.0


@pytest.fixture(scope="module")
def walk(tmp_path_factory) -> Path:
    """The sample walk's subject, profile and seed, for WALK_S seconds (the simulator, deterministic)."""
    from gaitstab_ros.sim.dataset import SAMPLE_SEED, sample_subject
    from gaitstab_ros.sim.session import simulate_session

    path = tmp_path_factory.mktemp("composed") / "walk"
    simulate_session(sample_subject(), WALK_S, SAMPLE_SEED, path)
    return path


def _replay(env, bag: Path, out: Path, *extra: str) -> dict:
    summary = out.with_suffix(".json")
    res = subprocess.run(GAITSTAB + ["replay", str(bag), "--graph", str(CONFIG / "graph.yaml"), "--out", str(out),
                                     "--summary-json", str(summary), *extra],
                         env=env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    started = re.findall(r"\[gaitstab-launch\] started node '(\w+)'", res.stdout)
    return {"summary": json.loads(summary.read_text()), "started": started}


def _per_topic(bag: Path) -> dict[str, list]:
    with BagReader(bag) as r:
        return {t: [msg for _, msg in r.decoded([t])] for t in OUTPUTS}


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_composed_lockstep_replay_gives_the_multi_process_outputs(ros_env_module, walk, tmp_path):
    multi = _replay(ros_env_module, walk, tmp_path / "multi")
    composed = _replay(ros_env_module, walk, tmp_path / "composed", "--compose")
    assert multi["started"] == ["leg_tracker", "com_estimator", "stability_predictor"]
    assert composed["started"] == [CONTAINER_NAME]  # one process
    n = multi["summary"]["messages_in"]["/scan"]
    assert n > 600
    for run in (multi, composed):
        s = run["summary"]
        assert s["timeouts"] == 0 and s["inputs_without_outputs"] == 0, s
        assert s["messages_out"] == {t: n for t in OUTPUTS}, s
    a, b = _per_topic(tmp_path / "multi"), _per_topic(tmp_path / "composed")
    for topic in OUTPUTS:
        assert len(a[topic]) == len(b[topic]) == n, topic
        assert [_stamp(m) for m in a[topic]] == [_stamp(m) for m in b[topic]], topic  # same order per topic
        for run in (a, b):
            if hasattr(run[topic][0], "session_id"):  # one node instance per run: one session
                assert len({m.session_id for m in run[topic]}) == 1, topic
    # every field of every message (session_id aside), floats exactly
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "compare_bags.py"), str(tmp_path / "multi"),
                          str(tmp_path / "composed"), "--rtol", "0", "--all"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "RESULT: equal" in res.stdout, res.stdout + res.stderr


# ----------------------------------------------------------------------------- parameters stay with their node
def _graph(tmp_path: Path, legs_params: Path, legs_extra: str = "") -> Path:
    path = tmp_path / "graph.yaml"
    path.write_text(f"""graph: {{name: composed_test}}
nodes:
  - {{name: leg_tracker, module: gaitstab_nodes.leg_tracker_node, params: {legs_params}, required: true{legs_extra}}}
  - {{name: com_estimator, module: gaitstab_nodes.com_estimator_node, params: {CONFIG / 'com_estimator.yaml'},
     required: true}}
""")
    return path


def _cannot_start(env, graph: Path, *extra: str) -> tuple[str, str]:
    res = subprocess.run(GAITSTAB + ["launch", str(graph), *extra], env=env, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    assert "Traceback" not in res.stdout + res.stderr
    m = re.search(r"^\[(\w+)\] \[leg_tracker\] cannot start: (.*)$", res.stdout, re.M)
    assert m, res.stdout[-3000:]
    assert "required node" in res.stdout, res.stdout[-3000:]
    return m[1], m[2]


def test_a_misspelt_parameter_stops_the_composed_graph_as_it_stops_the_node(ros_env, tmp_path):
    params = tmp_path / "leg_tracker.yaml"
    text = (CONFIG / "leg_tracker.yaml").read_text()
    assert "particles_per_mode:" in text
    params.write_text(text.replace("particles_per_mode:", "particles_per_mod:", 1))
    graph = _graph(tmp_path, params)
    composed = _cannot_start(ros_env, graph, "--compose")
    separate = _cannot_start(ros_env, graph)
    assert composed[0] == CONTAINER_NAME and separate[0] == "leg_tracker"
    assert composed[1] == separate[1]  # word for word
    assert "particles_per_mod" in composed[1] and "did you mean" in composed[1], composed


def test_parameters_and_remaps_of_one_node_reach_no_other(ros_env, tmp_path):
    """A ``/**`` section would apply to every node it reached, and com_estimator declares no ``particles_per_mode``
    (an unknown parameter stops a node), so com_estimator starting proves that the file did not reach it; the
    remap of leg_tracker's gait_state leaves com_estimator's subscription where it was."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    params = tmp_path / "everyone.yaml"
    params.write_text("/**:\n  ros__parameters:\n    particles_per_mode: 77\n")
    graph = _graph(tmp_path, params, ", remap: {gait_state: /legs_only}")
    with node_process(ros_env, "launch", str(graph), "--compose", module="gaitstab_ros.cli", stop_timeout=15.0,
                      ready=r"\[com_estimator\]: CoM UKF") as proc:
        proc.wait_for(r"\[leg_tracker\]: tracking legs: 77 particles per leg", 10.0)
        context = Context()
        rclpy.init(args=[], context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node("composed_test_probe", context=context)

            def endpoints(kind: str, topic: str) -> set[str]:
                infos = getattr(node, f"get_{kind}_info_by_topic")(topic)
                return {i.node_name for i in infos}

            def seen():
                return (endpoints("publishers", "/legs_only") == {"leg_tracker"}
                        and "com_estimator" in endpoints("subscriptions", "/gait_state"))

            deadline = time.monotonic() + WAIT_S
            while not seen() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert seen(), (endpoints("publishers", "/legs_only"), endpoints("subscriptions", "/gait_state"))
            assert endpoints("publishers", "/gait_state") == set()  # leg_tracker's went to /legs_only
            assert endpoints("subscriptions", "/legs_only") == set()  # com_estimator's stayed on /gait_state
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        output = proc.stop()
        assert proc.returncode == 0, output
        assert "cannot start" not in output and "exited with code 0" in output, output
