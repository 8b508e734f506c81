"""The estimated base of support (gait/estimated_bos.py) and the network's ``bos_excess`` input (features.py)."""

import json

import numpy as np
import pytest

from gaitstab_ros.stability.estimated_bos import TibiaFootOffsets, margin_one, margins_from_inputs
from gaitstab_ros.gait.margins import LabelThresholds, base_of_support, signed_distance
from gaitstab_ros.stability.features import (BOS_EXCESS_CAP, N_FEATURES, N_RAW, BosModel, Standardizer,
                                             feature_vector)

OFFSETS = TibiaFootOffsets((0.06, 0.01), (0.05, -0.012))
FOOT = (0.25, 0.095)


def _frames(n, seed=0):
    rng = np.random.default_rng(seed)
    left = np.column_stack([rng.uniform(0.3, 0.9, n), rng.uniform(0.02, 0.2, n)])
    right = np.column_stack([rng.uniform(0.3, 0.9, n), rng.uniform(-0.2, -0.02, n)])
    com = (left + right) / 2 + rng.normal(0, 0.15, (n, 2))
    return com, left, right, rng.integers(0, 4, n)


def test_one_frame_path_equals_the_batch_and_the_polygon_reference():
    com, left, right, phase = _frames(500)
    batch = margins_from_inputs(com, left, right, phase, *FOOT, OFFSETS)
    one = np.array([margin_one(c, lf, rf, int(p), *FOOT, OFFSETS) for c, lf, rf, p in zip(com, left, right, phase)])
    np.testing.assert_allclose(one, batch, atol=1e-12)
    # and both are the labelling geometry itself (margins.base_of_support + signed_distance)
    for i in range(0, 500, 25):
        bos = base_of_support(int(phase[i]), left[i] + OFFSETS.left, right[i] + OFFSETS.right, *FOOT)
        assert one[i] == pytest.approx(signed_distance(com[i], bos), abs=1e-12)
    assert (one > 0).any() and (one < 0).any()  # inside and outside both exercised


def test_one_frame_path_refuses_what_the_batch_refuses():
    assert np.isnan(margin_one((np.nan, 0.0), (0.5, 0.1), (0.6, -0.1), 0, *FOOT))
    assert np.isnan(margin_one((0.5, 0.0), (0.5, 0.1), (0.6, -0.1), 7, *FOOT))
    assert np.isnan(margins_from_inputs([[0.5, 0.0]], [[0.5, 0.1]], [[0.6, -0.1]], [7], *FOOT))[0]


def test_excess_is_the_rule_margin_minus_its_phase_limit_clipped():
    bos = BosModel.fit(OFFSETS, *FOOT, LabelThresholds())
    com, left, right, phase = _frames(300, seed=1)
    raw = np.array([feature_vector(c, lf, rf, int(p), 0.1) for c, lf, rf, p in zip(com, left, right, phase)])
    m = margins_from_inputs(com, left, right, phase, *FOOT, OFFSETS)
    limit = np.where(np.isin(phase, (0, 2)), -0.03, -0.25)
    batch = bos.excess(raw)
    np.testing.assert_allclose(batch, np.clip(m - limit, -BOS_EXCESS_CAP, BOS_EXCESS_CAP), atol=1e-12)
    single = np.array([bos.excess(r)[0] for r in raw])  # the node's one-row path
    np.testing.assert_allclose(single, batch, atol=1e-12)
    # the rule-based baseline says Fall Risk exactly where the excess is negative
    assert ((batch < 0) == ~(m >= limit)).all()
    assert np.array_equal(BosModel(enabled=False).excess(raw), np.zeros(len(raw)))


def test_standardizer_derives_the_input_and_round_trips_with_its_bos_model():
    bos = BosModel.fit(OFFSETS, *FOOT)
    com, left, right, phase = _frames(200, seed=2)
    raw = np.array([feature_vector(c, lf, rf, int(p), 0.2) for c, lf, rf, p in zip(com, left, right, phase)])
    std = Standardizer.fit(raw, bos)
    x = std.transform(raw)
    assert x.shape == (200, N_FEATURES) and std.transform(raw[3]).shape == (N_FEATURES,)
    np.testing.assert_allclose(x.mean(0), 0, atol=1e-5)
    np.testing.assert_allclose(std.transform(raw[3]), x[3], atol=1e-6)
    back = Standardizer.from_dict(json.loads(json.dumps(std.to_dict())))
    assert back.bos == bos and np.array_equal(back.mean, std.mean)
    with pytest.raises(ValueError, match="columns"):
        std.transform(np.zeros((4, N_FEATURES)))  # network inputs are not raw rows
    assert N_RAW == N_FEATURES - 1


@pytest.mark.parametrize("change, match", [
    ({"foot_length": 0.0}, "foot_length"), ({"foot_width": float("inf")}, "foot_width"),
    ({"left_offset": [0.0, float("nan")]}, "left_offset"), ({"single_support": 3.0}, "single_support"),
    ({"enabled": 1}, "enabled"), ({"extra": 1}, "exactly the keys"),
])
def test_a_bad_bos_model_in_a_card_is_refused(change, match):
    d = {**BosModel.fit(OFFSETS, *FOOT).to_dict(), **change}
    with pytest.raises(ValueError, match=match):
        BosModel.from_dict(d)
