"""``gaitstab demo``: the main job on the bundled default — the sample walk through the whole graph.

Makes the deterministic sample bag if needed, launches ``config/graph.yaml`` with simulated time (``--compose``:
its nodes in one process), replays the walk in lockstep, records the outputs, and prints the alarm timeline and
the metrics against the bag's ground truth; writes the output bag and a figure. The graph and contract files, the
output folder and files, and the input bag (``replay_cmd.checked_bag``) are checked before the graph starts. The
graph runs in a DDS domain of its own and only its nodes' outputs are accepted, as with
``gaitstab replay --graph`` (``replay_cmd``): a foreign publisher or the graph stopping ends the demo with a
one-line error.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

from gaitstab_ros.cli import CliError
from gaitstab_ros.paths import config_dir


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bag", type=Path, default=None, help="input bag (default: the bundled sample walk)")
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    p.add_argument("--graph", type=Path, default=None, help="graph file (default config/graph.yaml)")
    p.add_argument("--contract", type=Path, default=None, help="replay contract (default config/replay.yaml)")
    p.add_argument("--compose", action="store_true",
                   help="run the graph's nodes in one process on one executor (a component container)")


def _sample_is_current(path: Path, fingerprint: str) -> bool:
    stamp = path / "simulator.sha256"
    return (path / "metadata.yaml").is_file() and stamp.is_file() and stamp.read_text().strip() == fingerprint


def sample_bag(folder: Path) -> Path:
    """The sample walk under ``folder``, made (again) unless a bag made by this simulator is there."""
    import shutil

    from gaitstab_ros.sim.dataset import make_sample_bag
    from gaitstab_ros.sim.fingerprint import simulator_fingerprint

    path = folder / "sample_walk"
    stamp = path / "simulator.sha256"
    fingerprint = simulator_fingerprint()
    if _sample_is_current(path, fingerprint):
        return path
    if path.exists():
        print(f"the sample walk at {path} was made by another simulator version: making it again", flush=True)
        shutil.rmtree(path)
    print(f"making the sample walk (deterministic simulation) at {path} ...", flush=True)
    make_sample_bag(path)
    stamp.write_text(fingerprint + "\n")
    return path


OUTPUT_BAG, GRAPH_LOG, FIGURE, SUMMARY = "output", "graph.log", "fall_risk.png", "summary.json"


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli.replay_cmd import check_outputs, checked_bag, graph_options
    from gaitstab_ros.launch import GraphError, Supervisor, load_graph
    from gaitstab_ros.replay.contract import ContractError, load_contract
    from gaitstab_ros.lab.stability import replay_report as rr

    out = args.out
    try:
        graph = dataclasses.replace(load_graph(args.graph or config_dir() / "graph.yaml"), use_sim_time=True)
        if args.compose:
            graph.container()  # can it be composed? before anything starts
        contract = load_contract(args.contract or config_dir() / "replay.yaml")
    except (GraphError, ContractError) as exc:
        raise CliError(str(exc)) from None
    outputs = [("--out", out, "folder"), ("--out", out / OUTPUT_BAG, "bag")]
    outputs += [("--out", out / name, "file") for name in (GRAPH_LOG, FIGURE, SUMMARY)]
    if args.bag is None:
        from gaitstab_ros.sim.fingerprint import simulator_fingerprint

        if not _sample_is_current(Path("out") / "sample_walk", simulator_fingerprint()):
            outputs.append(("the sample walk's folder", Path("out") / "sample_walk", "folder"))
    check_outputs(outputs, [args.bag] if args.bag is not None else [])
    bag = args.bag or sample_bag(Path("out"))
    checked = checked_bag(bag, contract)
    print(checked.line(), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    from gaitstab_ros.launch.domain import claim_domain, domain_line

    domain, chosen = claim_domain()  # before rclpy starts: the graph and the replayer share it
    print(domain_line(domain, chosen), flush=True)
    from gaitstab_ros.rostools.replay import Replayer, ReplayError

    out_bag = out / OUTPUT_BAG
    logs = out / GRAPH_LOG
    with open(logs, "w") as logf:
        def log(line: str) -> None:
            logf.write(line + "\n")
            logf.flush()

        how = " in one process" if args.compose else ""
        print(f"launching {len(graph.nodes)} nodes{how} ({', '.join(n.name for n in graph.nodes)}); logs in {logs}",
              flush=True)
        try:
            # __enter__ starts the nodes
            with Supervisor(graph, env=dict(os.environ), log=log, compose=args.compose) as sup:
                with Replayer(contract, **graph_options(graph, sup)) as rep:
                    stats = rep.run(bag, out_bag, mode="lockstep", checked=checked)
                if sup.poll() not in (None, 0):
                    raise CliError(f"the graph stopped during the replay (exit {sup.poll()}); see {logs}")
        except (BagError, ReplayError) as exc:
            raise CliError(f"{exc} (graph logs: {logs})") from None
    print(stats.format("lockstep"))
    outcome = rr.load_outcome(bag, out_bag)
    summary = rr.summarise(outcome)
    print("\nalarm timeline:")
    print(rr.timeline(outcome))
    fm = summary["frame_metrics_decided"]
    ev = summary["episodes"]
    print(f"\nmetrics against ground truth ({summary['frames']} frames, {summary['ground_truth_fall_risk_share'] * 100:.1f} % Fall Risk):")
    print(f"  decided (SAFE/FALL_RISK) {summary['decided_share'] * 100:.1f} % of frames, UNKNOWN {summary['unknown_share'] * 100:.1f} %")
    if fm:
        print(f"  frames: precision {fm['precision']:.3f}  recall {fm['recall']:.3f}  F {fm['f_score']:.3f}  "
              f"accuracy {fm['accuracy']:.3f}  AUC {summary['auc_decided']:.3f}")
    print(f"  episodes: {ev['detected']}/{ev['episodes']} detected, mean delay {ev['mean_delay_s']:.2f} s, "
          f"{ev['false_alarms']} false alarms ({ev['false_alarms_per_min']:.2f} per minute of Safe walking)")
    print(f"  Fall Risk frames reported unsafe (FALL_RISK or UNKNOWN): {summary['unsafe_recall'] * 100:.1f} %")
    e = summary["events"]
    print(f"  for the controller: {e['nuisance_stops_per_min']:.2f} nuisance stops (an UNKNOWN stretch or a false "
          f"alarm starting in Safe walking) per Safe minute; UNKNOWN in {e['unknown_share_of_safe'] * 100:.1f} % of "
          "the Safe frames")
    fig = out / FIGURE
    rr.figure(outcome, fig, title=f"{bag.name}: fall-risk probability and state against ground truth")
    (out / SUMMARY).write_text(json.dumps({"replay": stats.to_dict("lockstep"), "metrics": summary},
                                          indent=1, default=float) + "\n")
    print(f"\nwrote {out_bag} (output bag), {fig} (figure), {out / SUMMARY}")
    return 1 if stats.failed else 0
