"""Keeping the leg tracker on its user: furniture memory, wide pairs, the busy simulated scene."""

from dataclasses import replace

import numpy as np
import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.lab.legs.metrics import EstimateArrays, Truth, captured, score
from gaitstab_ros.legs.static_map import StaticMap
from gaitstab_ros.lab.legs.synthetic import raycast_circles
from gaitstab_ros.legs.tracker import LegTracker, pick_leg_pair

CFG = LegTrackerConfig.default()
LASER = {"laser_xy": (CFG.laser_x, CFG.laser_y), "laser_yaw": CFG.laser_yaw}
ROOM = LegTrackerConfig.from_file("config/leg_tracker_room.yaml")
ROOM_LASER = {"laser_xy": (0.0, 0.0), "laser_yaw": 0.0, "fov": np.radians(180.0), "n_beams": 512}


# -- the furniture memory ----------------------------------------------------------------------------------
def test_static_map_marks_what_stands_still_and_forgets_it():
    m = StaticMap(static_after=2.0, cell=0.1, forget_after=0.5)
    table, walker = np.array([[1.0, 0.5]]), np.array([[0.0, 0.0]])
    for k in range(31):  # 3 s at 10 Hz: the table stands, the walker moves 0.12 m per scan
        t = 0.1 * k
        m.update(np.vstack([table, walker + [0.12 * k, 0.0]]), t)
    assert m.is_static(table, 3.0).tolist() == [True]
    assert m.is_static(table + [0.05, 0.05], 3.0).tolist() == [True]  # the next cell counts too
    assert m.is_static(walker + [0.12 * 30, 0.0], 3.0).tolist() == [False]
    assert m.held_since(table, 3.0)[0] == pytest.approx(0.0)
    m.update(np.zeros((0, 2)), 3.7)  # the table is gone for longer than forget_after
    assert m.is_static(table, 3.7).tolist() == [False]
    m.update(table, 3.8)  # back: a new occupancy, not static yet
    assert m.is_static(table, 3.8).tolist() == [False] and m.held_since(table, 3.8)[0] == pytest.approx(3.8)
    off = StaticMap(0.0)
    off.update(table, 0.0)
    assert not off.enabled and off.is_static(table, 100.0).tolist() == [False]


def _room_scan(legs: np.ndarray, t: float):
    return raycast_circles(np.asarray(legs, float), 0.06, stamp=t, **ROOM_LASER)


def _table_becomes_furniture(table: np.ndarray) -> tuple[LegTracker, float]:
    """A tracker that has followed person A standing near the laser for 6 s while a table stood in the room
    (so the table is furniture now); then A leaves and the track is lost. Returns the tracker and the time."""
    tr = LegTracker(ROOM, np.random.default_rng(0))
    person_a = np.array([[0.6, -0.4], [0.6, -0.65]])  # nearer to where tracks start than the table
    t = 0.0
    for _ in range(60):
        e = tr.step(_room_scan(np.vstack([person_a, table]), t))
        t += 0.1
    assert e.status != TrackStatus.LOST
    assert np.hypot(*((e.left.position + e.right.position) / 2 - person_a.mean(axis=0))) < 0.1
    assert tr.static.is_static(table, t).all()
    return tr, t


def test_no_track_starts_on_furniture_in_a_room():
    """Person A leaves; person B walks in, farther from the laser than a table that has stood in the room
    for 6 s. The new track starts on B, not on the table nearer to where tracks start."""
    table = np.array([[1.0, 0.3], [1.0, -0.3]])
    tr, t = _table_becomes_furniture(table)
    starts = tr.track_starts
    for k in range(30):
        person_b = np.array([[3.5 - 0.05 * k, 1.6], [3.7 - 0.05 * k, 1.4]])
        e = tr.step(_room_scan(np.vstack([table, person_b]), t))
        t += 0.1
        if e.status != TrackStatus.LOST and tr.track_starts > starts:
            assert np.hypot(*((e.left.position + e.right.position) / 2 - person_b.mean(axis=0))) < 0.15
    assert tr.track_starts > starts and e.status != TrackStatus.LOST


def test_a_track_left_on_furniture_by_its_person_is_dropped():
    """Person B walks up to a table and on, out of view; the track stays at rest on the table's legs,
    which stood there long before: it is dropped ("on furniture"), not kept as the person."""
    table = np.array([[2.0, 0.25], [2.0, -0.15]])
    tr, t = _table_becomes_furniture(table)
    followed = False
    for k in range(30):  # B comes from behind and stops on the table's spot (its legs merge with the table's)
        x = max(3.5 - 0.1 * k, 2.0)
        person_b = np.array([[x, 0.25], [x, -0.15]])
        e = tr.step(_room_scan(np.vstack([table, person_b]) if x > 2.05 else table, t))
        t += 0.1
        centre = (e.left.position + e.right.position) / 2
        followed |= e.status != TrackStatus.LOST and 2.1 < x < 2.6 and np.hypot(*(centre - person_b.mean(0))) < 0.15
    assert followed  # B was tracked on the way to the table
    statuses = []
    for _ in range(30):  # B has gone; only the table is there
        statuses.append(tr.step(_room_scan(table, t)).status)
        t += 0.1
    assert tr.resets["on furniture"] >= 1
    assert set(statuses) == {TrackStatus.LOST}  # and no track starts on the table again


# -- the user, not a companion beside --------------------------------------------------------------------
def test_a_wide_pair_is_not_the_user():
    user_right, companion = np.array([-0.7, -0.08]), np.array([-0.8, -0.50])
    pos = np.stack([user_right, companion])
    assert pick_leg_pair(pos, np.array([-0.75, 0.0]), 0.04, 0.8) is not None  # no lateral limit: a "pair"
    assert pick_leg_pair(pos, np.array([-0.75, 0.0]), 0.04, 0.8, max_lateral=0.4) is None


def test_a_track_on_a_companions_leg_restarts_on_the_user():
    cfg = CFG.replace(roi_y_min=-1.0, roi_y_max=1.0)
    tr = LegTracker(cfg, np.random.default_rng(0))
    user = np.array([[-0.75, 0.1], [-0.75, -0.1]])
    companion = np.array([[-0.8, -0.55], [-0.7, -0.7]])
    tr.step(raycast_circles(user, 0.055, stamp=1.0, n_beams=720, **LASER))
    tr.filter.reseed_leg(1, companion[0], np.zeros(2))  # the right track taken by the companion's leg
    e = tr.step(raycast_circles(np.vstack([user, companion]), 0.055, stamp=1.04, n_beams=720, **LASER))
    e = tr.step(raycast_circles(np.vstack([user, companion]), 0.055, stamp=1.08, n_beams=720, **LASER))
    assert np.hypot(*(e.right.position - user[1])) < 0.05 and np.hypot(*(e.left.position - user[0])) < 0.05


# -- the capture metric and the busy simulated scene -----------------------------------------------------
def test_capture_counts_a_leg_on_another_object_only():
    est = np.array([[[0.0, 0.0], [1.0, 0.0]]])  # left on the user's leg, right on a chair leg
    true = np.array([[[0.0, 0.02], [0.5, 0.0]]])
    others = np.array([[[1.05, 0.0], [np.nan, np.nan]]])
    assert captured(est, true, others).tolist() == [[False, True]]
    assert captured(est, est, others).tolist() == [[False, False]]  # on its own leg, beside a chair: fine
    assert captured(est, true, np.zeros((1, 0, 2))).tolist() == [[False, False]]


@pytest.fixture(scope="module")
def busy_bag(tmp_path_factory):
    from gaitstab_ros.sim.profiles import make_subject
    from gaitstab_ros.sim.session import SensorSetup, simulate_session

    path = tmp_path_factory.mktemp("busy") / "walk"
    plain = simulate_session(make_subject("T", "healthy"), 30.0, 11, None, setup=SensorSetup(camera_enabled=False))
    s = simulate_session(make_subject("T", "healthy"), 30.0, 11, path,
                         setup=SensorSetup(camera_enabled=False, scene="busy"))
    return path, s, plain


def test_busy_scene_adds_others_with_ground_truth_and_keeps_the_walk(busy_bag):
    from gaitstab_ros.lab.legs.bagdata import read_sim_bag

    path, s, plain = busy_bag
    kinds = {p["kind"] for p in s.distractors["people"]}
    assert {"passer", "crosser"} <= kinds and len(s.distractors["furniture"]) >= 8
    np.testing.assert_array_equal(s._gt.shank, plain._gt.shank)  # the same walk: only the scene differs
    assert s.topics["/ground_truth/people"] == s.topics["/scan"] == s.topics["/ground_truth/furniture"]
    run = read_sim_bag(path)
    o = run.truth.others
    assert o.shape[1] == 2 * len(s.distractors["people"]) + len(s.distractors["furniture"])
    # the people are there some of the time only (NaN otherwise); furniture always
    people = o[:, :2 * len(s.distractors["people"])]
    assert np.isnan(people).any() and np.isfinite(people).any()
    assert np.isfinite(o[:, 2 * len(s.distractors["people"]):]).all()
    # and the laser sees them: some scans have returns where the plain walk has none near the others
    near_user = np.hypot(*(o - run.truth.left[:, None, :]).transpose(2, 0, 1))
    assert np.nanmin(near_user) < 1.0


def test_the_tracker_stays_on_the_user_in_the_busy_scene(busy_bag):
    from gaitstab_ros.lab.legs.bagdata import read_sim_bag

    run = read_sim_bag(busy_bag[0])
    tr = LegTracker(CFG, np.random.default_rng(0))
    s = score(EstimateArrays.from_estimates([tr.step(x) for x in run.scans]), run.truth)
    assert s["captured_fraction"] == 0.0 and s["rmse_m"] < 0.03 and s["lost_fraction"] < 0.02


def test_sim_scene_name_is_checked():
    from gaitstab_ros.sim.session import SensorSetup

    with pytest.raises(ValueError, match="unknown scene"):
        SensorSetup(scene="crowded")
    assert "scene" not in SensorSetup().as_dict()  # the plain scene's fingerprints are unchanged
    assert SensorSetup(scene="busy").as_dict()["scene"] == "busy"
