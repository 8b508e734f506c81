"""``gaitstab evaluate graph`` (issue 18): the three cores chained offline give what the lockstep replay of the
launched graph records, per message stamp.

Tolerances (measured on the sample walk, 17 Dec: legs and CoM bit-identical, probabilities within 2.8e-8): leg
and CoM positions 1e-9 m, probabilities 1e-6 (the node's numpy float32 LSTM); gait phase and status, CoM status,
fall-risk state and reasons identical; NaN where the other is NaN. Heartbeats: the offline chain emulates the
node's heartbeat timer on the replay clock; the lockstep's heartbeats are its fall_risk messages beyond one per
scan (the replay's ``unexpected_outputs``), and the two counts must agree (0 on the sample walk, which has no gap).
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.replay import regression

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(600)]
ROOT = Path(__file__).resolve().parents[2]
POSITION_TOL = 1e-9  # [m]
PROBABILITY_TOL = 1e-6


@pytest.fixture(scope="module")
def both(tmp_path_factory, ros_env_module):
    from gaitstab_ros.sim.dataset import make_sample_bag

    tmp = tmp_path_factory.mktemp("evaluate_graph")
    bag = tmp / "bags" / "sample_walk"
    make_sample_bag(bag)
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "replay", str(bag), "--out", str(tmp / "lockstep"),
                          "--graph", str(ROOT / "config" / "graph.yaml"), "--mode", "lockstep",
                          "--summary-json", str(tmp / "summary.json")],
                         env=ros_env_module, capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "evaluate", "graph", "--bags", str(tmp / "bags"),
                          "--out", str(tmp / "offline"), "--json", str(tmp / "offline.json")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    assert "x real time" in res.stdout
    from gaitstab_ros.lab import graph

    return (regression.extract(tmp / "lockstep"), graph.load(tmp / "offline" / "sample_walk.npz"),
            json.loads((tmp / "summary.json").read_text()), json.loads((tmp / "offline.json").read_text()))


def _close(a, b, tol):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(a)
    assert np.all(np.abs(a[ok] - b[ok]) <= tol), float(np.max(np.abs(a[ok] - b[ok])))


def test_heartbeats_agree_and_are_excluded(both):
    lock, off, summary, doc = both
    lock_hb = int(summary["unexpected_outputs"].get("/fall_risk", 0))
    assert int(off["fall_risk:heartbeat"].sum()) == lock_hb == doc["bags"][0]["heartbeats"]
    assert len(lock["/fall_risk:stamp"]) == len(off["fall_risk:stamp"])


def test_gait_state_equal(both):
    lock, off, _, _ = both
    assert np.array_equal(lock["/gait_state:stamp"], off["gait_state:stamp"])
    for side in ("left", "right"):
        _close(lock[f"/gait_state:{side}_x"], off[f"gait_state:{side}"][:, 0], POSITION_TOL)
        _close(lock[f"/gait_state:{side}_y"], off[f"gait_state:{side}"][:, 1], POSITION_TOL)
    assert np.array_equal(lock["/gait_state:phase"], off["gait_state:phase"])
    assert np.array_equal(lock["/gait_state:status"], off["gait_state:status"])


def test_com_state_equal(both):
    lock, off, _, _ = both
    assert np.array_equal(lock["/com_state:stamp"], off["com_state:stamp"])
    _close(lock["/com_state:x"], off["com_state:xy"][:, 0], POSITION_TOL)
    _close(lock["/com_state:y"], off["com_state:xy"][:, 1], POSITION_TOL)
    assert np.array_equal(lock["/com_state:status"], off["com_state:status"])
    assert np.array_equal(lock["/com_state:measured"].astype(bool), off["com_state:measured"])


def test_fall_risk_equal(both):
    lock, off, _, _ = both
    keep = ~off["fall_risk:heartbeat"]  # the frames' decisions (no heartbeat on the sample walk: all of them)
    assert np.array_equal(lock["/fall_risk:stamp"], off["fall_risk:stamp"][keep])
    assert np.array_equal(lock["/fall_risk:state"], off["fall_risk:state"][keep])
    assert np.array_equal(lock["/fall_risk:reasons"], off["fall_risk:reasons"][keep])
    _close(lock["/fall_risk:probability"], off["fall_risk:probability"][keep], PROBABILITY_TOL)
    assert set(np.unique(off["fall_risk:state"])) >= {0, 1, 2}  # SAFE, FALL_RISK and UNKNOWN all compared
