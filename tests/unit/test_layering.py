"""The package structure (issue 17): floors, no import arrow running up, no circles, algorithms alone.

Drawn from the source's imports (module level and inside functions alike): a package may import its own
floor's shared modules and the floors below it, never a floor above. The algorithm packages (legs, com,
stability) import none of each other, nothing of the lab, the CLI, the ROS-side tools or the nodes; the
running nodes import no offline tool and no bag library.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# room -> floor (a room is a package under gaitstab_ros, or a top-level module of it)
FLOORS = {
    "gaitstab_ros": 0, "paths": 0, "types": 0, "stamps": 0, "params": 0,
    "bag": 1, "gait": 1, "extrinsics": 1, "diagnostics": 1,
    "legs": 2, "com": 2, "stability": 2,
    "sim": 3, "messages": 3,  # messages: fields -> the algorithms' core types
    "replay": 4, "launch": 4,
    "lab": 5, "checks": 5,
    "rostools": 6,
    "cli": 7,
}
ALGORITHMS = ("legs", "com", "stability")


def _room(module: str) -> str:
    parts = module.split(".")
    if parts[0] == "gaitstab_nodes":
        return "nodes"
    return parts[1] if len(parts) > 1 else "gaitstab_ros"


def _module_of(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "nodes":
        parts[0] = "gaitstab_nodes"
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _edges() -> dict[str, set[str]]:
    edges = defaultdict(set)
    for path in [*(ROOT / "gaitstab_ros").rglob("*.py"), *(ROOT / "nodes").glob("*.py")]:
        mod = _module_of(path)
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            edges[mod] |= {n for n in names if n.split(".")[0] in ("gaitstab_ros", "gaitstab_nodes")}
    return edges


EDGES = _edges()


def test_every_room_has_a_floor():
    rooms = {_room(m) for m in EDGES if not m.startswith("gaitstab_nodes")}
    assert rooms <= set(FLOORS), f"rooms without a floor in this test: {rooms - set(FLOORS)}"


def test_no_arrow_runs_up():
    up = sorted(f"{a} -> {b}" for a, bs in EDGES.items() for b in bs
                if _room(a) in FLOORS and _room(b) in FLOORS and FLOORS[_room(b)] > FLOORS[_room(a)])
    assert not up, up


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_an_algorithm_package_holds_its_algorithm_alone(algo):
    others = {"lab", "cli", "rostools", "sim", "replay", "launch", "checks", "nodes", *ALGORITHMS} - {algo}
    bad = sorted(f"{a} -> {b}" for a, bs in EDGES.items() if _room(a) == algo for b in bs if _room(b) in others)
    assert not bad, bad


def test_no_circles_between_rooms():
    graph = defaultdict(set)
    for a, bs in EDGES.items():
        for b in bs:
            if _room(a) != _room(b):
                graph[_room(a)].add(_room(b))
    state: dict[str, int] = {}

    def visit(n, trail):
        state[n] = 1
        for m in graph[n]:
            assert state.get(m) != 1, f"circle: {' -> '.join([*trail, n, m])}"
            if m not in state:
                visit(m, [*trail, n])
        state[n] = 2

    for n in list(graph):
        if n not in state:
            visit(n, [])


def test_nodes_import_no_offline_tool():
    bad = sorted(f"{a} -> {b}" for a, bs in EDGES.items() if _room(a) == "nodes" for b in bs
                 if _room(b) in ("lab", "cli", "rostools"))
    assert not bad, bad


@pytest.mark.parametrize("node", ["leg_tracker_node", "com_estimator_node", "stability_node"])
def test_a_running_node_loads_no_bag_library_and_no_lab(node):
    code = (f"import sys, gaitstab_nodes.{node}; "
            "print(sorted(k for k in sys.modules if k.split('.')[0] in ('rosbags', 'torch') "
            "or k.startswith(('gaitstab_ros.lab', 'gaitstab_ros.cli', 'gaitstab_ros.rostools'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_nodes_folder_holds_nodes_and_their_helpers_only():
    helpers = {"__init__", "container", "convert", "params", "qos", "runner", "tf_static"}
    for path in (ROOT / "nodes").glob("*.py"):
        assert path.stem.endswith("_node") or path.stem in helpers, f"{path.name} is not a node or a node helper"
