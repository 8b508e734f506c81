"""Composed mode: every node of a graph in one process, on one executor (the role of a ROS 2 component container).

``python -m gaitstab_nodes.container NODES_JSON`` is what ``gaitstab launch --compose`` starts (the command is
:meth:`gaitstab_ros.launch.graph.Graph.container_command`'s): NODES_JSON is a list of
``{"name", "module", "required", "ros_args"}`` in the graph's order. Each module is imported (its module-level
code runs, not its ``__main__``) and offers ``COMPONENT``, a :class:`gaitstab_nodes.runner.Component` whose
factory takes ``cli_args``. Each node is built with its ``ros_args`` as its own ``cli_args`` (its name and
namespace, params file, ``use_sim_time`` and remaps), which rclpy applies to that node alone; the process itself
has no ROS arguments, so one node's parameters and remaps never reach another.

A node's params file is checked first, as a node process checks its own (unreadable, invalid YAML, what rcl
cannot parse), then its parameters strictly (a misspelt one is an error, with a did-you-mean): a required node
that cannot start ends the container with ``[node] cannot start: ...`` and exit code 2, as its own process would;
one that is not required is left out and the others run. Start-up, signals (SIGINT/SIGTERM: exit 0), the DDS
discovery profile and the clean-up of every node are :func:`gaitstab_nodes.runner.run_nodes`'s. The nodes spin on
one SingleThreadedExecutor in the graph's order (of callbacks ready at once, an earlier node's go first).
"""

from __future__ import annotations

import importlib
import json
import sys
from dataclasses import dataclass
from typing import Sequence

from gaitstab_nodes.params import check_params_args
from gaitstab_nodes.runner import Component, StartupError, run_nodes

USAGE = "usage: python -m gaitstab_nodes.container NODES_JSON (a list of {name, module, required, ros_args})"


@dataclass(frozen=True)
class Composed:
    """One node of the container, as the graph gives it."""

    name: str
    module: str
    required: bool
    ros_args: tuple[str, ...]


def parse_nodes(text: str) -> list[Composed]:
    """NODES_JSON -> the nodes (ValueError with the reason)."""
    try:
        items = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"NODES_JSON is not JSON: {exc}") from None
    if not isinstance(items, list) or not items:
        raise ValueError("NODES_JSON must be a non-empty list")
    nodes = []
    for item in items:
        if not isinstance(item, dict) or set(item) != {"name", "module", "required", "ros_args"}:
            raise ValueError(f"each node must be {{name, module, required, ros_args}}, got {item!r}")
        nodes.append(Composed(str(item["name"]), str(item["module"]), bool(item["required"]),
                              tuple(str(a) for a in item["ros_args"])))
    return nodes


def component(node: Composed) -> Component:
    """The node's module's ``COMPONENT``, named as the graph names it, built with the node's own ROS arguments."""
    offered = getattr(importlib.import_module(node.module), "COMPONENT", None)
    cli_args = list(node.ros_args)

    def build():
        if not isinstance(offered, Component):
            raise StartupError(f"module {node.module} cannot be composed: it has no COMPONENT "
                               "(a gaitstab_nodes.runner.Component); run the graph without --compose")
        problem = check_params_args(cli_args)  # what the node's own process checks when it imports params.py
        if problem is not None:
            raise StartupError(problem)
        return offered.factory(cli_args=cli_args)

    on_exit = offered.on_exit if isinstance(offered, Component) else None
    return Component(node.name, build, on_exit=on_exit, required=node.required)


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) != 1:
        print(USAGE, file=sys.stderr)
        return 2
    try:
        nodes = parse_nodes(argv[0])
    except ValueError as exc:
        print(f"{USAGE}: {exc}", file=sys.stderr)
        return 2
    components = [component(n) for n in nodes]  # every module's imports before rclpy starts, as a node's
    return run_nodes(components, args=[sys.argv[0]])


if __name__ == "__main__":
    sys.exit(main())
