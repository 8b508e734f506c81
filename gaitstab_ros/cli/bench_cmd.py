"""``gaitstab bench TARGET ...``: benchmarks of one part of the system.

A new target is one more entry in ``TARGETS`` (dispatch: ``gaitstab_ros.cli.targets``).
"""

from __future__ import annotations

import argparse

from gaitstab_ros.cli.targets import add_target_arguments, run_target

# target -> (module, help)
TARGETS: dict[str, tuple[str, str]] = {
    "legs": ("gaitstab_ros.cli.legs_bench", "leg tracker: per-scan latency by beam count, accuracy against particle count"),
    "com": ("gaitstab_ros.cli.com_bench", "CoM estimator: UKF step, per-frame work without the detector, detector per frame"),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_target_arguments(p, TARGETS)


def run(args: argparse.Namespace) -> int:
    return run_target(args)
