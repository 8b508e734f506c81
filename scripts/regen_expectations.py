#!/usr/bin/env python3
"""Regenerate the regression expectations of the bundled sample walk — deliberately, after a change
whose new outputs you have checked:

    .venv/bin/python scripts/regen_expectations.py      # then review `git diff tests/regression/expected`

Replays the sample walk in lockstep through config/graph.yaml (as tests/regression/test_sample_walk.py
does), stores per-topic outputs (tests/regression/expected/sample_walk.npz) and a readable summary with
metric floors (sample_walk.json: the metrics measured now, minus a small margin).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = ROOT / "tests" / "regression" / "expected"


def main() -> int:
    sys.path.insert(0, str(ROOT))
    from gaitstab_ros.cli.demo_cmd import sample_bag
    from gaitstab_ros.replay import regression
    from gaitstab_ros.lab.stability import replay_report as rr

    bag = sample_bag(ROOT / "out")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "output"
        env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "57"),
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "replay", str(bag), "--out", str(out),
                              "--graph", str(ROOT / "config" / "graph.yaml"), "--mode", "lockstep"],
                             env=env, capture_output=True, text=True)
        if res.returncode != 0:
            print(res.stdout[-3000:], res.stderr[-3000:])
            return 1
        arrays = regression.extract(out)
        summary = rr.summarise(rr.load_outcome(bag, out))
    EXPECTED.mkdir(parents=True, exist_ok=True)
    regression.save(EXPECTED / "sample_walk.npz", arrays)
    ev = summary["episodes"]
    doc = {
        "bag": "the sample walk (gaitstab_ros.sim.dataset.make_sample_bag)",
        "counts": {k.split(":")[0]: int(len(v)) for k, v in arrays.items() if k.endswith(":stamp")},
        "metrics_now": summary,
        "floors": {  # the test fails below these: today's values minus a margin
            "decided_share": round(summary["decided_share"] - 0.05, 3),
            "episode_recall": round((ev["detected"] / ev["episodes"] if ev["episodes"] else 0) - 0.1, 3),
            "unsafe_recall": round(summary["unsafe_recall"] - 0.05, 3),
        },
        "ceilings": {"false_alarms_per_min": round(ev["false_alarms_per_min"] * 1.5 + 0.5, 2)},
    }
    (EXPECTED / "sample_walk.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    print(f"wrote {EXPECTED / 'sample_walk.npz'} and sample_walk.json: {doc['counts']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
