"""``gaitstab replay IN_BAG --out OUT_BAG``: drive a live graph from a bag and record its outputs.

Everything that can be checked without a graph is checked before one starts (a one-line error, exit code
2, nothing started): the contract and graph files, that every output path can be written
(:func:`check_outputs`), and the input bag against the contract (``check_bag``: it opens, reads through, has
the contract's inputs with their types).

With ``--graph`` the replay runs the graph in a DDS domain of its own (``launch.domain.claim_domain``:
``ROS_DOMAIN_ID`` if set, else a free one; said in the output), accepts outputs only from that graph's nodes
and ends at once, with a one-line error (exit code 2), when a foreign publisher appears on a recorded topic or
the graph stops (:func:`graph_failure`). ``--compose`` runs that graph's nodes in one process
(``gaitstab launch --compose``). Exit code 1: a lockstep timeout, an input without its outputs or its
acknowledgement, or an input a graph subscriber cannot have received (the summary lists them), unless
``--allow-timeouts``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterable

from gaitstab_ros.cli import CliError
from gaitstab_ros.paths import config_dir


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="input bag (ROS 1 .bag, or ROS 2 bag directory)")
    p.add_argument("--out", type=Path, help="output bag directory (mcap); omitted: record nothing")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep: wait for each input's outputs (reproducible); realtime: the bag's pace")
    p.add_argument("--rate", type=float, default=1.0, help="realtime speed factor (default 1.0)")
    p.add_argument("--contract", type=Path, default=None,
                   help="replay contract YAML (default: config/replay.yaml)")
    p.add_argument("--graph", type=Path, default=None,
                   help="start this graph file with use_sim_time (default: attach to a running graph)")
    p.add_argument("--compose", action="store_true",
                   help="with --graph: run its nodes in one process on one executor (a component container)")
    p.add_argument("--summary-json", type=Path, default=None, help="write the summary as JSON here")
    p.add_argument("--allow-timeouts", action="store_true",
                   help="exit 0 even if lockstep waits timed out or inputs were left without their outputs "
                        "or acknowledgements")


# -- output paths ----------------------------------------------------------------------------------------
def _cannot_write_in(folder: Path) -> str | None:
    """Why no file can be created in the existing folder ``folder`` (None: one can). Tries it: permission
    bits say nothing on read-only mounts, and root passes every permission check."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"cannot write in {folder}: permission denied"
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".gaitstab-write-check-"):
            pass
    except OSError as exc:
        return f"cannot write in {folder}: {exc.strerror or exc}"
    return None


def _creatable(path: Path) -> str | None:
    """Why ``path`` (which does not exist) cannot be created with its missing parent folders."""
    ancestor = path.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"{ancestor} is not a folder"
    return _cannot_write_in(ancestor)


def output_problem(path: Path, kind: str) -> str | None:
    """Why ``path`` cannot be written as an output of ``kind`` (None: it can be).

    ``file``: a file written in place; ``folder``: a folder that files are written into; ``bag``: a bag folder
    that the writer replaces (written beside it, then renamed): an existing folder that is not a bag is refused
    rather than deleted."""
    if kind not in ("file", "folder", "bag"):
        raise ValueError(f"unknown output kind {kind!r}")
    if not (path.exists() or path.is_symlink()):
        return _creatable(path)
    if kind == "file":
        if path.is_dir():
            return "is a folder, not a file"
        return None if os.access(path, os.W_OK) else "is not writable"
    if not path.is_dir():
        return "exists and is not a folder"
    if kind == "folder":
        return _cannot_write_in(path)
    if any(path.iterdir()) and not (path / "metadata.yaml").is_file():
        return ("exists and is not a bag (no metadata.yaml); the output bag would replace it: choose another path "
                "or remove it")
    return _cannot_write_in(path.absolute().parent)


def check_outputs(outputs: Iterable[tuple[str, Path | None, str]], inputs: Iterable[Path] = ()) -> None:
    """Raise CliError (one line) unless every ``(option, path, kind)`` with a path can be written, and no
    bag output would replace or lie inside an input."""
    ins = [p.absolute().resolve() for p in inputs]
    for option, path, kind in outputs:
        if path is None:
            continue
        if kind == "bag":
            out = path.absolute().resolve()
            for src in ins:
                if out == src or out in src.parents or src in out.parents:
                    raise CliError(f"{option} {path}: would replace the input bag {src}")
        problem = output_problem(path, kind)
        if problem is not None:
            raise CliError(f"{option} {path}: {problem}")


def checked_bag(bag: Path, contract):
    """The input bag checked against the contract (``check_bag``), or CliError with its one-line reason."""
    from gaitstab_ros.bag import BagError
    from gaitstab_ros.replay.contract import check_bag

    if not bag.exists():
        raise CliError(f"{bag}: no such bag")
    try:
        return check_bag(bag, contract)
    except BagError as exc:
        raise CliError(str(exc)) from None


def graph_failure(supervisor) -> Callable[[], str | None]:
    """For the replayer: why the graph that ``supervisor`` runs has stopped (None while it runs)."""
    from gaitstab_ros.launch import describe_exit

    def failed() -> str | None:
        code = supervisor.poll()
        if code is None:
            return None
        dead = [f"node '{name}' {describe_exit(codes[-1])}" for name, codes in supervisor.exit_codes().items()
                if codes and codes[-1] != 0]
        return (f"the graph stopped during the replay (launcher exit code {code})"
                + (f": {', '.join(dead)}" if dead else ""))
    return failed


def graph_node_names(graph) -> list[str]:
    """The fully qualified names of the graph's nodes: the only publishers whose outputs a replay accepts."""
    return [graph.fqn(n) for n in graph.nodes]


def graph_options(graph, supervisor) -> dict:
    """The Replayer's options for a graph that ``supervisor`` runs for it: whose outputs count, when the graph
    has stopped, which nodes were respawned."""
    def restarts() -> dict[str, int]:
        return {graph.fqn(graph.node(name)): n for name, n in supervisor.restarts().items()}

    return {"graph_nodes": graph_node_names(graph), "graph_failed": graph_failure(supervisor),
            "graph_restarts": restarts}


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.bag import BagError
    from gaitstab_ros.replay.contract import ContractError, load_contract

    contract_path = args.contract or (config_dir() / "replay.yaml")
    try:
        contract = load_contract(contract_path)
    except ContractError as exc:
        raise CliError(str(exc)) from None
    if not args.rate > 0:
        raise CliError(f"--rate must be positive, got {args.rate:g}")
    graph = None
    if args.graph is not None:
        from gaitstab_ros.launch import GraphError, load_graph

        try:
            graph = dataclasses.replace(load_graph(args.graph), use_sim_time=True)
            if args.compose:
                graph.container()  # can it be composed? before anything starts
        except GraphError as exc:
            raise CliError(str(exc)) from None
    elif args.compose:
        raise CliError("--compose needs --graph (it says how the replay starts the graph)")
    check_outputs([("--out", args.out, "bag"), ("--summary-json", args.summary_json, "file")], [args.bag])
    checked = checked_bag(args.bag, contract)
    print(checked.line(), flush=True)
    from gaitstab_ros.rostools.replay import Replayer, ReplayError  # rclpy only past this point

    supervisor = None
    try:
        options = {}
        if graph is not None:
            from gaitstab_ros.launch import Supervisor
            from gaitstab_ros.launch.domain import claim_domain, domain_line

            domain, chosen = claim_domain()  # rclpy reads it when the replayer starts, below
            print(domain_line(domain, chosen), flush=True)
            supervisor = Supervisor(graph, env=dict(os.environ), compose=args.compose)
            supervisor.start()
            options = graph_options(graph, supervisor)
        with Replayer(contract, warn=lambda line: print(line, file=sys.stderr, flush=True), **options) as replayer:
            stats = replayer.run(args.bag, args.out, mode=args.mode, rate=args.rate, checked=checked)
    except (BagError, ReplayError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if supervisor is not None:
            supervisor.stop()
    print(stats.format(args.mode))
    if args.out is not None:
        print(f"  wrote {args.out}")
    if args.summary_json is not None:
        args.summary_json.parent.mkdir(parents=True, exist_ok=True)
        args.summary_json.write_text(json.dumps(stats.to_dict(args.mode), indent=2) + "\n")
    if stats.failed and not args.allow_timeouts:
        return 1
    return 0
