"""Dataset builder and baselines on a short simulated session."""

import numpy as np

from gaitstab_ros.stability.features import COM_AGE_CAP, N_RAW, RAW_FEATURES
import pytest

from gaitstab_ros.sim.profiles import make_subject
from gaitstab_ros.sim.session import simulate_session
from gaitstab_ros.lab.stability.augment import AugmentConfig, augment_session, relabel
from gaitstab_ros.lab.stability.baselines import SvmBaseline, TibiaFootOffsets, rule_based_labels
from gaitstab_ros.lab.stability.dataset import build_session
from gaitstab_ros.gait.margins import LabelThresholds
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.com import config as com_config
from gaitstab_ros.paths import config_dir


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    bag = tmp_path_factory.mktemp("sim") / "S_stumbling"
    simulate_session(make_subject("S9", "stumbling"), 12.0, seed=11, path=bag)
    entry = {"subject": {"subject_id": "S9", "profile": "stumbling", "body": {"height": 1.65, "mass": 70.0}}}
    return build_session(bag, LegTrackerConfig.from_file(config_dir() / "leg_tracker.yaml"),
                         com_config.load(config_dir() / "com_estimator.yaml"), entry)


def test_one_row_per_scan_with_estimates_and_truth(session):
    s = session
    assert s.n > 350 and s.features.shape == (s.n, N_RAW)
    assert np.all(np.diff(s.stamps) > 0)
    assert s.valid.mean() > 0.8  # camera gaps stay in the window (the CoM age says how old the CoM is)
    assert np.all(s.com_ok <= s.valid) and s.com_ok.mean() > 0.5
    age = s.features[s.valid, RAW_FEATURES.index("com_age")]
    assert np.all((age >= 0) & (age <= COM_AGE_CAP)) and age.max() > 0.05  # missed detections
    # answered frames are those within the horizon
    assert np.all(age[s.com_ok[s.valid]] <= 0.5 + 1e-9)
    v = s.valid
    # estimates are close to the truth where valid (loose: this checks the wiring, not the trackers)
    assert np.median(np.hypot(*(s.features[v, 2:4] - s.gt_legs[v, :2]).T)) < 0.1
    assert np.median(np.hypot(*(s.features[v, :2] - s.gt_com[v]).T)) < 0.15
    assert set(np.unique(s.labels)) <= {0, 1}


def test_relabel_and_rule_based_reproduce_ground_truth_exactly(session):
    s = session
    th = LabelThresholds()
    margin, labels = relabel(s, s.gt_com, th)
    np.testing.assert_allclose(margin, s.gt_margin, atol=1e-9)
    assert np.array_equal(labels, s.labels)
    rule = rule_based_labels(s.gt_com, s.gt_feet[:, :2], s.gt_feet[:, 2:], s.gt_phase, s.foot_length,
                             s.foot_width, thresholds=th, left_heading=s.gt_heading[:, 0],
                             right_heading=s.gt_heading[:, 1])
    assert np.array_equal(rule, s.labels)


def test_augmentation_touches_only_safe_frames_and_relabels(session):
    s = session
    a = augment_session(s, AugmentConfig(), LabelThresholds(), np.random.default_rng(0))
    fr = s.labels == 1
    assert np.array_equal(a.gt_com[fr], s.gt_com[fr]) and np.array_equal(a.labels[fr], s.labels[fr])
    moved = np.hypot(*(a.gt_com[~fr] - s.gt_com[~fr]).T)
    assert moved.mean() > 0.05
    ok = np.all(np.isfinite(s.features[:, :2]), axis=1)
    assert np.allclose(a.features[ok, :2] - s.features[ok, :2], (a.gt_com - s.gt_com)[ok])
    assert a.labels.mean() > s.labels.mean()  # noise pushes Safe frames out of the BoS
    # the noise is smooth: consecutive offsets (of Safe frames, which get it) differ far less than the offsets
    # (AR(1) with tau 0.5 s at 35.7 Hz: median |step| / SD about 0.22 in expectation; white noise about 0.95)
    e = a.gt_com - s.gt_com
    both = ~fr[1:] & ~fr[:-1]
    assert np.median(np.abs(np.diff(e[:, 0])[both])) < 0.4 * np.std(e[~fr, 0])


def test_tibia_offsets_and_svm():
    rng = np.random.default_rng(0)
    tib = rng.normal(size=(200, 2))
    off = TibiaFootOffsets.fit(tib, tib, tib + [0.05, 0.01], tib + [0.04, -0.01])
    assert off.left == pytest.approx((0.05, 0.01)) and off.right == pytest.approx((0.04, -0.01))
    x = rng.normal(size=(400, 7))
    y = (x[:, 0] ** 2 + x[:, 1] ** 2 > 1.5).astype(int)  # not linearly separable
    svm = SvmBaseline(C=10.0).fit(x[:300], y[:300])
    assert (svm.predict(x[300:]) == y[300:]).mean() > 0.8
    assert np.corrcoef(svm.score(x[300:]), y[300:])[0, 1] > 0.5
