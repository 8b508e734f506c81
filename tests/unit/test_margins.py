"""CoM–BoS geometry: hand-computed cases and properties (hypothesis)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gaitstab_ros.gait.margins import (
    LabelThresholds,
    base_of_support,
    convex_hull,
    episodes,
    extrapolated_com,
    foot_polygon,
    frame_margins,
    label_frames,
    signed_distance,
)
from gaitstab_ros.types import GaitPhase, StabilityLabel

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_square_hand_cases():
    assert signed_distance([0.5, 0.5], SQUARE) == pytest.approx(0.5)
    assert signed_distance([0.2, 0.5], SQUARE) == pytest.approx(0.2)
    assert signed_distance([0.5, 0.9], SQUARE) == pytest.approx(0.1)
    assert signed_distance([1.3, 0.5], SQUARE) == pytest.approx(-0.3)
    assert signed_distance([2.0, 2.0], SQUARE) == pytest.approx(-math.sqrt(2.0))  # nearest is the corner
    assert signed_distance([1.0, 0.5], SQUARE) == pytest.approx(0.0, abs=1e-12)
    # orientation does not matter
    assert signed_distance([0.2, 0.5], SQUARE[::-1]) == pytest.approx(0.2)


def test_degenerate_polygons():
    assert signed_distance([3.0, 4.0], [[0.0, 0.0]]) == pytest.approx(-5.0)
    assert signed_distance([0.5, 1.0], [[0.0, 0.0], [1.0, 0.0]]) == pytest.approx(-1.0)


def test_foot_and_bos_hand_cases():
    f = foot_polygon([0.0, 0.0], 0.0, 0.26, 0.10)
    assert np.allclose(f.min(0), [-0.13, -0.05]) and np.allclose(f.max(0), [0.13, 0.05])
    # a foot turned by 90 degrees swaps its extent
    g = foot_polygon([1.0, 2.0], math.pi / 2, 0.26, 0.10)
    assert np.allclose(g.min(0), [0.95, 1.87]) and np.allclose(g.max(0), [1.05, 2.13])
    left, right = [0.3, 0.1], [0.0, -0.1]
    ds = base_of_support(GaitPhase.LEFT_DOUBLE_SUPPORT, left, right, 0.26, 0.10)
    # the hull spans from the trailing heel to the leading toe, from the right foot's outer edge to the left's
    assert ds[:, 0].min() == pytest.approx(-0.13) and ds[:, 0].max() == pytest.approx(0.43)
    assert ds[:, 1].min() == pytest.approx(-0.15) and ds[:, 1].max() == pytest.approx(0.15)
    ss = base_of_support(GaitPhase.LEFT_STANCE_RIGHT_SWING, left, right, 0.26, 0.10)
    assert np.allclose(ss.mean(0), left)
    ss = base_of_support(GaitPhase.RIGHT_STANCE_LEFT_SWING, left, right, 0.26, 0.10)
    assert np.allclose(ss.mean(0), right)
    # CoM midway between the feet: inside the DS hull, outside both single-support feet
    m_ds, _ = frame_margins(GaitPhase.RIGHT_DOUBLE_SUPPORT, left, right, [0.15, 0.0], 0.26, 0.10)
    m_ss, _ = frame_margins(GaitPhase.LEFT_STANCE_RIGHT_SWING, left, right, [0.15, 0.0], 0.26, 0.10)
    assert m_ds > 0 and m_ss < 0
    # left foot [0.17, 0.43] x [0.05, 0.15]: from (0.15, 0) the nearest point is its corner (0.17, 0.05)
    assert m_ss == pytest.approx(-math.hypot(0.02, 0.05))
    m_ss, _ = frame_margins(GaitPhase.LEFT_STANCE_RIGHT_SWING, left, right, [0.2, 0.0], 0.26, 0.10)
    assert m_ss == pytest.approx(-0.05)  # within its x-extent: straight down to the edge y = 0.05


def test_xcom():
    x = extrapolated_com([0.0, 0.0], [1.0, 0.5], pendulum_length=9.81)
    assert np.allclose(x, [1.0, 0.5])  # omega0 = 1 rad/s
    arr = extrapolated_com(np.zeros((3, 2)), np.ones((3, 2)), pendulum_length=0.981)
    assert arr.shape == (3, 2) and np.allclose(arr, 1.0 / math.sqrt(10.0))


def test_labels_per_phase_thresholds():
    th = LabelThresholds(double_support=-0.02, single_support=-0.20)
    phase = np.array([0, 0, 1, 1, 2, 3, 3])
    margin = np.array([0.01, -0.03, -0.10, -0.25, float("nan"), -0.19, -0.21])
    lab = label_frames(margin, phase, th)
    assert lab.tolist() == [0, 1, 0, 1, 1, 0, 1]
    assert lab.dtype == np.uint8
    th_x = LabelThresholds(double_support=-1.0, single_support=-1.0, xcom_single_support=-0.1)
    lab = label_frames(np.zeros(3), [0, 1, 1], th_x, xcom_margin=[-5.0, -0.05, -0.2])
    assert lab.tolist() == [0, 0, 1]
    with pytest.raises(ValueError):
        label_frames(np.zeros(3), [0, 1, 1], th_x)
    assert episodes([0, 1, 1, 0, 1, 0, 0, 1]) == [(1, 3), (4, 5), (7, 8)]
    assert episodes([0, 0], StabilityLabel.FALL_RISK) == []


# ----------------------------------------------------------------------------------------------------------
# properties
# ----------------------------------------------------------------------------------------------------------
# rounded to 1e-9 m: sub-nanometre edges (e.g. 2e-293) underflow in dot products and say nothing about feet
coord = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False, allow_infinity=False).map(lambda v: round(v, 9))
point = st.tuples(coord, coord)


def _hull_of(points):
    hull = convex_hull(np.array(points))
    assume(len(hull) >= 3)
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assume(area > 1e-3)
    return hull


def _edge_distances(p, poly):
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ab = b - a
        den = np.dot(ab, ab)
        t = np.clip(np.dot(p - a, ab) / den, 0.0, 1.0) if den > 0 else 0.0
        out.append(np.linalg.norm(p - (a + t * ab)))
    return np.array(out)


def _inside(p, poly):
    # half-plane test against each CCW edge, independent of the implementation under test
    a, b = poly, np.roll(poly, -1, axis=0)
    return np.all((b[:, 0] - a[:, 0]) * (p[1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (p[0] - a[:, 0]) > 1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(point, min_size=3, max_size=12), point)
def test_margin_equals_distance_to_nearest_edge(points, q):
    hull = _hull_of(points)
    p = np.array(q)
    d = signed_distance(p, hull)
    nearest = _edge_distances(p, hull).min()
    assert abs(abs(d) - nearest) < 1e-9
    if _inside(p, hull):
        assert d >= 0
    elif nearest > 1e-9:
        assert d < 0


@settings(max_examples=200, deadline=None)
@given(st.lists(point, min_size=3, max_size=12), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_point_inside_has_positive_margin(points, u, w):
    hull = _hull_of(points)
    # a convex combination of the centroid and two adjacent vertices lies strictly inside
    c = hull.mean(0)
    p = c + 0.9 * u * ((1 - w) * (hull[0] - c) + w * (hull[1] - c))
    assert signed_distance(p, hull) > 0


@settings(max_examples=200, deadline=None)
@given(st.lists(point, min_size=3, max_size=12), point,
       st.floats(-math.pi, math.pi), coord, coord)
def test_invariant_to_rigid_motion(points, q, angle, tx, ty):
    hull = _hull_of(points)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    move = lambda x: np.asarray(x) @ rot.T + np.array([tx, ty])  # noqa: E731
    d0 = signed_distance(q, hull)
    d1 = signed_distance(move(q), move(hull))
    assert abs(d0 - d1) < 1e-9


@settings(max_examples=100, deadline=None)
@given(point, point, st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), point,
       st.sampled_from(list(GaitPhase)), st.floats(-math.pi, math.pi))
def test_bos_margins_invariant_to_rigid_motion(lf, rf, lh, rh, com, phase, angle):
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    move = lambda x: rot @ np.asarray(x) + np.array([0.3, -1.0])  # noqa: E731
    m0, _ = frame_margins(phase, lf, rf, com, 0.25, 0.09, lh, rh)
    m1, _ = frame_margins(phase, move(lf), move(rf), move(com), 0.25, 0.09, lh + angle, rh + angle)
    assert abs(m0 - m1) < 1e-9


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.lists(point, min_size=3, max_size=9), point), min_size=1, max_size=6))
def test_batch_equals_single(cases):
    from gaitstab_ros.gait.margins import pad_polygons, signed_distance_batch

    hulls, pts = [], []
    for pts_list, q in cases:
        hull = convex_hull(np.array(pts_list))
        area = 0.0 if len(hull) < 3 else 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
        assume(area > 1e-3)
        hulls.append(hull)
        pts.append(q)
    got = signed_distance_batch(np.array(pts), pad_polygons(hulls))
    want = [signed_distance(q, h) for q, h in zip(pts, hulls)]
    assert np.allclose(got, want, atol=1e-9)
