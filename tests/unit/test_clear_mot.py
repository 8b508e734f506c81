"""CLEAR-MOT and the single-user figures on hand-computed cases, and the truth helpers of evaluate legs --real."""

import math

import numpy as np
import pytest

from gaitstab_ros.bag import typestore
from gaitstab_ros.lab.legs.clear_mot import ClearMot, assign_truth_ids, clear_mot, gated_assignment, proximity_scores
from gaitstab_ros.lab.legs.realscans import TruthError, pair_legs, truth_layout


def test_perfect_track_has_mota_one_and_motp_its_offset():
    frames = [([[1.0 + 0.1 * k, 0.0]], ["a"], [[1.0 + 0.1 * k, 0.1]], [1]) for k in range(5)]
    s = clear_mot(frames)
    assert s["mota"] == pytest.approx(1.0, abs=1e-12)
    assert s["motp_m"] == pytest.approx(0.1, abs=1e-12)
    assert (s["objects"], s["matches"], s["misses"], s["false_positives"], s["id_switches"]) == (5, 5, 0, 0, 0)


def test_a_miss():
    frames = [([[1.0, 0.0]], ["a"], [[1.0, 0.2]], [1]),
              ([[1.0, 0.0]], ["a"], np.zeros((0, 2)), []),
              ([[1.0, 0.0]], ["a"], [[1.0, 0.0]], [1])]
    s = clear_mot(frames)
    assert (s["misses"], s["false_positives"], s["id_switches"]) == (1, 0, 0)  # same id after the gap: no switch
    assert s["mota"] == pytest.approx(1 - 1 / 3, abs=1e-12)
    assert s["motp_m"] == pytest.approx(0.1, abs=1e-12)  # (0.2 + 0.0) / 2


def test_a_false_positive_beyond_the_threshold_is_also_a_miss():
    acc = ClearMot(0.75)
    acc.update([[0.0, 0.0]], ["a"], [[0.0, 0.0]], [1])
    ev = acc.update([[0.0, 0.0]], ["a"], [[0.8, 0.0]], [1])  # 0.8 m > 0.75 m
    assert ev.misses == ["a"] and ev.false_positives == [1] and ev.matches == []
    acc.update(np.zeros((0, 2)), [], [[2.0, 0.0]], [1])  # a hypothesis where nobody is
    assert (acc.objects, acc.misses, acc.false_positives) == (2, 1, 2)
    assert acc.mota == pytest.approx(1 - 3 / 2, abs=1e-12)  # MOTA can be negative


def test_an_id_switch_is_counted_once():
    frames = [([[1.0, 0.0]], ["a"], [[1.0, 0.0]], [hid]) for hid in (1, 1, 2, 2, 2)]
    s = clear_mot(frames)
    assert s["id_switches"] == 1
    assert s["mota"] == pytest.approx(1 - 1 / 5, abs=1e-12)


def test_munkres_picks_the_globally_best_assignment():
    # greedy nearest-first would pair h1 with A (0.1 m) and leave B missed and h2 a false positive;
    # the optimal assignment pairs h1-B (0.5 m) and h2-A (0.5 m): two matches
    truth = [[0.0, 0.0], [0.6, 0.0]]
    hyp = [[0.1, 0.0], [-0.5, 0.0]]
    acc = ClearMot(0.75)
    ev = acc.update(truth, ["A", "B"], hyp, ["h1", "h2"])
    assert sorted((t, h) for t, h, _ in ev.matches) == [("A", "h2"), ("B", "h1")]
    assert ev.misses == [] and ev.false_positives == []
    assert acc.motp == pytest.approx(0.5, abs=1e-12)
    # and among assignments with as many matches, the least total distance
    d = np.array([[0.2, 0.3], [0.3, 0.7]])
    assert sorted(gated_assignment(d, 0.75)) == [(0, 1), (1, 0)]  # 0.6 < 0.9


def test_a_correspondence_is_kept_while_within_the_threshold():
    acc = ClearMot(0.75)
    acc.update([[0.0, 0.0]], ["a"], [[0.5, 0.0]], [1])
    ev = acc.update([[0.0, 0.0]], ["a"], [[0.5, 0.0], [0.05, 0.0]], [1, 2])  # 2 is nearer, 1 still valid
    assert [(t, h) for t, h, _ in ev.matches] == [("a", 1)] and ev.false_positives == [2] and ev.switches == []


def test_ids_must_match_positions():
    with pytest.raises(ValueError):
        ClearMot().update([[0.0, 0.0]], [], [], [])
    assert math.isnan(ClearMot().mota) and math.isnan(ClearMot().motp)


def test_proximity_scores_by_hand():
    truth = [[[0.0, 0.0]], [[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0]], np.zeros((0, 2)), [[0.0, 0.0]]]
    person = [[0.1, 0.0], [1.0, 0.4], None, [5.0, 5.0], [0.0, 0.3]]
    s = proximity_scores(truth, person, 0.3)
    assert s["truth_frames"] == 4 and s["tracked"] == 3  # the frame without truth is not counted
    assert s["within"] == pytest.approx(2 / 4, abs=1e-12)  # 0.1 and 0.3 yes, 0.4 no, untracked no
    assert s["rmse_m"] == pytest.approx(math.sqrt((0.01 + 0.16 + 0.09) / 3), abs=1e-12)


def test_truth_ids_follow_persons_from_frame_to_frame():
    frames = [[[0.0, 0.0], [2.0, 0.0]], [[2.1, 0.0], [0.1, 0.0]], np.zeros((0, 2)), [[0.2, 0.0]], [[4.0, 0.0]]]
    assert assign_truth_ids(frames, gate=0.5) == [[0, 1], [1, 0], [], [0], [2]]


def test_pair_legs_makes_persons_of_close_pairs():
    legs = [[2.0, 0.1], [2.3, -0.1], [4.5, 0.0], [0.64, 0.14]]
    persons, singles = pair_legs(legs, 0.8)
    np.testing.assert_allclose(persons, [[2.15, 0.0], [4.5, 0.0], [0.64, 0.14]], atol=1e-12)
    assert singles == 2
    persons, singles = pair_legs([[1.0, 0.0], [1.3, 0.0], [1.4, 0.2]], 0.8)  # the closest pair first
    np.testing.assert_allclose(persons, [[1.35, 0.1], [1.0, 0.0]], atol=1e-12)
    assert singles == 1 and pair_legs(np.zeros((0, 2)))[0].shape == (0, 2)


def test_truth_layouts_of_supported_types():
    from rosbags.typesys import get_types_from_msg

    store = typestore()
    defs = dict(store.fielddefs)
    defs.update(get_types_from_msg("geometry_msgs/Pose pose\nuint32 id\n", "leg_tracker/msg/Person"))
    defs.update(get_types_from_msg("std_msgs/Header header\nleg_tracker/Person[] people\n",
                                   "leg_tracker/msg/PersonArray"))
    defs.update(get_types_from_msg("string name\nstring object_id\ngeometry_msgs/Point pos\nfloat64 reliability\n",
                                   "people_msgs/msg/PositionMeasurement"))
    defs.update(get_types_from_msg("std_msgs/Header header\npeople_msgs/PositionMeasurement[] people\n",
                                   "people_msgs/msg/PositionMeasurementArray"))
    got = {t: (lay.list_field, lay.position_path, lay.id_field, lay.has_header) for t in (
        "geometry_msgs/msg/PoseArray", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PointStamped",
        "geometry_msgs/msg/PoseWithCovarianceStamped", "leg_tracker/msg/PersonArray", "leg_tracker/msg/Person",
        "people_msgs/msg/PositionMeasurementArray") for lay in [truth_layout(defs, t)]}
    assert got == {
        "geometry_msgs/msg/PoseArray": ("poses", ("position",), None, True),
        "geometry_msgs/msg/PoseStamped": (None, ("pose", "position"), None, True),
        "geometry_msgs/msg/PointStamped": (None, ("point",), None, True),
        "geometry_msgs/msg/PoseWithCovarianceStamped": (None, ("pose", "pose", "position"), None, True),
        "leg_tracker/msg/PersonArray": ("people", ("pose", "position"), "id", True),
        "leg_tracker/msg/Person": (None, ("pose", "position"), "id", False),
        "people_msgs/msg/PositionMeasurementArray": ("people", ("pos",), "object_id", True),
    }
    with pytest.raises(TruthError, match="no person positions"):
        truth_layout(defs, "sensor_msgs/msg/LaserScan")
