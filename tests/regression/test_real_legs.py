"""Regression (issue 15): the leg tracker on the shared real recording of people walking past a stationary laser
(``leg_tracker_demo_stationary.bag``, no labels; skipped without ``../shared``): with the room config no track
is held by furniture, and tracks follow people (``scripts/leg_identity_real.py`` prints the same figures)."""

from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.lab.legs.realscans import identity_run

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT.parent / "shared" / "data" / "real" / "leg_tracker_demo_stationary.bag"


@pytest.fixture(scope="module")
def result():
    if not BAG.is_file():
        pytest.skip(f"needs the shared real recording {BAG}")
    return identity_run(BAG, LegTrackerConfig.from_file(ROOT / "config" / "leg_tracker_room.yaml"))


def test_no_track_is_held_by_furniture(result):
    # before issue 15 the tracker sat 96 scans on a table's legs (4.3, 0.7) m that stand there all 126 s
    assert result["scans_on_furniture"] == 0
    assert result["restarts"].get("on furniture", 0) >= 1  # it was drawn there, and let go


def test_tracks_follow_the_walking_people(result):
    stamps, track, centre, _ = result["_arrays"]
    assert result["tracked"] >= 0.95 * result["scans"]  # people are in view all the time
    # tracks that last: at least 15 of 3 s or more (measured: 19; before issue 15: 17, of 44 tracks in all,
    # against 29 now), and none leaves the room
    lengths = np.bincount(track[track >= 0])[1:]
    assert np.sum(lengths >= 30) >= 15
    inside = np.isfinite(centre).all(axis=1)
    assert np.all(np.abs(centre[inside]) < 6.0)
    # hops of the person (midway between its legs) by more than 0.5 m in one scan: rare (a coasting leg
    # reseeded far from its prediction), never more than 1 % of the tracked scans
    assert result["jumps"] <= 0.01 * result["tracked"]
