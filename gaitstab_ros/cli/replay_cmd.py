"""``gaitstab replay IN_BAG --out OUT_BAG``: drive a live graph from a bag and record its outputs."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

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
    p.add_argument("--summary-json", type=Path, default=None, help="write the summary as JSON here")
    p.add_argument("--allow-timeouts", action="store_true", help="exit 0 even if lockstep waits timed out")


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.bag import BagError
    from gaitstab_ros.replay.contract import ContractError, load_contract

    contract_path = args.contract or (config_dir() / "replay.yaml")
    try:
        contract = load_contract(contract_path)
    except ContractError as exc:
        raise CliError(str(exc)) from None
    if not args.bag.exists():
        raise CliError(f"{args.bag}: no such bag")
    from gaitstab_nodes.replay import Replayer, ReplayError  # rclpy only past this point

    supervisor = None
    try:
        if args.graph is not None:
            from gaitstab_ros.launch import GraphError, Supervisor, load_graph

            try:
                graph = dataclasses.replace(load_graph(args.graph), use_sim_time=True)
            except GraphError as exc:
                raise CliError(str(exc)) from None
            from gaitstab_ros.launch.domain import claim_domain

            domain, chosen = claim_domain()  # rclpy reads it when the replayer starts, below
            print(f"DDS domain {domain} ({'free on this host' if chosen else 'ROS_DOMAIN_ID'})", flush=True)
            supervisor = Supervisor(graph, env=dict(os.environ))
            supervisor.start()
        with Replayer(contract) as replayer:
            stats = replayer.run(args.bag, args.out, mode=args.mode, rate=args.rate)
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
    if stats.timeouts and not args.allow_timeouts:
        return 1
    return 0
