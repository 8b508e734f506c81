"""Composed mode without DDS (issue 18 item 1): what ``Graph.container`` makes of a graph file, the container's
command line, and how ``run_nodes`` treats nodes that cannot start (tests/integration/test_composed.py runs it)."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from gaitstab_nodes.container import main as container_main
from gaitstab_nodes.container import parse_nodes
from gaitstab_nodes.runner import Component, StartupError, run_nodes
from gaitstab_ros.cli import main as cli_main
from gaitstab_ros.launch import GraphError, load_graph
from gaitstab_ros.launch.graph import CONTAINER_MODULE, CONTAINER_NAME

ROOT = Path(__file__).resolve().parents[2]
LEGS, COM = "gaitstab_nodes.leg_tracker_node", "gaitstab_nodes.com_estimator_node"


def graph_file(tmp_path: Path, nodes: str, graph: str = "name: g") -> Path:
    (tmp_path / "p.yaml").write_text("/**:\n  ros__parameters:\n    x: 1\n")
    (tmp_path / "script.py").write_text("print('hi')\n")
    path = tmp_path / "graph.yaml"
    path.write_text(f"graph: {{{graph}}}\nnodes:\n" + textwrap.indent(textwrap.dedent(nodes).strip(), "  ") + "\n")
    return path


def test_the_container_runs_every_node_each_with_its_own_ros_arguments(tmp_path):
    graph = load_graph(graph_file(tmp_path, f"""
        - {{name: legs, module: {LEGS}, params: p.yaml, remap: {{scan: /front/scan}}}}
        - {{name: com, module: {COM}}}
    """, "name: g, namespace: /robot, use_sim_time: true"))
    cmd = graph.container_command(python="py")
    assert cmd[:3] == ["py", "-m", CONTAINER_MODULE] and len(cmd) == 4
    assert "--ros-args" not in cmd  # no argument of the process: none can reach every node
    nodes = parse_nodes(cmd[3])
    assert [(n.name, n.module) for n in nodes] == [("legs", LEGS), ("com", COM)]
    assert list(nodes[0].ros_args) == graph.command(graph.node("legs"))[3:]  # what its own process gets
    assert list(nodes[0].ros_args) == ["--ros-args", "-r", "__node:=legs", "-r", "__ns:=/robot", "--params-file",
                                       str(tmp_path / "p.yaml"), "-p", "use_sim_time:=true", "-r", "scan:=/front/scan"]
    assert list(nodes[1].ros_args) == ["--ros-args", "-r", "__node:=com", "-r", "__ns:=/robot", "-p",
                                       "use_sim_time:=true"]


def test_the_shipped_graphs_can_be_composed():
    for name in ("graph.yaml", "graph_with_detector.yaml"):
        spec = load_graph(ROOT / "config" / name).container()
        assert (spec.name, spec.module, spec.required, spec.respawn) == (CONTAINER_NAME, CONTAINER_MODULE, True, True)
        assert (spec.respawn_delay, spec.respawn_max_delay, spec.max_respawns) == (0.5, 4.0, 10)


def test_supervision_of_the_container_follows_its_nodes(tmp_path):
    graph = load_graph(graph_file(tmp_path, f"""
        - {{name: a, module: {LEGS}, required: false, respawn: true, respawn_delay: 0.2, max_respawns: 3}}
        - {{name: b, module: {COM}, required: true, respawn: true, respawn_delay: 1.0, respawn_max_delay: 9}}
    """))
    spec = graph.container()
    # required if any node is; respawned only if every node is, as slowly and as few times as the most careful
    assert (spec.required, spec.respawn, spec.respawn_delay, spec.respawn_max_delay, spec.max_respawns) == (
        True, True, 1.0, 9.0, 3)
    mixed = load_graph(graph_file(tmp_path, f"""
        - {{name: a, module: {LEGS}, respawn: true}}
        - {{name: b, module: {COM}, required: true}}
    """)).container()
    assert not mixed.respawn  # b must not be restarted: its death takes a with it, once


@pytest.mark.parametrize("node, fragment", [
    ("{name: s, executable: script.py}", "node 's': an 'executable' node cannot be composed"),
    (f"{{name: s, module: {LEGS}, args: [--fast]}}", "node 's': 'args' cannot be given to a composed node"),
    (f"{{name: s, module: {LEGS}, env: {{OMP_NUM_THREADS: 2}}}}", "'env' sets OMP_NUM_THREADS='2', another node "
                                                                  "OMP_NUM_THREADS='1'"),
])
def test_what_cannot_be_composed_is_an_error_up_front(tmp_path, node, fragment, capsys):
    path = graph_file(tmp_path, f"- {{name: c, module: {COM}, env: {{OMP_NUM_THREADS: 1}}}}\n- {node}")
    with pytest.raises(GraphError) as info:
        load_graph(path).container()
    assert fragment in str(info.value) and str(path) in str(info.value)
    assert cli_main(["launch", str(path), "--compose", "--print"]) == 2  # nothing started
    assert fragment in capsys.readouterr().err
    assert cli_main(["launch", str(path), "--print"]) == 0  # fine as separate processes


def test_the_same_environment_for_two_nodes_is_kept(tmp_path):
    graph = load_graph(graph_file(tmp_path, f"""
        - {{name: a, module: {LEGS}, env: {{OMP_NUM_THREADS: 1, A: x}}}}
        - {{name: b, module: {COM}, env: {{OMP_NUM_THREADS: 1}}}}
    """))
    assert graph.container().env == {"OMP_NUM_THREADS": "1", "A": "x"}


def test_print_shows_the_one_command(capsys):
    assert cli_main(["launch", str(ROOT / "config" / "graph.yaml"), "--compose", "--print"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{CONTAINER_NAME}: ") and CONTAINER_MODULE in lines[0]


def test_replay_compose_needs_a_graph(tmp_path, capsys):
    assert cli_main(["replay", str(tmp_path / "bag"), "--compose"]) == 2
    assert "--compose needs --graph" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    ([], "usage"), (["[]"], "non-empty list"), (["{"], "not JSON"),
    ([json.dumps([{"name": "a", "module": LEGS}])], "each node must be"),
])
def test_container_usage_errors(argv, fragment, capsys):
    assert container_main(argv) == 2
    assert fragment in capsys.readouterr().err


# ----------------------------------------------------------------------------- run_nodes
def _cannot(why: str):
    def factory():
        raise StartupError(why)
    return factory


def test_a_required_node_that_cannot_start_ends_the_process(capsys):
    from rclpy.node import Node

    exits = []
    first = Component("first", lambda: Node("test_compose_first"), on_exit=lambda node: exits.append(node.get_name()))
    assert run_nodes([first, Component("second", _cannot("no model"))], args=[]) == 2
    assert "[second] cannot start: no model" in capsys.readouterr().err
    assert exits == ["test_compose_first"]  # the node built before it was cleaned up


def test_nodes_that_are_not_required_are_left_out(capsys):
    components = [Component("a", _cannot("bad a"), required=False), Component("b", _cannot("bad b"), required=False)]
    assert run_nodes(components, args=[]) == 2  # nothing left to run
    err = capsys.readouterr().err
    assert "[a] cannot start: bad a" in err and "[a] is not required: the others run without it" in err
    assert "[b] cannot start: bad b" in err
