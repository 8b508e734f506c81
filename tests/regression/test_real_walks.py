"""Regression (issue 14): real healthy walking — the shared motion-capture trials, turned into sensor bags by
``gaitstab simulate --from-mocap`` — replayed in lockstep through the whole launched graph gives no FALL_RISK
at all, and UNKNOWN only while the window warms up at the start."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.lab.stability import replay_report as rr
from gaitstab_ros.stability.alarm import FALL_RISK, REASON_COM_STALE, REASON_WARMING_UP, UNKNOWN
from gaitstab_ros.stability.config import PARAMS

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(900)]
ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT.parent / "shared" / "data" / "real"
TRIALS = [("opensim/rajagopal_motion_capture_walk.trc", None), ("kineticstoolkit_walk.c3d.zip", None),
          ("opensim/normal.mot", 1.70)]
WARMUP = next(p.default for p in PARAMS if p.name == "warmup_frames")


@pytest.mark.parametrize("name,height", TRIALS, ids=[Path(n).name for n, _ in TRIALS])
def test_real_healthy_walk_through_the_graph(tmp_path, ros_env_module, name, height):
    src = REAL / name
    if not src.is_file():
        pytest.skip(f"needs the shared real recording {src}")
    cmd = [sys.executable, "-m", "gaitstab_ros.cli", "simulate", "--from-mocap", str(src), "--out",
           str(tmp_path / "bags"), "--quiet"] + (["--height", str(height)] if height else [])
    res = subprocess.run(cmd, env=ros_env_module, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    bags = sorted(p.parent for p in (tmp_path / "bags").rglob("metadata.yaml"))
    assert len(bags) == 1
    out = tmp_path / "output"
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "replay", str(bags[0]), "--out", str(out),
                          "--graph", str(ROOT / "config" / "graph.yaml"), "--mode", "lockstep",
                          "--summary-json", str(tmp_path / "summary.json")],
                         env=ros_env_module, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    assert json.loads((tmp_path / "summary.json").read_text())["timeouts"] == 0
    o = rr.load_outcome(bags[0], out)
    assert np.all(o.state >= 0), "a frame got no fall_risk"
    assert not np.any(o.state == FALL_RISK), f"FALL_RISK at t = {o.t[o.state == FALL_RISK][:10]} s of healthy walking"
    # UNKNOWN only at start-up: the first scans before the camera's first detection (no CoM yet: COM_STALE),
    # then the window's warm-up (WARMING_UP)
    unknown = np.flatnonzero(o.state == UNKNOWN)
    assert np.all(unknown == np.arange(len(unknown))), f"UNKNOWN after start-up at t = {o.t[unknown][-5:]} s"
    r = o.reasons[unknown]
    first_warm = int(np.argmax(r == REASON_WARMING_UP))
    assert np.all(r[:first_warm] == REASON_COM_STALE) and np.all(r[first_warm:] == REASON_WARMING_UP), r
    assert first_warm <= 5 and len(r) - first_warm == WARMUP - 1, (first_warm, len(r))
