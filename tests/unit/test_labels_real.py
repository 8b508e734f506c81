"""Labels on real healthy walking: the thresholds derived from the shared real trials flag none of their frames."""

from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.sim import gaitstats, mocap
from gaitstab_ros.sim.gait_walker import simulate_walk
from gaitstab_ros.sim.profiles import HEALTHY, make_subject
from gaitstab_ros.sim.walk_trial import walk_to_trial
from gaitstab_ros.gait.margins import REAL_HEALTHY_THRESHOLDS, label_frames
from gaitstab_ros.types import StabilityLabel

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"
HEADROOM = 0.05  # [m] below the worst real healthy frame in each phase


def _trials():
    if not SHARED.exists():
        pytest.skip("needs ../shared/data/real")
    return mocap.shared_healthy_trials(SHARED)


@pytest.mark.parametrize("name", ["kineticstoolkit", "rajagopal"])
def test_real_healthy_walking_has_no_fall_risk_frames(name):
    trial = _trials()[name]
    ms = gaitstats.margin_series(trial)
    ok = ms["valid"]
    assert ok.sum() > 50
    phase, margin = ms["phase"][ok], ms["margin"][ok]
    labels = label_frames(margin, phase, REAL_HEALTHY_THRESHOLDS)
    assert np.all(labels == StabilityLabel.SAFE)
    ds = np.isin(phase, [0, 2])
    assert margin[ds].min() - REAL_HEALTHY_THRESHOLDS.double_support >= HEADROOM
    assert margin[~ds].min() - REAL_HEALTHY_THRESHOLDS.single_support >= HEADROOM


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_simulated_healthy_walker_stays_inside_the_real_thresholds(seed):
    tr = simulate_walk(make_subject("h", HEALTHY, 1.5 + 0.12 * seed, 70), 40.0, np.random.default_rng(seed))
    trial, com = walk_to_trial(tr)
    ms = gaitstats.margin_series(trial, com)
    ok = ms["valid"]
    labels = label_frames(ms["margin"][ok], ms["phase"][ok], REAL_HEALTHY_THRESHOLDS)
    assert np.all(labels == StabilityLabel.SAFE)


@pytest.mark.parametrize("height", [1.55, 1.70, 1.85])
def test_normal_mot_through_the_leg_model_has_no_fall_risk_frames(height):
    """OpenSim's real unimpaired cycle (normal.mot) driving the walker's chain (`--from-mocap`), at three body
    heights: every frame Safe, with the same headroom as the marker trials."""
    from gaitstab_ros.sim.mocap_walk import load_walk

    path = SHARED / "opensim" / "normal.mot"
    if not path.exists():
        pytest.skip(f"needs {path}")
    walk, _ = load_walk(path, height)
    trial, com = walk_to_trial(walk, t0=1.0)
    ms = gaitstats.margin_series(trial, com)
    ok = ms["valid"]
    assert ok.sum() > 200
    phase, margin = ms["phase"][ok], ms["margin"][ok]
    assert np.all(label_frames(margin, phase, REAL_HEALTHY_THRESHOLDS) == StabilityLabel.SAFE)
    ds = np.isin(phase, [0, 2])
    assert margin[ds].min() - REAL_HEALTHY_THRESHOLDS.double_support >= HEADROOM
    assert margin[~ds].min() - REAL_HEALTHY_THRESHOLDS.single_support >= HEADROOM
