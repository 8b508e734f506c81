"""Graphs that never mix (issue 16, item 1): a replay that starts its graph accepts outputs only from that
graph's nodes, fails on a foreign publisher or on its graph's death, and two demos on one host do not hear
each other. Every test runs in its own DDS domain (``ros_env``): the replay takes ``ROS_DOMAIN_ID`` from the
environment, so the test's own publishers join the replay's domain on purpose."""

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ros_env as make_ros_env
from fixtures.processes import NodeProcess, node_process  # tests/fixtures: the tests' child processes
from test_replay import FIXTURES, GAITSTAB, ROOT, _start_node, write_scan_bag

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]

# Long enough (some seconds through the fixture graph) for the test's publisher to be seen: discovery between
# two participants on this host takes up to ~3 s now and then (a missed initial announcement waits for the
# periodic one), and a replay that has ended cannot see anything.
N_SCANS = 1500
CONTRACT = FIXTURES / "replay_scan.yaml"


@pytest.fixture(scope="module")
def long_scan_bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "scans"
    write_scan_bag(path, n=N_SCANS)
    return path


def _intruder(env, *args, name: str | None = None) -> NodeProcess:
    cmd = [sys.executable, str(FIXTURES / "intruder_node.py"), *args]
    if name is not None:
        cmd += ["--ros-args", "-r", f"__node:={name}"]
    return node_process(env, *cmd)


def _replay(env, bag, tmp_path, *extra, timeout=150) -> subprocess.CompletedProcess:
    return subprocess.run(GAITSTAB + ["replay", str(bag), "--out", str(tmp_path / "out"), "--contract", str(CONTRACT),
                                      "--summary-json", str(tmp_path / "s.json"), *extra],
                          env=env, capture_output=True, text=True, timeout=timeout)


def _error_line(res: subprocess.CompletedProcess) -> str:
    lines = [line for line in res.stderr.splitlines() if line.startswith("gaitstab replay: error:")]
    assert len(lines) == 1, res.stdout[-3000:] + res.stderr[-3000:]
    assert "Traceback" not in res.stderr
    return lines[0]


# -- the rule, without DDS -----------------------------------------------------------------------------------
def test_publisher_guard_owned_graph():
    from gaitstab_ros.rostools.replay import Endpoint, PublisherGuard

    g = PublisherGuard(["/leg_tracker", "/com_estimator"], "/gaitstab_replay", "7")
    own, other = Endpoint("/leg_tracker", "aa"), Endpoint("/leg_tracker", "bb")
    assert g.check("/gait_state", [own], 0.0).error is None
    assert g.check("/gait_state", [own], 1.0).error is None
    # a second publisher with the graph's node name while the first is there: another graph
    err = g.check("/gait_state", [own, other], 2.0).error
    assert "topic /gait_state" in err and "node /leg_tracker" in err and "GID bb" in err and "GID aa" in err
    assert "DDS domain 7" in err
    # the graph's publisher gone, then shown again (a dead participant's late announcement): still the graph's
    g5 = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    assert g5.check("/gait_state", [own], 0.0).error is None
    assert g5.check("/gait_state", [], 1.0).error is None
    assert g5.check("/gait_state", [other], 2.0, restarts={"/leg_tracker": 1}).error is None  # respawned
    assert g5.check("/gait_state", [own, other], 3.0, restarts={"/leg_tracker": 1}).error is None
    # respawned while the dead instance's publisher is still shown, the new one listed first
    g6 = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    assert g6.check("/gait_state", [own], 0.0).error is None
    assert g6.check("/gait_state", [other, own], 1.0, restarts={"/leg_tracker": 1}).error is None
    assert g6.check("/gait_state", [other, own], 2.0, restarts={"/leg_tracker": 1}).error is None
    # a node that is not the graph's
    err = g.check("/gait_state", [own, Endpoint("/intruder", "cc")], 3.0).error
    assert "node /intruder (GID cc)" in err
    # not yet named: held, then named as the graph's: accepted
    g2 = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    assert g2.check("/gait_state", [Endpoint("", "aa")], 0.0).hold
    v = g2.check("/gait_state", [own], 0.5)
    assert not v.hold and v.error is None
    # never named: foreign after the grace
    g3 = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    assert g3.check("/gait_state", [Endpoint("", "dd")], 0.0).hold
    assert "never announced its name (GID dd)" in g3.check("/gait_state", [Endpoint("", "dd")], 31.0).error
    # the replay's own publisher of an input topic is not foreign; a second one with its name is
    g4 = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    me = Endpoint("/gaitstab_replay", "ee")
    assert g4.check("/scan", [me], 0.0, recorded=False).error is None
    assert "node /gaitstab_replay (GID ff)" in g4.check("/scan", [me, Endpoint("/gaitstab_replay", "ff")], 1.0,
                                                        recorded=False).error


def test_publisher_guard_accepts_a_respawned_node_of_the_graph():
    from gaitstab_ros.rostools.replay import Endpoint, PublisherGuard

    old, new, newer = (Endpoint("/leg_tracker", gid) for gid in ("aa", "bb", "cc"))
    g = PublisherGuard(["/leg_tracker"], "/gaitstab_replay")
    assert g.check("/gait_state", [old], 0.0, restarts={"/leg_tracker": 0}).error is None
    # its old publisher gone, a new one: the respawned node
    assert g.check("/gait_state", [new], 1.0, restarts={"/leg_tracker": 1}).error is None
    # killed again: its old publisher is still announced (DDS lease), but the launcher restarted it
    assert g.check("/gait_state", [new, newer], 2.0, restarts={"/leg_tracker": 2}).error is None
    assert g.check("/gait_state", [new, newer], 3.0, restarts={"/leg_tracker": 2}).error is None
    # a third one with that name and no restart: another graph
    assert "GID dd" in g.check("/gait_state", [new, newer, Endpoint("/leg_tracker", "dd")], 4.0,
                               restarts={"/leg_tracker": 2}).error


def test_publisher_guard_attach_mode_warns_once():
    from gaitstab_ros.rostools.replay import Endpoint, PublisherGuard

    g = PublisherGuard(None, "/gaitstab_replay")
    node = Endpoint("/leg_tracker", "aa")
    assert g.check("/gait_state", [node], 0.0) == g.check("/gait_state", [node], 1.0)
    v = g.check("/gait_state", [node, Endpoint("/other", "bb")], 2.0)
    assert v.error is None and "node /other (GID bb)" in v.warning and "new since the start" in v.warning
    assert g.check("/gait_state", [node, Endpoint("/other", "bb")], 3.0).warning is None
    # two nodes on a topic at its first look: warned about too (which one is the graph cannot be known)
    v = g.check("/fall_risk", [node, Endpoint("/other", "bb")], 4.0)
    assert "recorded topic /fall_risk" in v.warning and "new since the start" not in v.warning


@pytest.mark.parametrize("after_scans", [0, 5], ids=["there-from-the-start", "appears-mid-replay"])
def test_a_foreign_publisher_of_an_output_is_an_error(ros_env, long_scan_bag, tmp_path, after_scans):
    """A publisher of /gait_state that is not the replay's graph, in the replay's own DDS domain (the replay
    takes ROS_DOMAIN_ID from the environment): exit non-zero, one line naming the topic, the node and the
    GID, and nothing recorded. Mid-replay: it appears once it has heard 5 scans."""
    bag = long_scan_bag
    with _intruder(ros_env, "--after-scans", str(after_scans), "--echo") as intruder:
        intruder.wait_for("^ready", 60)
        if after_scans == 0:
            intruder.wait_for("publishing on /gait_state", 10)
        res = _replay(ros_env, bag, tmp_path, "--graph", str(FIXTURES / "graph_scan.yaml"))
        if after_scans:
            intruder.wait_for("publishing on /gait_state", 10)  # it did appear during the replay
    assert res.returncode != 0, res.stdout[-3000:] + res.stderr[-3000:]
    line = _error_line(res)
    assert "topic /gait_state" in line and "node /intruder" in line and re.search(r"GID [0-9a-f.]{47}", line), line
    assert f"DDS domain {ros_env['ROS_DOMAIN_ID']}" in line
    assert not (tmp_path / "out").exists() and not (tmp_path / "s.json").exists()


@pytest.mark.parametrize("after_scans", [10, 30], ids=["before-the-death", "at-the-death"])
def test_a_replay_whose_graph_died_fails_while_another_graph_answers(ros_env, long_scan_bag, tmp_path, after_scans):
    """The replay's leg_tracker crashes on its 30th scan; an impostor with the same node name (another job's
    graph in the same domain) answers every scan from the 10th (30th) on, with the scans' stamps. The replay
    must fail, with one line, rather than count the impostor's gait_state."""
    with _intruder(ros_env, "--after-scans", str(after_scans), "--echo", name="leg_tracker") as impostor:
        impostor.wait_for("^ready", 60)
        res = _replay(ros_env, long_scan_bag, tmp_path, "--graph", str(FIXTURES / "graph_scan_dies.yaml"))
    assert res.returncode != 0, res.stdout[-3000:] + res.stderr[-3000:]
    line = _error_line(res)
    assert ("node 'leg_tracker' exited with code 3" in line
            or ("topic /gait_state" in line and "node /leg_tracker" in line and "GID" in line)), line
    assert not (tmp_path / "out").exists() and not (tmp_path / "s.json").exists()


def test_a_replay_whose_graph_died_fails_at_once(ros_env, long_scan_bag, tmp_path):
    """Without any other publisher: the launcher's report of the required node's death ends the replay within
    seconds, not after a lockstep timeout for every remaining scan."""
    t0 = time.monotonic()
    res = _replay(ros_env, long_scan_bag, tmp_path, "--graph", str(FIXTURES / "graph_scan_dies.yaml"))
    elapsed = time.monotonic() - t0
    assert res.returncode != 0, res.stdout[-3000:] + res.stderr[-3000:]
    line = _error_line(res)
    assert "the graph stopped during the replay" in line and "node 'leg_tracker' exited with code 3" in line, line
    assert "dying at scan 30" in res.stdout
    assert elapsed < 60, elapsed  # start-up, 30 scans, the stop; each scan left would take a timeout


def test_a_respawned_node_of_the_graph_is_the_graph(ros_env, tmp_path):
    """The graph's leg_tracker crashes on its 30th scan and the launcher respawns it: the scan it died on is a
    timeout (exit code 1, reported); the replay waits for the new instance's subscription before the next scan
    (the dead one's stays announced a while) and re-sends that scan if the new instance, not matched with the
    replay yet on its side, lost it; the new instance's gait_state count: its publisher is not "foreign"."""
    bag = tmp_path / "scans"
    n = 55  # the new instance sees 25 scans: it does not die again
    write_scan_bag(bag, n=n)
    res = _replay(ros_env, bag, tmp_path, "--graph", str(FIXTURES / "graph_scan_respawns.yaml"))
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    assert "error" not in res.stderr and "Traceback" not in res.stderr, res.stderr
    summary = json.loads((tmp_path / "s.json").read_text())
    lost = summary["timeouts"]
    assert 1 <= lost <= 3 and summary["inputs_without_outputs"] == lost, summary  # 1 but for a late discovery
    assert summary["timeout_examples"][0]["stamp_ns"] == 1_700_000_000_000_000_000 + 29 * 50_000_000
    assert summary["messages_out"] == {"/gait_state": n - lost} and summary["undelivered_inputs"] == {}
    assert "respawning 'leg_tracker'" in res.stdout


def test_attach_mode_warns_once_per_topic(ros_env, long_scan_bag, tmp_path):
    """Without --graph the replay cannot know the graph: a recorded topic with publishers of two nodes is
    warned about, once, and the replay goes on (the other node's messages are recorded and counted)."""
    with _start_node(ros_env), _intruder(ros_env) as intruder:  # one GaitState every 0.1 s, on its own clock
        intruder.wait_for("publishing on /gait_state", 60)
        res = _replay(ros_env, long_scan_bag, tmp_path)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    warnings = [line for line in res.stderr.splitlines() if line.startswith("warning: recorded topic /gait_state")]
    assert len(warnings) == 1, res.stderr
    assert "node /intruder" in warnings[0] and "node /scan_to_gait" in warnings[0]
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["inputs_without_outputs"] == 0 and summary["timeouts"] == 0


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_two_demos_on_one_host_do_not_mix(tmp_path):
    """Two `gaitstab demo` runs, the second started while the first is in the middle of its replay (identical
    bags started together would hide cross-talk: their stamps coincide): both exit 0, each in a domain of its
    own, each with the outputs of a run alone (the sample walk's regression expectations)."""
    from gaitstab_ros.replay import regression
    from gaitstab_ros.sim.dataset import make_sample_bag

    env = make_ros_env()
    del env["ROS_DOMAIN_ID"]  # each demo claims a free domain of its own
    bag = tmp_path / "sample_walk"
    make_sample_bag(bag)
    demos = []
    try:
        for k in range(2):
            demos.append(node_process(env, *GAITSTAB, "demo", "--bag", bag, "--out", tmp_path / f"demo{k}"))
            if k == 0:
                demos[0].wait_for(r"^replay progress: ", 400)  # the first one is mid-replay
        codes = [d.wait(timeout=700) for d in demos]
    finally:
        for d in demos:
            d.stop()
    for d, rc in zip(demos, codes):
        assert rc == 0, d.output()[-4000:]
    domains = [int(re.search(r"^DDS domain (\d+) \(free on this host\)", d.output(), re.M).group(1)) for d in demos]
    assert domains[0] != domains[1]
    expected = regression.load(ROOT / "tests" / "regression" / "expected" / "sample_walk.npz")
    for k in range(2):
        summary = json.loads((tmp_path / f"demo{k}" / "summary.json").read_text())["replay"]
        assert summary["timeouts"] == 0 and summary["inputs_without_outputs"] == 0, summary
        problems = regression.compare(expected, regression.extract(tmp_path / f"demo{k}" / "output"))
        assert problems == [], f"demo {k}: " + "; ".join(problems)
