"""The graph file: parse and validate it into :class:`Graph` / :class:`NodeSpec`.

A graph file is YAML with two sections (see ``tests/fixtures/graph_echo.yaml`` for a documented example)::

    graph: {name: gaitstab, namespace: "", use_sim_time: false}
    nodes:
      - name: leg_tracker
        module: gaitstab_nodes.leg_tracker_node   # or  executable: script.py
        params: leg_tracker.yaml
        remap: {scan: /front_laser/scan}
        ...

Everything is checked up front so that the launcher never starts half a graph: unknown or duplicate keys,
types and ranges, ROS names, that files exist, that a module can be found (without importing it) and that a
params file has a section for the node's fully qualified name. Every error is a :class:`GraphError` whose
message names the file, the place and the key. Paths are relative to the graph file's folder.

Composed mode (``--compose``): :meth:`Graph.container` and :meth:`Graph.container_command` describe the one process
(``gaitstab_nodes.container``) that runs every node on one executor, each with its own ``--ros-args`` block.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gaitstab_ros.params import (ParameterError, YamlFileError, check_params_file, no_section_message,
                                 params_section_matches, read_yaml)

__all__ = ["CONTAINER_MODULE", "CONTAINER_NAME", "Graph", "GraphError", "NodeSpec", "load_graph", "parse_graph",
           "params_section_matches"]

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")  # a ROS node name / namespace token
_MODULE_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
_TOPIC_RE = re.compile(r"~?/?[A-Za-z_{~][A-Za-z0-9_{}/~]*")  # loose: a relative/absolute/private ROS name
_ENV_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

_GRAPH_KEYS = {"name", "namespace", "use_sim_time"}
# composed mode: the one process that runs every node (nodes/container.py), and its name in the launcher's logs
CONTAINER_MODULE = "gaitstab_nodes.container"
CONTAINER_NAME = "container"
_NODE_KEYS = {
    "name", "module", "executable", "params", "remap", "args", "required", "respawn",
    "respawn_delay", "respawn_max_delay", "max_respawns", "env",
}


class GraphError(ValueError):
    """The graph file (or a file it names) is invalid; the message names the file and the key."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: what to run and how to supervise it (paths are absolute)."""

    name: str
    module: str | None = None
    executable: Path | None = None
    params: Path | None = None
    remap: dict[str, str] = field(default_factory=dict)
    args: tuple[str, ...] = ()
    required: bool = False
    respawn: bool = False
    respawn_delay: float = 0.5
    respawn_max_delay: float = 8.0
    max_respawns: int = 10
    env: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Graph:
    """A validated graph file."""

    name: str
    nodes: tuple[NodeSpec, ...]
    namespace: str = ""  # "" or an absolute namespace such as "/rollator"
    use_sim_time: bool = False
    path: Path | None = None

    def node(self, name: str) -> NodeSpec:
        """The node called ``name`` (KeyError if there is none)."""
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def fqn(self, node: NodeSpec) -> str:
        """The node's fully qualified ROS name, e.g. ``/rollator/leg_tracker``."""
        return f"{self.namespace}/{node.name}"

    def ros_args(self, node: NodeSpec) -> list[str]:
        """The node's ``--ros-args`` block: its name and the graph's namespace, its params file, ``use_sim_time``
        and its remaps (the process's arguments, or in composed mode the node's own ``cli_args``)."""
        args = ["--ros-args", "-r", f"__node:={node.name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        if node.params is not None:
            args += ["--params-file", str(node.params)]
        args += ["-p", f"use_sim_time:={'true' if self.use_sim_time else 'false'}"]
        for src, dst in node.remap.items():
            args += ["-r", f"{src}:={dst}"]
        return args

    def command(self, node: NodeSpec, python: str | None = None) -> list[str]:
        """The child's argv: ``python -m module | script``, extra args, then the ``--ros-args`` block."""
        cmd = [python or sys.executable]
        cmd += ["-m", node.module] if node.module else [str(node.executable)]
        return cmd + list(node.args) + self.ros_args(node)

    # -- composed mode: every node in one process ---------------------------------------------------------
    def container(self) -> NodeSpec:
        """The one process of composed mode (``gaitstab launch --compose``), as the launcher supervises it.

        Every node must be a ``module`` with no ``args`` (they would be its process's command line), and nodes
        may not set one environment variable to different values; otherwise :class:`GraphError`. The container
        is required if any node is. A node that dies takes the others with it, so the container is respawned
        only if every node has ``respawn: true``, then with the longest ``respawn_delay`` and
        ``respawn_max_delay`` and the fewest ``max_respawns`` of them; a restart restarts every node."""
        where = str(self.path) if self.path else "graph"
        env: dict[str, str] = {}
        for node in self.nodes:
            if node.module is None:
                raise GraphError(f"{where}: node '{node.name}': an 'executable' node cannot be composed (only 'module' "
                                 "nodes run in the one process of --compose); run this graph without --compose")
            if node.args:
                raise GraphError(f"{where}: node '{node.name}': 'args' cannot be given to a composed node (they are "
                                 "a process's command line); run this graph without --compose")
            for var, value in node.env.items():
                if env.setdefault(var, value) != value:
                    raise GraphError(f"{where}: node '{node.name}': 'env' sets {var}={value!r}, another node "
                                     f"{var}={env[var]!r}: composed nodes share one process's environment")
        respawn = all(n.respawn for n in self.nodes)
        return NodeSpec(
            name=CONTAINER_NAME, module=CONTAINER_MODULE, required=any(n.required for n in self.nodes),
            respawn=respawn, respawn_delay=max(n.respawn_delay for n in self.nodes),
            respawn_max_delay=max(n.respawn_max_delay for n in self.nodes),
            max_respawns=min(n.max_respawns for n in self.nodes), env=env)

    def container_command(self, python: str | None = None) -> list[str]:
        """The container's argv: ``python -m gaitstab_nodes.container NODES_JSON``, the nodes in graph order, each
        with its module, whether it is required and its own ``--ros-args`` block (no ROS arguments for the
        process, so one node's parameters and remaps never reach another)."""
        nodes = [{"name": n.name, "module": n.module, "required": n.required, "ros_args": self.ros_args(n)}
                 for n in self.nodes]
        return [python or sys.executable, "-m", CONTAINER_MODULE, json.dumps(nodes)]


def _read_yaml(path: Path, what: str, where: str) -> Any:
    try:
        return read_yaml(path, what)  # YAML errors: one line with the file, line and column
    except YamlFileError as exc:
        place = f"{where}: " if where != str(path) and str(exc).startswith("cannot read") else ""
        raise GraphError(f"{place}{exc}") from None


def load_graph(path: str | Path) -> Graph:
    """Read and validate a graph file; raises :class:`GraphError`."""
    path = Path(path)
    data = _read_yaml(path, "graph file", str(path))
    return parse_graph(data, path.resolve())


class _Checker:
    """Typed access to one mapping of the file, with error messages that say where."""

    def __init__(self, file: Path, where: str, data: Any, allowed: set[str]):
        self.file, self.where = file, where
        if not isinstance(data, dict):
            self.fail(f"must be a mapping, got {_kind(data)}")
        for key in data:
            if key not in allowed:
                self.fail(f"unknown key {key!r} (allowed: {', '.join(sorted(allowed))})")
        self.data = data

    def fail(self, msg: str, key: str | None = None):
        parts = [str(self.file), self.where, f"key {key!r}" if key else "", msg]
        raise GraphError(": ".join(p for p in parts if p))

    def get(self, key: str, types: tuple[type, ...], default: Any, what: str) -> Any:
        if key not in self.data:
            return default
        value = self.data[key]
        if isinstance(value, bool) and bool not in types or not isinstance(value, types):
            self.fail(f"must be {what}, got {_kind(value)}", key)
        return value

    def string(self, key: str, default: str | None = None, pattern: re.Pattern | None = None,
               what: str = "a string") -> str | None:
        value = self.get(key, (str,), default, what)
        if value is not None and pattern is not None and not pattern.fullmatch(value):
            self.fail(f"must be {what}, got {value!r}", key)
        return value

    def flag(self, key: str, default: bool) -> bool:
        return self.get(key, (bool,), default, "true or false")

    def number(self, key: str, default: float, minimum: float, strict: bool = False) -> float:
        value = float(self.get(key, (int, float), default, "a number"))
        if value < minimum or (strict and value == minimum) or value != value:
            self.fail(f"must be {'>' if strict else '>='} {minimum:g}, got {value:g}", key)
        return value

    def file_path(self, key: str, base: Path) -> Path | None:
        rel = self.string(key)
        if rel is None:
            return None
        if not rel:
            self.fail("must not be empty", key)
        path = (base / rel).resolve()
        if not path.is_file():
            self.fail(f"file not found: {path}", key)
        return path


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {value}"
    if isinstance(value, (int, float, str)):
        return f"{type(value).__name__} {value!r}"
    return {dict: "a mapping", list: "a list"}.get(type(value), type(value).__name__)


def _scalar_str(chk: _Checker, key: str, value: Any) -> str:
    """A string, or a number written as one (``10`` -> ``"10"``); booleans and null are rejected."""
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        chk.fail(f"values must be strings, got {_kind(value)}", key)
    return str(value)


def _namespace(chk: _Checker) -> str:
    ns = chk.string("namespace", "")
    tokens = [t for t in ns.strip("/").split("/")] if ns.strip("/") else []
    if "//" in ns or any(not _NAME_RE.fullmatch(t) for t in tokens):
        chk.fail(f"must be a ROS namespace such as '/rollator', got {ns!r}", "namespace")
    return "/" + "/".join(tokens) if tokens else ""


def parse_graph(data: Any, path: Path) -> Graph:
    """Validate already-loaded YAML ``data`` of the graph file at ``path`` (used for messages and paths)."""
    top = _Checker(path, "", data, {"graph", "nodes"})
    for key in ("graph", "nodes"):
        if key not in top.data:
            top.fail(f"missing section {key!r}")
    gchk = _Checker(path, "graph", top.data["graph"], _GRAPH_KEYS)
    if "name" not in gchk.data:
        gchk.fail("missing key 'name'")
    name = gchk.string("name", pattern=re.compile(r"\S+"), what="a non-empty name without spaces")
    graph = Graph(name=name, nodes=(), namespace=_namespace(gchk),
                  use_sim_time=gchk.flag("use_sim_time", False), path=path)
    nodes = top.data["nodes"]
    if not isinstance(nodes, list) or not nodes:
        top.fail(f"must be a non-empty list of nodes, got {_kind(nodes)}", "nodes")
    specs: list[NodeSpec] = []
    names = tuple(item["name"] for item in nodes if isinstance(item, dict) and isinstance(item.get("name"), str))
    for index, item in enumerate(nodes):
        label = f"nodes[{index}]"
        if isinstance(item, dict) and isinstance(item.get("name"), str):
            label += f" ({item['name']})"
        spec = _parse_node(_Checker(path, label, item, _NODE_KEYS), path.parent)
        if any(s.name == spec.name for s in specs):
            raise GraphError(f"{path}: {label}: duplicate node name {spec.name!r}")
        _check_params(graph, spec, f"{path}: {label}", tuple(n for n in names if n != spec.name))
        specs.append(spec)
    return Graph(name=graph.name, nodes=tuple(specs), namespace=graph.namespace,
                 use_sim_time=graph.use_sim_time, path=path)


def _parse_node(chk: _Checker, base: Path) -> NodeSpec:
    if "name" not in chk.data:
        chk.fail("missing key 'name'")
    name = chk.string("name", pattern=_NAME_RE, what="a ROS node name (letters, digits, '_'; not a digit first)")
    if ("module" in chk.data) == ("executable" in chk.data):
        chk.fail("needs exactly one of 'module' or 'executable'")
    module = chk.string("module", pattern=_MODULE_RE, what="a dotted Python module name")
    env = {}
    for key, value in chk.get("env", (dict,), {}, "a mapping of variable: value").items():
        if not isinstance(key, str) or not _ENV_RE.fullmatch(key):
            chk.fail(f"invalid variable name {key!r}", "env")
        env[key] = _scalar_str(chk, "env", value)
    if module is not None:
        _check_module(chk, module, env)
    remap = {}
    for src, dst in chk.get("remap", (dict,), {}, "a mapping of from: to").items():
        for topic in (src, dst):
            if not isinstance(topic, str) or not _TOPIC_RE.fullmatch(topic) or "//" in topic or (
                    topic.endswith("/") and topic != "/"):
                chk.fail(f"invalid ROS name {topic!r}", "remap")
        remap[src] = dst
    args = tuple(_scalar_str(chk, "args", a) for a in chk.get("args", (list,), [], "a list of strings"))
    if "--ros-args" in args:
        chk.fail("must not contain '--ros-args' (use 'params' and 'remap')", "args")
    delay = chk.number("respawn_delay", 0.5, 0.0, strict=True)
    max_delay = chk.number("respawn_max_delay", max(8.0, delay), delay)
    max_respawns = chk.get("max_respawns", (int,), 10, "an integer")
    if max_respawns < 0:
        chk.fail(f"must be >= 0, got {max_respawns}", "max_respawns")
    return NodeSpec(
        name=name, module=module, executable=chk.file_path("executable", base),
        params=chk.file_path("params", base), remap=remap, args=args,
        required=chk.flag("required", False), respawn=chk.flag("respawn", False),
        respawn_delay=delay, respawn_max_delay=max_delay, max_respawns=max_respawns, env=env,
    )


def _check_module(chk: _Checker, module: str, env: dict[str, str]) -> None:
    """Check that ``python -m module`` will find something, without running any package's code."""
    if "PYTHONPATH" in env:  # the child's search path differs from ours: leave it to the child
        return
    parts = module.split(".")
    try:
        spec = importlib.util.find_spec(parts[0])  # a top-level lookup imports nothing
        for i in range(1, len(parts)):
            if spec is None or spec.submodule_search_locations is None:
                spec = None
                break
            spec = importlib.machinery.PathFinder.find_spec(
                ".".join(parts[: i + 1]), list(spec.submodule_search_locations))
    except (ImportError, ValueError) as exc:
        chk.fail(f"cannot look up module {module!r}: {exc}", "module")
    if spec is None:
        chk.fail(f"module not found: {module!r}", "module")


def _check_params(graph: Graph, node: NodeSpec, where: str, others: tuple[str, ...] = ()) -> None:
    """A params file must map node names to ``{ros__parameters: {...}}`` (as rcl's parser needs them) and
    have a section that applies to this node: rclpy silently ignores sections that do not match its fully
    qualified name. ``others``: the graph's other nodes (a section for one of them is no misspelling)."""
    if node.params is None:
        return
    fqn = graph.fqn(node)
    try:
        names = [name for name, _ in check_params_file(node.params)]
    except ParameterError as exc:
        raise GraphError(str(exc)) from None
    if not any(params_section_matches(name, fqn) for name in names):
        raise GraphError(f"{where}: " + no_section_message(
            node.params, fqn, names, [f"{graph.namespace}/{o}" for o in others]))
