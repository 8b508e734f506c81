"""``gaitstab bench legs``: per-scan latency (512/720/1080 beams) and accuracy against particle count.

Pin it to one core for the one-core figures (``taskset -c 0 gaitstab bench legs`` or ``--cpu 0``); the
machine's load is printed with the results.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beams", type=int, nargs="+", default=[512, 720, 1080], help="beam counts to time")
    p.add_argument("--scans", type=int, default=1000, help="timed scans per beam count")
    p.add_argument("--particles", type=int, nargs="*", default=[16, 32, 64, 128, 256],
                   help="particle counts (per leg and phase) for the accuracy sweep; none to skip it")
    p.add_argument("--bags", type=Path, default=None,
                   help="simulated bags for the accuracy sweep (default: synthetic walks)")
    p.add_argument("--params", type=Path, default=None, help="tracker parameters (default: config/leg_tracker.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override one parameter")
    p.add_argument("--cpu", type=int, default=None, help="pin this process to one CPU first")
    p.add_argument("--json", type=Path, default=None, help="write the results as JSON here")


def run(args: argparse.Namespace) -> int:
    import json
    import os

    from gaitstab_ros.cli import CliError
    from gaitstab_ros.lab.legs.bench import accuracy_vs_particles, latency, machine_note
    from gaitstab_ros.cli.legs_evaluate import load_config

    if args.cpu is not None:
        try:
            os.sched_setaffinity(0, {args.cpu})
        except (OSError, AttributeError) as exc:
            raise CliError(f"cannot pin to CPU {args.cpu}: {exc}") from None
    config = load_config(args.params, args.set)
    note = machine_note()
    print(f"leg tracker bench: {config.particles_per_mode} particles per leg and phase; {note}")
    out: dict = {"machine": note, "latency": [], "particles": []}
    print(f"{'beams':>6}{'fov':>7}{'median ms':>11}{'p90 ms':>9}{'p99 ms':>9}{'max ms':>9}"
          f"{'cpu median':>12}{'cpu p99':>9}")
    for beams in args.beams:
        r = latency(config, beams, args.scans)
        out["latency"].append(r)
        print(f"{beams:>6}{r['fov_deg']:>6.0f}°{r['median_ms']:>11.3f}{r['p90_ms']:>9.3f}{r['p99_ms']:>9.3f}"
              f"{r['max_ms']:>9.3f}{r['cpu_median_ms']:>12.3f}{r['cpu_p99_ms']:>9.3f}")
    if args.particles:
        runs = None
        if args.bags:
            from gaitstab_ros.lab.legs.bagdata import find_bags, read_sim_bag

            runs = [read_sim_bag(b) for b in find_bags(args.bags)]
            if not runs:
                raise CliError(f"no bags under {args.bags}")
        src = f"{len(runs)} simulated bag(s)" if runs else "synthetic walks"
        print(f"accuracy against particles per leg and phase ({src}):")
        print(f"{'particles':>10}{'RMSE cm':>9}{'phase %':>9}{'LOST %':>8}{'ms/scan':>9}")
        for r in accuracy_vs_particles(config, args.particles, runs):
            out["particles"].append(r)
            print(f"{r['particles_per_mode']:>10}{100 * r['rmse_m']:>9.2f}{100 * r['phase_accuracy']:>9.1f}"
                  f"{100 * r['lost_fraction']:>8.2f}{r['mean_ms']:>9.3f}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0
