"""``gaitstab evaluate graph --bags DIR [--out OUTDIR] [--json FILE] [--jobs N]``: the whole graph, offline.

For every bag under DIR (folders with ``metadata.yaml``), the leg tracker, CoM estimator and stability predictor
cores chained in one process without DDS, as the lockstep replay drives the launched graph
(:mod:`gaitstab_ros.lab.graph`; the parameters of ``config/*.yaml``, the model of ``models/``). Writes one
``.npz`` of per-frame arrays per bag under OUTDIR (its path under DIR, ``/`` as ``__``), prints one line per bag
and a summary with the real-time factor (seconds of bag per second of wall time); ``--json`` writes the same
figures. ``--jobs N`` runs N bags at once in worker processes (each on one core, as the nodes).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bags", type=Path, required=True, help="folder of bags (or one bag directory)")
    p.add_argument("--out", type=Path, default=None, help="write one .npz of per-frame outputs per bag here")
    p.add_argument("--json", type=Path, default=None, help="write the per-bag figures and the summary as JSON here")
    p.add_argument("--jobs", type=int, default=1, help="bags processed at once, in worker processes (default 1)")
    p.add_argument("--leg-params", type=Path, default=None, help="default: config/leg_tracker.yaml")
    p.add_argument("--com-params", type=Path, default=None, help="default: config/com_estimator.yaml")
    p.add_argument("--stability-params", type=Path, default=None, help="default: config/stability_predictor.yaml")


def _output_name(bag: Path, root: Path) -> str:
    rel = bag.relative_to(root) if bag != root else Path(bag.name)
    return "__".join(rel.parts) + ".npz"


def _one(bag: Path, root: Path, out: Path | None, params: tuple) -> dict:
    import numpy as np

    from gaitstab_ros.lab import graph

    run = graph.run_bag(bag, _config(params))
    if out is not None:
        graph.save(run, out / _output_name(bag, root))
    risk = run.fall_risk
    return {"bag": str(bag), "bag_s": run.bag_s, "wall_s": run.wall_s, "frames": int(len(run.gait["stamp"])),
            "fall_risk": int(len(risk["stamp"])), "heartbeats": int(risk["heartbeat"].sum()),
            "states": {n: int(np.sum(risk["state"] == v)) for n, v in (("SAFE", 0), ("FALL_RISK", 1), ("UNKNOWN", 2))},
            "counters": run.counters}


_CONFIGS: dict = {}


def _config(params: tuple):
    from gaitstab_ros.lab import graph

    if params not in _CONFIGS:  # once per process
        _CONFIGS[params] = graph.GraphConfig.from_files(*params)
    return _CONFIGS[params]


def run(args: argparse.Namespace) -> int:
    import json
    import sys
    import time
    from concurrent.futures import ProcessPoolExecutor

    from tqdm import tqdm

    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.lab.graph import find_bags
    from gaitstab_ros.params import ParameterError
    from gaitstab_ros.stability.artifact import ModelFileError

    if not args.bags.exists():
        raise CliError(f"{args.bags}: no such file or directory")
    if args.jobs < 1:
        raise CliError("--jobs must be at least 1")
    bags = find_bags(args.bags)
    if not bags:
        raise CliError(f"no bags (folders with metadata.yaml) under {args.bags}")
    params = (args.leg_params, args.com_params, args.stability_params)
    try:
        _config(params)  # errors up front, before any bag
    except (ParameterError, ModelFileError) as exc:
        raise CliError(str(exc)) from None
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    bar = tqdm(total=len(bags), desc="evaluating bags", unit="bag", file=sys.stderr)
    try:
        if args.jobs == 1:
            for bag in bags:
                rows.append(_one(bag, args.bags, args.out, params))
                bar.update()
        else:
            with ProcessPoolExecutor(args.jobs) as pool:
                for row in pool.map(_one, bags, [args.bags] * len(bags), [args.out] * len(bags),
                                    [params] * len(bags)):
                    rows.append(row)
                    bar.update()
    except BagError as exc:
        raise CliError(str(exc)) from None
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    bag_s = sum(r["bag_s"] for r in rows)
    cpu = sum(r["wall_s"] for r in rows)
    for r in rows:
        s = r["states"]
        print(f"{r['bag']}: {r['bag_s']:.1f} s of bag in {r['wall_s']:.2f} s ({r['bag_s'] / r['wall_s']:.1f}x), "
              f"{r['frames']} frames, SAFE {s['SAFE']} FALL_RISK {s['FALL_RISK']} UNKNOWN {s['UNKNOWN']}, "
              f"{r['heartbeats']} heartbeats")
    summary = {"bags": len(rows), "bag_s": bag_s, "wall_s": wall, "realtime_factor": bag_s / wall if wall else None,
               "per_bag_realtime_factor": bag_s / cpu if cpu else None, "jobs": args.jobs}
    print(f"{len(rows)} bags, {bag_s:.1f} s of bag in {wall:.2f} s wall: {summary['realtime_factor']:.1f}x real time "
          f"({summary['per_bag_realtime_factor']:.1f}x per bag on one core, {args.jobs} job(s))")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"summary": summary, "bags": rows}, indent=2, default=str) + "\n")
    return 0
