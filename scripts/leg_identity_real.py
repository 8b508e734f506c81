#!/usr/bin/env python3
"""Does a track stay on its person? The leg tracker over the shared real ``leg_tracker_demo_stationary.bag``.

The bag (people walking past a stationary laser in a room, 1265 scans, no labels) is tracked with
``config/leg_tracker_room.yaml`` (or ``--params``); printed per run:

- tracked scans, track starts and restarts by reason, median track length;
- **scans on furniture**: tracked scans whose seen legs all stand where leg candidates had stood for
  ``--furniture-after`` s (20 s: longer than anyone stands still in this recording) — a track held by a table
  leg instead of a person;
- **jumps**: consecutive scans of one track whose tracked person (midway between its legs) moved more than
  ``--jump`` m in one scan (0.5 m per 0.1 s: faster than a walking person; a track hopping to someone else).

``--plot FILE`` draws x and y of every track over time (one colour per track) over all leg candidates (grey).
Run: ``.venv/bin/python scripts/leg_identity_real.py --plot docs/leg_identity_real.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gaitstab_ros.lab.legs.realscans import identity_run, plot_identity  # noqa: E402

BAG = ROOT.parent / "shared" / "data" / "real" / "leg_tracker_demo_stationary.bag"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bag", type=Path, default=BAG)
    p.add_argument("--params", type=Path, default=ROOT / "config" / "leg_tracker_room.yaml")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--furniture-after", type=float, default=20.0)
    p.add_argument("--jump", type=float, default=0.5)
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    if not args.bag.exists():
        print(f"no bag at {args.bag}", file=sys.stderr)
        return 2
    from gaitstab_ros.cli.legs_evaluate import load_config

    config = load_config(args.params, args.set)
    r = identity_run(args.bag, config, args.furniture_after, args.jump)
    shown = {k: v for k, v in r.items() if not k.startswith("_")}
    print(json.dumps(shown, indent=1))
    if args.json:
        args.json.write_text(json.dumps(shown, indent=1))
    if args.plot:
        plot_identity(r, args.plot, f"{args.bag.name}: tracks ({r['tracks']}) over the leg candidates")
        print(f"plot written to {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
