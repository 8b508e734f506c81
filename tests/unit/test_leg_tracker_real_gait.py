"""The shipped leg tracker on real gait: real motion capture (the shared trials) rendered through the
simulator's LRF model (`gaitstab simulate --from-mocap`). Evaluation data only: nothing was tuned on them
(docs/results.md, leg tracker, issue 13). The floors sit a few points below the measured values (Rajagopal
89.3 %, normal.mot 88.8 %, baseline 77.4 / 80.4 %) so that a regression on real kinematics fails here."""

from dataclasses import replace
from pathlib import Path

import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.lab.legs.evaluate import evaluate_bags
from gaitstab_ros.paths import config_dir
from gaitstab_ros.sim.mocap_walk import simulate_mocap
from gaitstab_ros.sim.session import SensorSetup

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"


@pytest.mark.parametrize("name,height", [("opensim/rajagopal_motion_capture_walk.trc", None),
                                         ("opensim/normal.mot", 1.70)])
def test_tracker_phase_on_real_kinematics_beats_the_baseline(tmp_path, name, height):
    path = REAL / name
    if not path.exists():
        pytest.skip(f"needs {path}")
    simulate_mocap(path, tmp_path, height=height, setup=replace(SensorSetup(), camera_enabled=False))
    res = evaluate_bags(tmp_path, LegTrackerConfig.from_file(config_dir() / "leg_tracker.yaml"))
    tr, bl = res["tracker"], res["baseline"]
    assert tr["phase_accuracy_tracked"] >= 0.85, tr["phase_accuracy_tracked"]
    assert tr["phase_accuracy_tracked"] > bl["phase_accuracy_tracked"] + 0.05
    assert tr["rmse_m"] < 0.03 and tr["swap_fraction"] == 0.0
