"""Camera gaps of simulated sessions: only real causes (falls, detector drop-outs and misses) remain."""

import dataclasses

import numpy as np
import pytest

from gaitstab_ros.sim.camera_gaps import CAUSES, session_camera_gaps
from gaitstab_ros.sim.profiles import make_subject
from gaitstab_ros.types import StabilityLabel


@pytest.mark.parametrize("name,height", [("healthy", 1.45), ("healthy", 1.85), ("forward_lean", 1.6),
                                         ("stumbling", 1.64)])
def test_the_torso_stays_in_view_and_range_while_walking(name, height):
    g = session_camera_gaps(make_subject("c", name, height, 70.0), 40.0, seed=4)
    geometric = np.isin(g.cause, [CAUSES.index("too_close"), CAUSES.index("out_of_view")])
    assert not geometric.any(), f"{geometric.sum()} frames lost to the camera's geometry"
    safe = g.label == StabilityLabel.SAFE
    assert np.mean(g.cause[safe] >= 0) < 0.10


def test_a_perfect_detector_has_no_gaps_outside_falls():
    subj = make_subject("c", "stumbling", 1.64, 70.0)
    subj = dataclasses.replace(subj, detection=dataclasses.replace(subj.detection, dropout=0.0, miss=0.0))
    g = session_camera_gaps(subj, 60.0, seed=3)
    assert set(np.unique(g.cause)) <= {-1, CAUSES.index("fall")}
