"""``gaitstab simulate``: simulated rollator users, one compressed mcap bag per subject plus manifest.json.

Without ``--subjects`` / ``--profile`` it writes the default benchmark dataset (five subjects of different
pathological profiles, 62 s each, about 11,000 LRF frames, see docs/simulator.md); ``--sample`` writes the
small sample bag instead; ``--from-mocap FILE`` writes one bag from a real recording (a .trc or .c3d marker
trial, optionally zipped, or an OpenSim .mot/.sto of joint angles) replayed at the rollator
(``gaitstab_ros.sim.mocap_walk``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

NAME = "simulate"
HELP = "simulate rollator users: one mcap bag per subject with sensors and ground truth"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gaitstab_ros.sim.profiles import PROFILES

    parser.add_argument("--out", type=Path, required=True, help="output folder (created)")
    parser.add_argument("--subjects", type=int, default=None,
                        help="number of subjects (default: the five-subject benchmark cohort)")
    parser.add_argument("--duration", type=float, default=None, help="seconds per subject (default 62)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (same seed, same bags)")
    parser.add_argument("--profile", action="append", choices=sorted(PROFILES), metavar="NAME",
                        help=f"gait profile, repeatable; subjects cycle through them ({', '.join(PROFILES)})")
    parser.add_argument("--sample", action="store_true",
                        help="write only the sample bag (one minute, one stumbling subject) to OUT/sample")
    parser.add_argument("--from-mocap", type=Path, default=None, metavar="FILE",
                        help="one bag from real motion capture: a .trc or .c3d (or zipped .c3d) marker trial, or an "
                             "OpenSim .mot/.sto of joint angles; its length is the recording's")
    parser.add_argument("--height", type=float, default=None, metavar="H",
                        help="body height [m] for --from-mocap (needed for .mot/.sto; overrides a marker file's)")
    parser.add_argument("--no-camera", action="store_true", help="leave out the RGB-D topics (LRF and ground truth only)")
    parser.add_argument("--scene", choices=("plain", "busy"), default="plain",
                        help="busy: passers-by, people crossing behind the user, a companion beside the user and "
                             "chairs and tables around the laser, with ground truth of who is who (default plain)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.sim.dataset import (DEFAULT_DURATION, default_cohort, make_sample_bag, random_subjects,
                                          simulate_dataset)
    from gaitstab_ros.sim.session import SensorSetup

    setup = SensorSetup(camera_enabled=not args.no_camera, scene=args.scene)
    if args.duration is not None and not args.duration > 1.0:
        raise CliError("--duration must be more than 1 second")
    if args.subjects is not None and args.subjects < 1:
        raise CliError("--subjects must be at least 1")
    if args.from_mocap is None and args.height is not None:
        raise CliError("--height goes with --from-mocap")
    if args.from_mocap is not None:
        clash = [o for o, v in (("--subjects", args.subjects), ("--profile", args.profile),
                                ("--duration", args.duration), ("--sample", args.sample)) if v]
        if clash:
            raise CliError(f"--from-mocap takes no {', '.join(clash)} (one recorded subject, the recording's length)")
    if args.out.exists() and not args.out.is_dir():
        raise CliError(f"{args.out} exists and is not a folder")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create {args.out}: {exc}") from None

    if args.from_mocap is not None:
        return _run_mocap(args, setup)

    if args.sample:
        if args.subjects or args.profile or args.duration:
            raise CliError("--sample takes no --subjects, --profile or --duration")
        s = make_sample_bag(args.out / "sample", setup)
        print(f"wrote {args.out / 'sample'}: {s.lrf_frames} scans, safe share {s.safe_share:.1%}, "
              f"{s.fall_risk_episodes} fall-risk episodes")
        return 0

    duration = args.duration if args.duration is not None else DEFAULT_DURATION
    if args.subjects is None and not args.profile:
        subjects = default_cohort()
    else:
        subjects = random_subjects(args.subjects or len(args.profile), args.profile, args.seed)

    bar, progress = _progress_bar(args.quiet)
    try:
        manifest = simulate_dataset(subjects, duration, args.seed, args.out, setup, progress)
    finally:
        bar.close()
    tot = manifest["totals"]
    for s in manifest["subjects"]:
        print(f"{s['bag']:28s} {s['lrf_frames']:6d} scans  safe {s['safe_share']:6.1%}  "
              f"fall-risk episodes {s['fall_risk_episodes']:3d}")
    print(f"total: {tot['lrf_frames']} scans, safe share {tot['safe_share']:.1%}; manifest: {args.out / 'manifest.json'}")
    json.dumps(manifest)  # fail loudly here rather than leave a manifest that does not load
    return 0


def _progress_bar(quiet: bool):
    """A percentage bar on stderr and the ``progress(fraction)`` callback that moves it."""
    from tqdm import tqdm

    bar = tqdm(total=100, unit="%", file=sys.stderr, disable=quiet, desc="simulate",
               bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f}% [{elapsed}<{remaining}]")

    def progress(f: float) -> None:
        bar.n = round(100 * f, 1)
        bar.refresh()

    return bar, progress


def _run_mocap(args: argparse.Namespace, setup) -> int:
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.sim.mocap import MocapError
    from gaitstab_ros.sim.mocap_walk import load_walk, simulate_mocap

    try:
        loaded = load_walk(args.from_mocap, args.height, laser_x=setup.rollator.laser.x)
    except MocapError as exc:
        raise CliError(" ".join(str(exc).split())) from None
    except ImportError as exc:  # ezc3d for .c3d files
        raise CliError(f"cannot read {args.from_mocap.name}: {exc}") from None
    bar, progress = _progress_bar(args.quiet)
    try:
        manifest, s = simulate_mocap(args.from_mocap, args.out, args.height, args.seed, setup, progress, loaded)
    finally:
        bar.close()
    m = manifest["mocap"]
    print(f"{s.bag}: {s.lrf_frames} scans, {s.camera_frames} camera frames over {m['duration']:.2f} s of "
          f"{m['walk']}; {m['mean_speed']:.2f} m/s, safe share {s.safe_share:.1%}; "
          f"manifest: {args.out / 'manifest.json'}")
    json.dumps(manifest)
    return 0
