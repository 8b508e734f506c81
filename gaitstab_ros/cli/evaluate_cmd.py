"""``gaitstab evaluate TARGET ...``: offline evaluation of one part of the system.

A new target is one more entry in ``TARGETS`` (dispatch: ``gaitstab_ros.cli.targets``).
"""

from __future__ import annotations

import argparse

from gaitstab_ros.cli.targets import add_target_arguments, run_target

# target -> (module, help)
TARGETS: dict[str, tuple[str, str]] = {
    "legs": ("gaitstab_ros.cli.legs_evaluate", "leg tracker (IMM-PF + JPDA) vs the NN-KF baseline on simulated bags"),
    "legs-real": ("gaitstab_ros.cli.legs_real", "leg detector and tracker on the shared real laser recordings"),
    "com": ("gaitstab_ros.cli.com_evaluate", "CoM estimator (UKF) vs the raw pose detections on simulated bags (Table II)"),
    "graph": ("gaitstab_ros.cli.graph_evaluate", "the three cores chained offline, as the lockstep replay (bulk, per-frame .npz)"),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_target_arguments(p, TARGETS)


def run(args: argparse.Namespace) -> int:
    return run_target(args)
