"""``gaitstab launch GRAPH.yaml [--compose]``: start every node of a graph file and supervise it until Ctrl-C.

``--compose`` runs every node in one process on one executor (``gaitstab_nodes.container``, the role of a ROS 2
component container), each with its own parameters and remaps from the graph file; the launcher supervises that
one process (a respawn restarts every node: ``Graph.container``). A graph with an ``executable`` node, or with
``args``, cannot be composed (exit 2, nothing started).

Exit codes: 0 after a requested stop (SIGINT/SIGTERM/SIGHUP), 1 when a required node died for good,
2 for an invalid graph file.
"""

from __future__ import annotations

import argparse
import shlex

from gaitstab_ros.cli import CliError

NAME = "launch"
HELP = "start the node graph described by a graph file (the role of ros2 launch)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("graph", help="graph file (YAML), e.g. config/graph.yaml")
    parser.add_argument("--stop-timeout", type=float, default=5.0, metavar="S",
                        help="on stop, SIGINT, SIGTERM at 50%% and SIGKILL at 80%% of this (default: 5 s)")
    parser.add_argument("--print", dest="print_only", action="store_true",
                        help="validate the graph file, print each node's command line and exit")
    parser.add_argument("--compose", action="store_true",
                        help="run every node in one process on one executor (a component container)")


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.launch import GraphError, load_graph, run_graph

    if args.stop_timeout <= 0:
        raise CliError("--stop-timeout must be > 0")
    try:
        graph = load_graph(args.graph)
        container = graph.container() if args.compose else None  # can it be composed? before anything starts
    except GraphError as exc:
        raise CliError(str(exc)) from None
    if args.print_only:
        if container is not None:
            print(f"{container.name}: {shlex.join(graph.container_command())}")
            return 0
        for node in graph.nodes:
            print(f"{node.name}: {shlex.join(graph.command(node))}")
        return 0
    return run_graph(graph, stop_timeout=args.stop_timeout, compose=args.compose)
