#!/usr/bin/env python3
"""Benchmark of the stability predictor's per-frame inference, on the code path the node uses.

Runs ``gaitstab_ros.stability.inference`` (WindowedPredictor: the node's default, the ring of windows in
numpy; TorchWindowedPredictor: the direct torch reference; StreamingPredictor; one thread each) over real
feature sequences (the sample walk through the leg tracker and CoM cores), reports latency median / p99 per
frame, and how far each path's outputs are from the torch reference.

    taskset -c 0 .venv/bin/python scripts/bench_stability.py [--model models/stability_fc_lstm.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None)
    ap.add_argument("--frames", type=int, default=1500, help="frames to time per mode")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    import torch

    from gaitstab_ros.cli.demo_cmd import sample_bag
    from gaitstab_ros.com import config as com_config
    from gaitstab_ros.legs.config import LegTrackerConfig
    from gaitstab_ros.paths import config_dir, models_dir
    from gaitstab_ros.stability.artifact import load_bundle
    from gaitstab_ros.lab.stability.dataset import build_session
    from gaitstab_ros.stability.inference import StreamingPredictor, TorchWindowedPredictor, WindowedPredictor
    from gaitstab_ros.lab.stability.session_data import valid_runs

    bundle = load_bundle(args.model or models_dir() / "stability_fc_lstm.json")
    bag = sample_bag(Path("out"))
    s = build_session(bag, LegTrackerConfig.from_file(config_dir() / "leg_tracker.yaml"),
                      com_config.load(config_dir() / "com_estimator.yaml"))
    runs = [(a, b) for a, b in valid_runs(s.valid, bundle.window)]
    torch.set_num_threads(1)
    out = {"cpu_affinity": sorted(os.sched_getaffinity(0)), "load_avg": os.getloadavg(), "window": bundle.window,
           "model": bundle.config.to_dict()}
    probs = {}
    for name, cls in (("windowed", WindowedPredictor), ("windowed_torch", TorchWindowedPredictor),
                      ("streaming", StreamingPredictor)):
        pred = cls(bundle, threads=1)
        lat, p = [], []
        for a, b in runs:  # each valid run starts from an empty window, as in the node
            pred.reset()
            for row in s.features[a:b]:
                t0 = time.perf_counter()
                p.append(pred.step(row))
                lat.append(time.perf_counter() - t0)
        lat = np.asarray(lat[50:]) * 1e3  # skip start-up
        probs[name] = np.asarray(p)
        out[name] = {"frames": int(len(p)), "median_ms": float(np.median(lat)), "p99_ms": float(np.percentile(lat, 99)),
                     "max_ms": float(lat.max())}
        print(f"{name:>9}: {len(p)} frames, median {np.median(lat):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms")
    ref = probs["windowed_torch"]
    for name in ("windowed", "streaming"):
        d = np.abs(probs[name] - ref)
        agree = np.mean((probs[name] >= 0.5) == (ref >= 0.5))
        out[f"{name}_vs_windowed_torch"] = {"max_abs_diff": float(d.max()), "p99_abs_diff": float(np.percentile(d, 99)),
                                            "mean_abs_diff": float(d.mean()), "decision_agreement": float(agree)}
        print(f"{name} vs windowed_torch: |dp| mean {d.mean():.2e}, p99 {np.percentile(d, 99):.2e}, max {d.max():.2e}; "
              f"decisions agree on {agree * 100:.2f} % of {len(d)} frames")
    print(f"(cpu affinity {out['cpu_affinity']}, load average {out['load_avg'][0]:.2f})")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
