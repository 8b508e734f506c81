"""``gaitstab evaluate com --bags DIR [--json FILE] [--figure PNG]``: the CoM estimator on simulated bags.

Runs the CoM pipeline offline over every bag under DIR with the parameters of ``config/com_estimator.yaml``
(or ``--params`` / ``--set``) and prints the paper's Table II (RMSE per subject and mean, in cm) for the
UKF and for the raw detections, side by side (rows: see :mod:`gaitstab_ros.lab.com.evaluate`). ``--figure``
draws the paper's Fig. 4 (forward CoM displacement: ground truth, raw detections, UKF) for one bag.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bags", type=Path, required=True, help="folder of simulated bags (or one bag directory)")
    p.add_argument("--params", type=Path, default=None, help="parameters (default: config/com_estimator.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override one com_estimator parameter (YAML value), repeatable")
    p.add_argument("--json", type=Path, default=None, help="write all scores (per bag and mean) as JSON here")
    p.add_argument("--figure", type=Path, default=None, help="write a Fig. 4-like PNG here")
    p.add_argument("--figure-bag", default=None, help="bag (name under --bags) for the figure (default: the first)")
    p.add_argument("--figure-start", type=float, default=5.0, help="figure window start [s into the bag]")
    p.add_argument("--figure-seconds", type=float, default=12.0, help="figure window length [s]")


def _overrides(items: list[str]) -> dict:
    import yaml

    from gaitstab_ros.cli import CliError

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise CliError(f"--set wants NAME=VALUE, got {item!r}")
        out[name.strip()] = yaml.safe_load(value)
    return out


def run(args: argparse.Namespace) -> int:
    import json

    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.com import config
    from gaitstab_ros.lab.com import evaluate
    from gaitstab_ros.params import ParameterError
    from gaitstab_ros.paths import config_dir

    path = args.params or (config_dir() / "com_estimator.yaml")
    try:
        values = config.load(path, _overrides(args.set))
    except ParameterError as exc:
        raise CliError(str(exc)) from None
    if not args.bags.exists():
        raise CliError(f"{args.bags}: no such file or directory")
    bags = evaluate.find_bags(args.bags)
    if not bags:
        raise CliError(f"no bags (folders with metadata.yaml) under {args.bags}")
    print(f"CoM estimator on {len(bags)} bag(s) under {args.bags}; parameters {path}"
          f"{' + ' + ', '.join(args.set) if args.set else ''}; motion model '{values['motion_model']}'")
    try:
        scores, traces = evaluate.evaluate(bags, values)
    except BagError as exc:
        raise CliError(str(exc)) from None
    print(evaluate.table(scores))
    summ = evaluate.summary(scores)
    m = summ["mean"]
    print(f"UKF beats the held raw detections at the laser rate on every subject: "
          f"{'yes' if summ['ukf_beats_held_raw_everywhere'] else 'no'}; at the detection stamps: "
          f"{'yes' if summ['ukf_beats_raw_at_detections_everywhere'] else 'no'}")
    print(f"mean UKF RMSE {100 * m['rmse_ukf']:.2f} cm at the laser rate, {100 * m['rmse_ukf_det']:.2f} cm at the "
          f"detections (paper, Table II: 3.71 cm)")
    if args.figure is not None:
        pick = next((t for t in traces if t.name == args.figure_bag), None) if args.figure_bag else traces[0]
        if pick is None:
            raise CliError(f"--figure-bag {args.figure_bag!r} is not one of {[t.name for t in traces]}")
        out = evaluate.plot_forward_displacement(pick, args.figure, args.figure_seconds, args.figure_start)
        print(f"figure: {out}")
    if args.json is not None:
        summ["params"] = {k: values[k] for k in sorted(values)}
        summ["bags"] = [str(b) for b in bags]
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summ, indent=2, default=float) + "\n")
        print(f"scores: {args.json}")
    return 0
