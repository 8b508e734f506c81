#!/usr/bin/env python3
"""End-to-end benchmarks of the launched graph over DDS (results: docs/performance.md).

    .venv/bin/python scripts/bench_graph.py latency  [--rate-hz 40] [--seconds 60]
    .venv/bin/python scripts/bench_graph.py throughput
    taskset -c 0 .venv/bin/python scripts/bench_graph.py compose [--repeat 1] [--profile]
    .venv/bin/python scripts/bench_graph.py soak     [--minutes 10] [--speed 2]

* latency: the sample walk replayed in real time with its scans re-timed to ``--rate-hz``; latency is from
  publishing a scan to receiving the fall_risk with its stamp (the replay tool's matching); CPU share per
  node from /proc over the run.
* throughput: lockstep replay of the sample walk as fast as the graph goes, as a multiple of real time.
* compose: the same lockstep replay, one process per node and composed (``--compose``: every node in one process
  on one executor) side by side in one run (alternating, ``--repeat`` times), with the CPU seconds of each graph
  process and of the replay, and the three cores alone without ROS (``gaitstab evaluate graph``) on the same bag;
  ``--profile`` adds a composed run with the container's callbacks, publishes and spin timed on its main thread's
  CPU clock and says where its CPU goes (callbacks, publishing, the executor, the DDS threads). Under
  ``taskset -c 0`` the replay and the graph share one core (children inherit the affinity).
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
SETTLE_S = 0.1  # compose: lockstep has waited for every output; the quiet wait after the last one is not the graph's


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


@dataclasses.dataclass
class Run:
    stats: object  # ReplayStats
    cpu: dict[str, float]  # graph process (node, or the container) -> CPU seconds over the replay
    wall: float  # [s] from the first input to the last output
    samples: list[dict]  # RSS samples
    replay_cpu: float  # CPU seconds of this process (the replay) over the replay


def run_replay(bag: Path, mode: str, rate: float = 1.0, sample_every: float = 0.0, compose: bool = False,
               python: str | None = None, settle: float = 1.0) -> Run:
    """Start the graph (``compose``: in one process; ``python``: the interpreter that runs its processes), replay
    (``settle``: the quiet time the replay waits for after the last input, part of ``wall``)."""
    from gaitstab_ros.rostools.replay import Replayer
    from gaitstab_ros.launch import Supervisor

    logs = []
    sup = Supervisor(_graph(use_sim_time=True), env=dict(os.environ), log=logs.append, compose=compose,
                     python=python)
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
                state["self0"] = _proc_cpu(os.getpid())
                state["t0"] = time.monotonic()
                if sample_every > 0:
                    threading.Thread(target=sampler, args=(state["pids"],), daemon=True).start()

            stats = rep.run(bag, None, mode=mode, rate=rate, on_ready=ready, settle=settle)
            wall = time.monotonic() - state["t0"]
            stop.set()
            cpu = {n: _proc_cpu(p) - state["cpu0"][n] for n, p in state["pids"].items()}
            replay_cpu = _proc_cpu(os.getpid()) - state["self0"]
    return Run(stats, cpu, wall, samples, replay_cpu)


def _run_line(label: str, run: Run, scans: int) -> str:
    cpu = ", ".join(f"{n} {c:.1f}" for n, c in run.cpu.items())
    graph = sum(run.cpu.values())
    return (f"  {label:<14} {run.stats.bag_s:.1f} s of bag in {run.wall:.1f} s = "
            f"{run.stats.bag_s / run.wall:5.2f}x real time; CPU s: graph {graph:.1f} ({cpu}), "
            f"replay {run.replay_cpu:.1f}; "
            f"{1e3 * graph / scans:.2f} ms of graph CPU per scan; {len(run.stats.timeouts)} timeouts")


def _run_dict(run: Run) -> dict:
    return {"bag_s": run.stats.bag_s, "wall_s": run.wall, "realtime_factor": run.stats.bag_s / run.wall,
            "cpu_s": run.cpu, "replay_cpu_s": run.replay_cpu, "timeouts": len(run.stats.timeouts),
            "messages_out": dict(run.stats.messages_out)}


def cores_alone(bag: Path) -> dict:
    """The three cores chained without ROS on ``bag`` (``gaitstab evaluate graph``), in this process: the floor of
    what any graph of them costs per scan."""
    from gaitstab_ros.lab import graph

    cfg = graph.GraphConfig.from_files()
    cpu0 = time.process_time()
    run = graph.run_bag(bag, cfg)
    return {"bag_s": run.bag_s, "wall_s": run.wall_s, "cpu_s": time.process_time() - cpu0}


_TIMED = """#!{python}
# The graph's interpreter for `bench_graph.py compose --profile`: runs `python child.py ...` as it would, with the
# main thread's CPU time (time.thread_time) summed around each subscription and timer callback, each publish() and
# Executor.spin; written as JSON to {out!r} at exit. A few clock reads per callback: the run's speed barely changes.
import atexit, functools, json, os, runpy, sys, time
sys.argv = sys.argv[1:]
sys.path[0] = os.path.dirname(os.path.abspath(sys.argv[0]))
import rclpy.executors, rclpy.node, rclpy.publisher
clock, acc = time.thread_time, {{}}

def add(key, dt):
    a = acc.setdefault(key, [0, 0.0])
    a[0] += 1
    a[1] += dt

def timed(key, fn):
    @functools.wraps(fn)  # rclpy reads the callback's signature (through __wrapped__)
    def call(*args, **kwargs):
        t0 = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            add(key, clock() - t0)
    return call

def patch(cls, name, key):
    orig = getattr(cls, name)
    setattr(cls, name, lambda self, *a, **k: timed(key(self, *a), orig)(self, *a, **k))

create_subscription, create_timer = rclpy.node.Node.create_subscription, rclpy.node.Node.create_timer
rclpy.node.Node.create_subscription = lambda self, t, topic, cb, *a, **k: create_subscription(
    self, t, topic, timed(f"callback {{self.get_name()}} {{topic}}", cb), *a, **k)
rclpy.node.Node.create_timer = lambda self, period, cb, *a, **k: create_timer(
    self, period, timed(f"timer {{self.get_name()}} {{getattr(cb, '__name__', '?')}}", cb), *a, **k)
patch(rclpy.publisher.Publisher, "publish", lambda self, *a: f"publish {{self.topic_name}}")
patch(rclpy.executors.Executor, "spin", lambda self, *a: "spin")
atexit.register(lambda: open({out!r}, "w").write(json.dumps(acc)))
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def _timed_python(work: Path, out: Path) -> str:
    """An interpreter for the graph's processes (the supervisor runs ``PYTHON child.py ...``) that times their
    callbacks (``_TIMED``) and writes the sums to ``out`` at exit; the same process (pid) as without."""
    wrapper = work / "python_timed"
    wrapper.write_text(_TIMED.format(python=sys.executable, out=str(out)))
    wrapper.chmod(0o755)
    return str(wrapper)


def container_times(path: Path, container_cpu: float) -> dict:
    """Where the container's CPU went, from the sums ``_TIMED`` wrote: the main thread in the nodes' callbacks (of
    which publish), in the executor (``spin`` minus the callbacks: waiting, wait sets, taking and deserialising
    messages, tasks), and the other threads (the process's CPU over the replay minus the main thread's in spin:
    DDS receive and event threads; start-up and discovery are before the replay)."""
    acc = json.loads(path.read_text())
    callbacks = {k.split(" ", 1)[1]: v[1] for k, v in acc.items() if k.startswith(("callback ", "timer "))}
    publish = {k.split(" ", 1)[1]: v[1] for k, v in acc.items() if k.startswith("publish ")}
    spin = acc.get("spin", [0, 0.0])[1]
    in_callbacks = sum(callbacks.values())
    return {"spin_s": spin, "callbacks_s": in_callbacks, "publish_s": sum(publish.values()),
            "executor_s": spin - in_callbacks, "other_threads_s": container_cpu - spin,
            "callbacks": dict(sorted(callbacks.items(), key=lambda kv: -kv[1])),
            "publish": dict(sorted(publish.items(), key=lambda kv: -kv[1])),
            "calls": {k: v[0] for k, v in acc.items()}}


def _print_times(p: dict, scans: int, container_cpu: float) -> None:
    print(f"  where the container's CPU goes ({container_cpu:.1f} s over the replay; per scan):")
    for label, key in (("main thread: node callbacks", "callbacks_s"), ("  of which publish()", "publish_s"),
                       ("main thread: executor", "executor_s"), ("other threads (DDS)", "other_threads_s")):
        print(f"    {label:<30} {p[key]:6.1f} s  {1e3 * p[key] / scans:6.2f} ms  "
              f"({100 * p[key] / container_cpu:.0f} %)")
    print("    callbacks: " + ", ".join(f"{k} {1e3 * v / scans:.2f} ms" for k, v in p["callbacks"].items() if v * 1e3
                                        / scans >= 0.01))
    print("    publish: " + ", ".join(f"{k} {1e3 * v / scans:.2f} ms" for k, v in p["publish"].items() if v * 1e3
                                      / scans >= 0.01))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("latency", "throughput", "soak", "compose"))
    ap.add_argument("--rate-hz", type=float, default=40.0)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=1, help="compose: runs of each mode, alternating")
    ap.add_argument("--bag", type=Path, default=None, help="compose: the bag (default: the sample walk)")
    ap.add_argument("--profile", action="store_true", help="compose: one more composed run, its callbacks timed")
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from gaitstab_ros.cli.demo_cmd import sample_bag

    work = ROOT / "out" / "bench"
    work.mkdir(parents=True, exist_ok=True)
    base = sample_bag(ROOT / "out")
    result = {"what": args.what, "load_avg_before": os.getloadavg(), "cpus": os.cpu_count(),
              "affinity": sorted(os.sched_getaffinity(0))}
    if args.what == "latency":
        bag = _retimed_bag(base, work / f"sample_{int(args.rate_hz)}hz", args.rate_hz)
        run = run_replay(bag, "realtime", 1.0)
        stats, cpu, wall = run.stats, run.cpu, run.wall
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
        run = run_replay(base, "lockstep")
        stats, wall = run.stats, run.wall
        result.update({"bag_s": stats.bag_s, "wall_s": wall, "realtime_factor": stats.bag_s / wall,
                       "timeouts": len(stats.timeouts)})
        print(f"lockstep replay: {stats.bag_s:.1f} s of bag in {wall:.1f} s = {stats.bag_s / wall:.2f}x real time "
              f"({len(stats.timeouts)} timeouts)")
    elif args.what == "compose":
        base = args.bag or base
        print(f"lockstep replay of {base}, CPUs {sorted(os.sched_getaffinity(0))} of {os.cpu_count()}, load "
              f"{os.getloadavg()[0]:.2f}", flush=True)
        runs: dict[str, list[Run]] = {"multi-process": [], "composed": []}
        for _ in range(args.repeat):
            for label in runs:
                runs[label].append(run_replay(base, "lockstep", compose=label == "composed", settle=SETTLE_S))
                print(_run_line(label, runs[label][-1], runs[label][-1].stats.messages_in["/scan"]), flush=True)
        scans = runs["composed"][0].stats.messages_in["/scan"]
        result.update({"scans": scans, "runs": {k: [_run_dict(r) for r in v] for k, v in runs.items()}})
        result["cores"] = cores = cores_alone(base)
        print(f"  {'cores alone':<14} {cores['bag_s']:.1f} s of bag in {cores['wall_s']:.1f} s = "
              f"{cores['bag_s'] / cores['wall_s']:5.2f}x real time; CPU {cores['cpu_s']:.1f} s = "
              f"{1e3 * cores['cpu_s'] / scans:.2f} ms per scan (gaitstab evaluate graph: the three cores, no ROS)")
        for label, rs in runs.items():
            best = max(r.stats.bag_s / r.wall for r in rs)
            print(f"{label}: {best:.2f}x real time (best of {len(rs)})")
        if args.profile:
            times = work / "container_times.json"
            times.unlink(missing_ok=True)
            run = run_replay(base, "lockstep", compose=True, python=_timed_python(work, times), settle=SETTLE_S)
            print(_run_line("composed+timed", run, scans))
            cpu = sum(run.cpu.values())
            result["profile"] = {"run": _run_dict(run), **container_times(times, cpu)}
            _print_times(result["profile"], scans, cpu)
        result["load_avg_after"] = os.getloadavg()
    else:
        from gaitstab_ros.sim.dataset import sample_subject
        from gaitstab_ros.sim.session import simulate_session

        bag = work / f"soak_{int(args.minutes)}min"
        if not (bag / "metadata.yaml").is_file():
            print(f"simulating {args.minutes:.0f} min ...", flush=True)
            simulate_session(sample_subject(), args.minutes * 60.0, 7, bag)
        run = run_replay(bag, "realtime", args.speed, sample_every=5.0)
        stats, cpu, wall, samples = run.stats, run.cpu, run.wall, run.samples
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
