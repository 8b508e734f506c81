#!/usr/bin/env python
"""Leg tracker benchmark, runnable on its own: same as ``gaitstab bench legs`` (see --help).

    taskset -c 0 .venv/bin/python scripts/bench_legs.py --json out/bench_legs.json
"""

import argparse
import sys

from gaitstab_ros.cli import CliError
from gaitstab_ros.cli import legs_bench as cli_bench

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cli_bench.add_arguments(parser)
    try:
        sys.exit(cli_bench.run(parser.parse_args()))
    except CliError as exc:
        print(f"bench_legs: error: {exc}", file=sys.stderr)
        sys.exit(2)
