"""The realism table as a test: at matched speed every statistic of the simulated healthy walker stays within
its bound (gaitstab_ros/sim/realism.py) of each shared real trial's."""

from pathlib import Path

import pytest

from gaitstab_ros.sim import gaitstats, mocap
from gaitstab_ros.sim.realism import BOUNDS, STATS, simulated_statistics, within

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"


@pytest.fixture(scope="module")
def pairs():
    if not SHARED.exists():
        pytest.skip("needs ../shared/data/real")
    out = {}
    for name, tr in mocap.shared_healthy_trials(SHARED).items():
        real = gaitstats.gait_statistics(tr)
        out[name] = (real, simulated_statistics(real["speed"], real["cadence"], tr.height or 1.65))
    return out


@pytest.mark.parametrize("stat", STATS)
def test_simulated_statistic_is_within_its_bound_of_every_real_trial(pairs, stat):
    for name, (real, sim) in pairs.items():
        assert within(stat, sim[stat], real[stat]), f"{name}: sim {sim[stat]:.3f}, real {real[stat]:.3f}, {BOUNDS[stat]}"


@pytest.mark.parametrize("stat,sim,real,ok", [
    ("speed", 1.09, 1.0, True), ("speed", 1.11, 1.0, False), ("margin_ds_min", 0.01, 0.03, True),
    ("margin_ds_min", 0.0, 0.03, False), ("com_sway_lateral", 0.07, 0.035, True),
    ("com_sway_lateral", 0.075, 0.035, False), ("speed", float("nan"), 1.0, False)])
def test_bounds_are_checked_as_documented(stat, sim, real, ok):
    assert within(stat, sim, real) is ok
