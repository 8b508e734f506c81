"""``gaitstab evaluate legs-real``: the detector and tracker on the shared real recordings.

Detection recall / precision against the labelled legs of ``leg_tracker_positive_1_extracted.bag`` and a run of
the tracker over every scan of ``leg_tracker_demo_stationary.bag`` with a plot of its tracks. Both use a
room-sized region of interest with the laser frame as base_link (``config/leg_tracker_room.yaml``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

_REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--positive", type=Path, default=_REAL / "leg_tracker_positive_1_extracted.bag",
                   help="bag with /training_scan and labelled /leg_cluster_positions")
    p.add_argument("--stationary", type=Path, default=_REAL / "leg_tracker_demo_stationary.bag",
                   help="bag with /scan of people walking past a stationary laser")
    p.add_argument("--params", type=Path, default=None, help="tracker parameters (default: config/leg_tracker_room.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override one parameter")
    p.add_argument("--tolerance", type=float, default=0.15, help="match distance for recall/precision [m]")
    p.add_argument("--plot", type=Path, default=None, help="save the stationary bag's tracks as this PNG")
    p.add_argument("--json", type=Path, default=None, help="write the numbers as JSON here")


def run(args: argparse.Namespace) -> int:
    import json

    from gaitstab_ros.bag import BagError
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.cli.legs_evaluate import load_config
    from gaitstab_ros.lab.legs.realscans import (labelled_detection_scores, plot_tracks, read_labelled, track_bag,
                                             track_summary)
    from gaitstab_ros.paths import config_dir

    config = load_config(args.params or (config_dir() / "leg_tracker_room.yaml"), args.set)
    out: dict = {}
    try:
        if args.positive:
            s = labelled_detection_scores(read_labelled(args.positive), config, args.tolerance)
            out["positive"] = s
            print(f"{args.positive.name}: {s['scans']} scans, {s['labels']} labelled legs, {s['detections']} "
                  f"detections; within {s['tolerance_m']:.2f} m: recall {100 * s['recall']:.1f}%, precision "
                  f"{100 * s['precision']:.1f}% (all detections in the room), "
                  f"{100 * s['precision_near_person']:.1f}% (detections within {s['near_person_m']} m of the person)")
        if args.stationary:
            run_ = track_bag(args.stationary, config)
            s = track_summary(run_)
            out["stationary"] = s
            print(f"{args.stationary.name}: {s['scans']} scans, {s['errors']} errors; TRACKING {s['tracking']}, "
                  f"PARTIAL {s['partial']}, LOST {s['lost']}; {s['track_starts']} track start(s), restarts "
                  f"{s['resets']}; {s['mean_detections']:.1f} leg candidates per scan")
            if args.plot:
                plot_tracks(run_, config, args.plot, f"{args.stationary.name}: leg tracks, room ROI")
                print(f"plot written to {args.plot}")
            if s["errors"]:
                return 1
    except BagError as exc:
        raise CliError(str(exc)) from None
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))
    return 0
