"""Every shipped config starts what it configures: each node parameters file in config/ through its real node
process (``--ros-args --params-file FILE``), graph.yaml through ``gaitstab launch``, on an isolated ROS domain.

A node is up when the graph shows it publishing its output topic (its publishers are created after its
parameters are declared and validated, and after its model is loaded); it must then stop cleanly on SIGINT
(exit code 0, no traceback). A config file this test does not know fails it, so a new one gets covered.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from test_leg_tracker_node import RosClient  # same folder: the in-process rclpy client

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

CONFIG = Path(__file__).resolve().parents[2] / "config"
UP_S = 90.0  # generous: torch or MediaPipe imports on a loaded 2-core machine; a pass is much faster

# node (the params file's section) -> (module, an output topic the node publishes once it is up)
NODES = {
    "leg_tracker": ("gaitstab_nodes.leg_tracker_node", "/gait_state"),
    "com_estimator": ("gaitstab_nodes.com_estimator_node", "/com_state"),
    "stability_predictor": ("gaitstab_nodes.stability_node", "/fall_risk"),
    "pose_detector": ("gaitstab_nodes.pose_detector_node", "/body_keypoints"),
}
# config files that are not node parameters, and how they are covered
GRAPHS = ("graph.yaml", "graph_with_detector.yaml")  # `gaitstab launch config/<graph>`: started below as such
REPLAY_CONTRACT = "replay.yaml"  # a replay contract: read by `gaitstab replay`, no process of its own


def _params_file_node(path: Path) -> str | None:
    """The node a ROS 2 params file is for (its one '/name: {ros__parameters: ...}' section), else None."""
    doc = yaml.safe_load(path.read_text()) or {}
    sections = [k for k, v in doc.items() if isinstance(v, dict) and "ros__parameters" in v]
    if len(sections) != 1 or len(doc) != 1:
        return None
    return sections[0].lstrip("/")


def _configs() -> list[str]:
    return sorted(p.name for p in CONFIG.glob("*.yaml"))


def test_every_config_file_is_known_here():
    for name in _configs():
        node = _params_file_node(CONFIG / name)
        assert node in NODES or name in (*GRAPHS, REPLAY_CONTRACT), \
            f"config/{name}: neither a params file of {sorted(NODES)} nor a known non-params config"


@pytest.mark.parametrize("name", [n for n in _configs() if _params_file_node(CONFIG / n)])
def test_params_file_starts_its_node(name, ros_env):
    node = _params_file_node(CONFIG / name)
    module, topic = NODES[node]
    if node == "pose_detector":
        from gaitstab_ros.com.mediapipe_backend import INSTALL_HINT, mediapipe_available

        if not mediapipe_available():
            # `make setup NO_DETECTOR=1` (or a CI image without it): the optional node validates the file,
            # then stops with the install command; that much is checked, starting it is not possible here
            res = subprocess.run([sys.executable, "-m", module, "--ros-args", "--params-file", str(CONFIG / name)],
                                 env=ros_env, capture_output=True, text=True, timeout=120)
            assert res.returncode == 2 and INSTALL_HINT in res.stderr and "parameter" not in res.stderr, res.stderr
            pytest.skip(f"MediaPipe is not installed: pose_detector accepted config/{name} and stopped with the "
                        f"install hint ({INSTALL_HINT})")
    with node_process(ros_env, "--ros-args", "--params-file", str(CONFIG / name), module=module) as proc:
        with RosClient("test_config_client") as c:
            c.spin_until(lambda: c.publishes(node, topic), UP_S, f"{node} publishing {topic}", proc)
            assert proc.poll() is None
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log and "cannot start" not in log, log


@pytest.mark.parametrize("graph_file", GRAPHS)
def test_graph_starts_all_its_nodes_through_the_launcher(ros_env, graph_file):
    from gaitstab_ros.com.mediapipe_backend import mediapipe_available
    from gaitstab_ros.launch import load_graph

    graph = load_graph(CONFIG / graph_file)
    names = [n.name for n in graph.nodes]
    assert set(names) <= set(NODES) and names
    if "pose_detector" in names and not mediapipe_available():
        pytest.skip(f"MediaPipe is not installed: the pose_detector of config/{graph_file} cannot start")
    with node_process(ros_env, "launch", str(CONFIG / graph_file), module="gaitstab_ros.cli",
                      stop_timeout=20) as proc:
        with RosClient("test_graph_client") as c:
            for name in names:
                c.spin_until(lambda: c.publishes(name, NODES[name][1]), UP_S, f"{name} publishing", proc)
            assert proc.poll() is None
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log and "cannot start" not in log, log


def test_replay_contract_is_read_by_the_replay_tool():
    from gaitstab_ros.replay.contract import load_contract

    contract = load_contract(CONFIG / REPLAY_CONTRACT)  # raises on a bad contract
    assert contract.inputs
    pytest.skip("config/replay.yaml is a replay contract (gaitstab_ros/replay/contract.py), not a process to "
                "start: tests/regression/test_sample_walk.py replays the sample walk through config/graph.yaml "
                "with it")
