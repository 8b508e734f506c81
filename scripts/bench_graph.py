#!/usr/bin/env python3
"""End-to-end benchmarks of the launched graph over DDS (results: docs/performance.md).

    .venv/bin/python scripts/bench_graph.py latency  [--rate-hz 40] [--seconds 60]
    .venv/bin/python scripts/bench_graph.py throughput
    .venv/bin/python scripts/bench_graph.py soak     [--minutes 10] [--speed 2]

* latency: the sample walk replayed in real time with its scans re-timed to ``--rate-hz``; latency is from
  publishing a scan to receiving the fall_risk with its stamp (the replay tool's matching); CPU share per
  node from /proc over the run.
* throughput: lockstep replay of the sample walk as fast as the graph goes, as a multiple of real time.
* soak: a long simulated walk (``--minutes``) in real time × ``--speed``; RSS per node and latency sampled
  over time; prints the slopes (memory in MiB per minute, latency in ms per minute).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TICK = os.sysconf("SC_CLK_TCK")


def _proc_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a process and its threads."""
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    return (int(parts[11]) + int(parts[12])) / TICK


def _proc_rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _retimed_bag(src: Path, dst: Path, rate_hz: float | None, repeat: int = 1) -> Path:
    """Copy of ``src`` with scan stamps re-timed to ``rate_hz`` (others scaled alike), optionally repeated."""
    from gaitstab_ros.bag import BagReader, BagWriter
    from gaitstab_ros.rostools.cdr import from_cdr, to_cdr

    with BagReader(src) as b:
        msgs = list(b.messages())
        n_scans = sum(1 for m in msgs if m.topic == "/scan")
        span = msgs[-1].timestamp - msgs[0].timestamp
    t0 = msgs[0].timestamp
    scale = 1.0 if rate_hz is None else (span * 1e-9 / n_scans) * rate_hz
    with BagWriter(dst, overwrite=True) as w:
        for k in range(repeat):
            offset = k * (span + 50_000_000)
            for m in msgs:
                t = t0 + int((m.timestamp - t0) / scale) + int(offset / scale)
                msg = from_cdr(m.data, m.msgtype)
                if hasattr(msg, "header"):
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
                w.write(m.topic, m.msgtype, t, to_cdr(msg))
    return dst


def _graph(use_sim_time: bool):
    from gaitstab_ros.launch import load_graph

    return dataclasses.replace(load_graph(ROOT / "config" / "graph.yaml"), use_sim_time=use_sim_time)


def _contract(timeout: float = 3.0):
    from gaitstab_ros.replay.contract import load_contract

    return dataclasses.replace(load_contract(ROOT / "config" / "replay.yaml"), timeout=timeout)


def run_replay(bag: Path, mode: str, rate: float = 1.0, sample_every: float = 0.0):
    """Start the graph, replay, return (stats, per-node cpu seconds, wall, rss samples)."""
    from gaitstab_ros.rostools.replay import Replayer
    from gaitstab_ros.launch import Supervisor

    logs = []
    sup = Supervisor(_graph(use_sim_time=True), env=dict(os.environ), log=logs.append)
    samples = []
    state = {}
    with sup:
        with Replayer(_contract()) as rep:
            stop = threading.Event()

            def sampler(pids):
                t0 = time.monotonic()
                while not stop.wait(sample_every):
                    samples.append({"t": time.monotonic() - t0, **{n: _proc_rss_mib(p) for n, p in pids.items()}})

            def ready():
                state["pids"] = sup.pids()
                state["cpu0"] = {n: _proc_cpu(p) for n, p in state["pids"].items()}
                state["t0"] = time.monotonic()
                if sample_every > 0:
                    threading.Thread(target=sampler, args=(state["pids"],), daemon=True).start()

            stats = rep.run(bag, None, mode=mode, rate=rate, on_ready=ready)
            wall = time.monotonic() - state["t0"]
            stop.set()
            cpu = {n: _proc_cpu(p) - state["cpu0"][n] for n, p in state["pids"].items()}
    return stats, cpu, wall, samples


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("latency", "throughput", "soak"))
    ap.add_argument("--rate-hz", type=float, default=40.0)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from gaitstab_ros.cli.demo_cmd import sample_bag

    work = ROOT / "out" / "bench"
    work.mkdir(parents=True, exist_ok=True)
    base = sample_bag(ROOT / "out")
    result = {"what": args.what, "load_avg_before": os.getloadavg(), "cpus": os.cpu_count()}
    if args.what == "latency":
        bag = _retimed_bag(base, work / f"sample_{int(args.rate_hz)}hz", args.rate_hz)
        stats, cpu, wall, _ = run_replay(bag, "realtime", 1.0)
        lat = stats.latency_summary()
        result.update({"rate_hz": args.rate_hz, "latency_ms": lat, "wall_s": wall,
                       "cpu_share": {n: c / wall for n, c in cpu.items()}, "messages_out": dict(stats.messages_out)})
        print(f"scan -> output latency at {args.rate_hz:.0f} Hz over {wall:.0f} s (realtime):")
        for t, s in lat.items():
            print(f"  {t:<14} n={s['n']:<6} p50 {s['p50_ms']:.2f} ms  p90 {s['p90_ms']:.2f} ms  p99 {s['p99_ms']:.2f} ms  max {s['max_ms']:.2f} ms")
        print("CPU share per node (fraction of one core):")
        for n, c in cpu.items():
            print(f"  {n:<20} {c / wall:.3f}")
    elif args.what == "throughput":
        stats, cpu, wall, _ = run_replay(base, "lockstep")
        result.update({"bag_s": stats.bag_s, "wall_s": wall, "realtime_factor": stats.bag_s / wall,
                       "timeouts": len(stats.timeouts)})
        print(f"lockstep replay: {stats.bag_s:.1f} s of bag in {wall:.1f} s = {stats.bag_s / wall:.2f}x real time "
              f"({len(stats.timeouts)} timeouts)")
    else:
        from gaitstab_ros.sim.dataset import sample_subject
        from gaitstab_ros.sim.session import simulate_session

        bag = work / f"soak_{int(args.minutes)}min"
        if not (bag / "metadata.yaml").is_file():
            print(f"simulating {args.minutes:.0f} min ...", flush=True)
            simulate_session(sample_subject(), args.minutes * 60.0, 7, bag)
        stats, cpu, wall, samples = run_replay(bag, "realtime", args.speed, sample_every=5.0)
        lat = stats.latencies_s.get("/fall_risk", [])
        lat = np.asarray(lat) * 1e3
        minutes = np.linspace(0, wall / 60.0, len(lat)) if len(lat) else np.zeros(0)
        lat_slope = float(np.polyfit(minutes, lat, 1)[0]) if len(lat) > 10 else float("nan")
        rss = {}
        for n in cpu:
            t = np.array([s["t"] / 60.0 for s in samples])
            r = np.array([s[n] for s in samples])
            rss[n] = {"first_mib": float(r[0]), "last_mib": float(r[-1]),
                      "slope_mib_per_min": float(np.polyfit(t[len(t) // 5:], r[len(r) // 5:], 1)[0])} if len(r) > 5 else {}
        result.update({"simulated_min": stats.bag_s / 60.0, "wall_s": wall, "speed": args.speed,
                       "fall_risk_latency_ms": {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)),
                                                "slope_ms_per_min": lat_slope} if len(lat) else {},
                       "rss": rss, "cpu_share": {n: c / wall for n, c in cpu.items()},
                       "messages_out": dict(stats.messages_out)})
        print(f"soak: {stats.bag_s / 60:.1f} simulated min in {wall / 60:.1f} min; fall_risk latency p50 "
              f"{result['fall_risk_latency_ms'].get('p50', float('nan')):.2f} ms, p99 "
              f"{result['fall_risk_latency_ms'].get('p99', float('nan')):.2f} ms, slope {lat_slope:+.3f} ms/min")
        for n, r in rss.items():
            if r:
                print(f"  {n:<20} RSS {r['first_mib']:.0f} -> {r['last_mib']:.0f} MiB, slope {r['slope_mib_per_min']:+.3f} MiB/min")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
