"""``gaitstab evaluate legs --bags DIR [--json FILE]``: tracker vs baseline on simulated bags.

Runs the tracker core offline over every bag under DIR (``/scan`` + ``/ground_truth/gait_state``), with the
parameters of ``config/leg_tracker.yaml`` (or ``--params``), and prints both methods' scores side by side.

``gaitstab evaluate legs --real BAG --truth TOPIC [--truth-kind legs] [--scan-topic TOPIC]``: the tracker over a
recorded bag with person-position ground truth (PoseArray, PoseStamped, PointStamped, people types such as
``leg_tracker/msg/PersonArray``), scored with CLEAR-MOT as the leg_tracker benchmarks do (Munkres matching at
0.75 m: MOTA, MOTP, misses, false positives, id switches) plus the share of truth frames with the tracked
person within 0.3 m, its RMSE and the restarts (``gaitstab_ros.lab.legs.realscans.evaluate_person_positions``).
Parameters default to ``config/leg_tracker_room.yaml`` there; the simulated-bag evaluation is skipped.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bags", type=Path, default=None, help="folder of simulated bags (or one bag directory)")
    p.add_argument("--params", type=Path, default=None, help="tracker parameters (default: config/leg_tracker.yaml; "
                   "with --real: config/leg_tracker_room.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override one tracker parameter (YAML value), repeatable")
    p.add_argument("--json", type=Path, default=None, help="write all scores (per bag and pooled) as JSON here")
    p.add_argument("--baseline-accel", type=float, default=None, help="baseline CV acceleration noise [m/s^2]")
    p.add_argument("--baseline-swing-speed", type=float, default=None,
                   help="baseline relative-speed threshold for a swing [m/s]")
    p.add_argument("--quiet", action="store_true", help="no per-bag lines")
    real = p.add_argument_group("recorded bag with person positions (instead of --bags)")
    real.add_argument("--real", type=Path, default=None, metavar="BAG",
                      help="a recorded bag (ROS 1 or ROS 2) with laser scans and person-position ground truth")
    real.add_argument("--truth", default=None, metavar="TOPIC", help="the ground-truth topic (needed with --real)")
    real.add_argument("--truth-kind", choices=("persons", "legs"), default="persons",
                      help="what the truth positions are: persons, or legs (pairs averaged into persons)")
    real.add_argument("--truth-tolerance", type=float, default=0.1, metavar="S",
                      help="a scan is scored against the truth message nearest in time within this [s]")
    real.add_argument("--scan-topic", default=None, metavar="TOPIC",
                      help="the LaserScan topic (default: the bag's only one)")
    real.add_argument("--match-distance", type=float, default=0.75, metavar="M",
                      help="CLEAR-MOT matching threshold [m]")
    real.add_argument("--near", type=float, default=0.3, metavar="M",
                      help="'on the person' distance for the single-user share [m]")
    real.add_argument("--leg-pair-max", type=float, default=0.8, metavar="M",
                      help="with --truth-kind legs: two legs at most this far apart are one person [m]")


def parse_overrides(items: list[str]) -> dict:
    """``["a=1", "b=[1, 2]"]`` -> ``{"a": 1, "b": [1, 2]}`` (values parsed as YAML)."""
    import yaml

    from gaitstab_ros.cli import CliError

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise CliError(f"--set wants NAME=VALUE, got {item!r}")
        out[name.strip()] = yaml.safe_load(value)
    return out


def load_config(params: Path | None, overrides: list[str]):
    """The tracker config from a params file (default config/leg_tracker.yaml) plus ``--set`` overrides."""
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.legs.config import LegTrackerConfig
    from gaitstab_ros.params import ParameterError
    from gaitstab_ros.paths import config_dir

    path = params or (config_dir() / "leg_tracker.yaml")
    try:
        return LegTrackerConfig.from_file(path, parse_overrides(overrides))
    except ParameterError as exc:
        raise CliError(str(exc)) from None


def _write_json(path: Path, result: dict, config) -> None:
    import dataclasses
    import json

    result["config"] = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1, default=float))
    print(f"scores written to {path}")


def format_real_report(r: dict) -> str:
    """The numbers of :func:`~gaitstab_ros.lab.legs.realscans.evaluate_person_positions` as a few lines."""
    m, n = r["clear_mot"], r["near"]
    kind = "legs paired into persons" if r["truth_kind"] == "legs" else "persons"
    lines = [f"{Path(r['bag']).name}: {r['scans']} scans on {r['scan_topic']} (frame {r['scan_frame']}), truth "
             f"{r['truth_topic']} ({r['truth_type']}, {kind}, frame {', '.join(r['truth_frames']) or '(none)'})",
             f"scored {r['scored_scans']} scans (truth within {r['tolerance_s']:.3g} s, {r['clock']}); "
             f"{r['true_persons']} true persons"
             + (f" ({r['persons_from_one_leg']} from one leg)" if r["persons_from_one_leg"] is not None else "")
             + f"; a person tracked in {r['tracked_scans']} of {r['scans']} scans",
             f"CLEAR-MOT at {m['threshold_m']:.2f} m: MOTA {m['mota']:.3f}, MOTP {m['motp_m']:.3f} m, "
             f"misses {m['misses']}, false positives {m['false_positives']}, id switches {m['id_switches']} "
             f"({r['track_ids']} track id{'' if r['track_ids'] == 1 else 's'})",
             f"within {n['radius_m']:.2f} m of the nearest true person: {100 * n['within']:.1f}% of "
             f"{n['truth_frames']} truth frames; RMSE {n['rmse_m']:.3f} m over {n['tracked']} tracked; restarts "
             f"{r['restarts']}" + (f" ({', '.join(f'{k} {v}' for k, v in sorted(r['restart_reasons'].items()))})"
                                   if r["restart_reasons"] else "")
             + (f"; {r['errors']} scans raised errors" if r["errors"] else "")]
    lines += [f"warning: {w}" for w in r["warnings"]]
    return "\n".join(lines)


def run_real(args: argparse.Namespace) -> int:
    """``evaluate legs --real BAG --truth TOPIC``: see the module docstring."""
    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.lab.legs.realscans import TruthError, evaluate_person_positions
    from gaitstab_ros.paths import config_dir

    if not args.truth:
        raise CliError("--real needs --truth TOPIC (the person-position ground truth)")
    if args.bags is not None:
        raise CliError("give either --bags (simulated) or --real (a recorded bag), not both")
    if not args.truth_tolerance >= 0 or not args.match_distance > 0 or not args.near > 0 or not args.leg_pair_max > 0:
        raise CliError("--truth-tolerance must be >= 0 and --match-distance, --near, --leg-pair-max > 0")
    config = load_config(args.params or (config_dir() / "leg_tracker_room.yaml"), args.set)
    try:
        result = evaluate_person_positions(args.real, args.truth, config, scan_topic=args.scan_topic,
                                           tolerance=args.truth_tolerance, truth_kind=args.truth_kind,
                                           leg_pair_max=args.leg_pair_max, threshold=args.match_distance,
                                           near=args.near)
    except (BagError, TruthError) as exc:
        raise CliError(str(exc)) from None
    print(format_real_report(result))
    if args.json:
        _write_json(args.json, result, config)
    return 1 if result["errors"] else 0


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.lab.legs.baseline import BaselineConfig
    from gaitstab_ros.lab.legs.evaluate import evaluate_bags, format_report

    if args.real is not None:
        return run_real(args)
    if args.bags is None:
        raise CliError("give --bags DIR (simulated bags) or --real BAG --truth TOPIC (a recorded bag)")
    config = load_config(args.params, args.set)
    base = BaselineConfig()
    if args.baseline_accel is not None:
        base = dataclasses.replace(base, accel_std=args.baseline_accel)
    if args.baseline_swing_speed is not None:
        base = dataclasses.replace(base, swing_speed=args.baseline_swing_speed)
    if not args.bags.exists():
        raise CliError(f"{args.bags}: no such folder")
    try:
        result = evaluate_bags(args.bags, config, base, log=(lambda s: None) if args.quiet else print)
    except (BagError, FileNotFoundError) as exc:
        raise CliError(str(exc)) from None
    print(format_report(result))
    if args.json:
        result["baseline_config"] = dataclasses.asdict(base)
        _write_json(args.json, result, config)
    return 0
