"""Regression: the bundled sample walk, replayed in lockstep through the launched graph, must give the
outputs kept in tests/regression/expected (regenerate deliberately: scripts/regen_expectations.py)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gaitstab_ros.replay import regression
from gaitstab_ros.lab.stability import replay_report as rr

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(600)]
ROOT = Path(__file__).resolve().parents[2]
EXPECTED = ROOT / "tests" / "regression" / "expected"


@pytest.fixture(scope="module")
def replayed(tmp_path_factory, ros_env_module):
    from gaitstab_ros.sim.dataset import make_sample_bag

    tmp = tmp_path_factory.mktemp("regression")
    bag = tmp / "sample_walk"
    make_sample_bag(bag)
    out = tmp / "output"
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "replay", str(bag), "--out", str(out),
                          "--graph", str(ROOT / "config" / "graph.yaml"), "--mode", "lockstep",
                          "--summary-json", str(tmp / "summary.json")],
                         env=ros_env_module, capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    return bag, out, json.loads((tmp / "summary.json").read_text())


def test_counts_stamps_and_values_match_expectations(replayed):
    bag, out, summary = replayed
    expected = regression.load(EXPECTED / "sample_walk.npz")
    problems = regression.compare(expected, regression.extract(out))
    assert not problems, "outputs changed (if intended: scripts/regen_expectations.py):\n" + "\n".join(problems)
    assert summary["timeouts"] == 0 and summary["first_message_retries"] <= 3


def test_one_output_of_each_kind_per_scan(replayed):
    bag, out, summary = replayed
    n = summary["messages_in"]["/scan"]
    assert summary["messages_out"] == {"/gait_state": n, "/com_state": n, "/fall_risk": n}


def test_metric_floors(replayed):
    bag, out, _ = replayed
    doc = json.loads((EXPECTED / "sample_walk.json").read_text())
    s = rr.summarise(rr.load_outcome(bag, out))
    ev = s["episodes"]
    assert s["decided_share"] >= doc["floors"]["decided_share"]
    assert ev["detected"] / max(ev["episodes"], 1) >= doc["floors"]["episode_recall"]
    assert s["unsafe_recall"] >= doc["floors"]["unsafe_recall"]
    assert ev["false_alarms_per_min"] <= doc["ceilings"]["false_alarms_per_min"]


def test_the_alarm_catches_the_episodes(replayed):
    """Issue 14's target, not a regenerated number: at least 80 % of the Fall Risk episodes alarmed."""
    bag, out, _ = replayed
    e = rr.summarise(rr.load_outcome(bag, out))["events"]
    assert e["episodes"] >= 3
    assert e["episodes_alarmed"] >= 0.8 * e["episodes"], e
