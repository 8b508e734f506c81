"""The ``gaitstab`` command: one entry point, one module per subcommand.

Each subcommand module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported lazily so that ``gaitstab --help`` stays fast and a subcommand's heavy imports
(rclpy, torch) are paid only when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand name -> module under gaitstab_ros.cli
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("demo_cmd", "the main job: replay the bundled sample walk through the whole graph, report alarms"),
    "launch": ("launch_cmd", "start the node graph described by a graph file (the role of ros2 launch)"),
    "replay": ("replay_cmd", "replay a bag's inputs through a live graph and record its outputs"),
    "doctor": ("doctor_cmd", "check the install: rclpy, RMW, messages, DDS loopback, config, models"),
    "bag-info": ("baginfo_cmd", "print topics, types and message counts of a bag"),
    "simulate": ("simulate_cmd", "simulate rollator users: one mcap bag per subject with sensors and ground truth"),
    "plot-session": ("plot_session_cmd", "draw a simulated session: top-down view and time series"),
    "evaluate": ("evaluate_cmd", "evaluate one part offline against ground truth (evaluate legs ...)"),
    "experiments": ("experiments_cmd", "the paper's stability tables (architectures, windows, baselines) and ROC"),
    "train": ("train_cmd", "train the shipped stability model from scratch (models/)"),
    "bench": ("bench_cmd", "benchmark one part: latency and accuracy against cost (bench legs ...)"),
}


class CliError(Exception):
    """A user-facing error: printed as one line, exit code 2."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="gaitstab", description="gaitstab: on-robot fall-risk alarms for rollator users")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (modname, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=modname)
        if name == chosen:
            importlib.import_module(f"gaitstab_ros.cli.{modname}").add_arguments(p)
    args = parser.parse_args(argv)
    # every participant this command makes, and the nodes it starts, discover each other quickly
    from gaitstab_ros.launch.dds import apply_discovery_profile

    apply_discovery_profile()
    module = importlib.import_module(f"gaitstab_ros.cli.{args._module}")
    try:
        return int(module.run(args) or 0)
    except CliError as exc:
        print(f"gaitstab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
