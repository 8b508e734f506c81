"""``gaitstab bag-info BAG``: topics, types, counts and time span of a bag (any format we read)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gaitstab_ros.cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path)


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros.bag import BagError, BagReader

    try:
        with BagReader(args.bag) as bag:
            topics = bag.topics()
            span = (bag.end_time - bag.start_time) * 1e-9 if topics else 0.0
            print(f"{args.bag}: {'ROS 1' if bag.is_ros1 else 'ROS 2'} bag, {span:.2f} s, "
                  f"{sum(t.count for t in topics.values())} messages")
            for t in sorted(topics.values(), key=lambda t: t.name):
                print(f"  {t.name:<40} {t.msgtype:<40} {t.count:>8}")
            stale = bag.stale_definitions()
            if stale:
                print(f"  note: {', '.join(stale)} recorded with another definition than this gaitstab's msg_defs/ "
                      "(readable offline; not replayable into today's nodes)")
    except BagError as exc:
        raise CliError(str(exc)) from None
    return 0
