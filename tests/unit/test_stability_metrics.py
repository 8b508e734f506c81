"""Metrics agree with scikit-learn (the oracle: confusion, precision / recall / F, ROC, AUC, calibration curve;
fixed examples, realistic sizes, edge cases); event metrics on hand-made sequences."""

import warnings

import numpy as np
import pytest
from sklearn import metrics as skm
from sklearn.calibration import calibration_curve
from sklearn.exceptions import UndefinedMetricWarning

from gaitstab_ros.lab.stability.metrics import (auc, calibration, confusion, episode_metrics, frame_metrics,
                                                roc_curve)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_frame_metrics_and_auc_match_sklearn(seed):
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 2, 500)
    score = np.round(rng.random(500) * 0.6 + 0.4 * y, 2)  # ties on purpose
    pred = (score > 0.5).astype(int)
    m = frame_metrics(y, pred)
    assert m["precision"] == pytest.approx(skm.precision_score(y, pred))
    assert m["recall"] == pytest.approx(skm.recall_score(y, pred))
    assert m["f_score"] == pytest.approx(skm.f1_score(y, pred))
    assert m["accuracy"] == pytest.approx(skm.accuracy_score(y, pred))
    assert auc(y, score) == pytest.approx(skm.roc_auc_score(y, score))
    fpr, tpr, _ = roc_curve(y, score)
    sfpr, stpr, _ = skm.roc_curve(y, score, drop_intermediate=False)
    np.testing.assert_allclose(fpr, sfpr)
    np.testing.assert_allclose(tpr, stpr)


def test_degenerate_cases():
    assert np.isnan(auc([1, 1, 1], [0.1, 0.2, 0.3]))
    assert frame_metrics([0, 0], [0, 0])["f_score"] == 0.0


def test_episode_metrics():
    dt = 0.1
    y = np.zeros(600, int)
    y[100:130] = 1  # detected 0.5 s late
    y[300:320] = 1  # missed
    pred = np.zeros(600, int)
    pred[105:140] = 1
    pred[500:510] = 1  # false alarm
    e = episode_metrics(y, pred, dt, tolerance_s=0.5)
    assert e.episodes == 2 and e.detected == 1
    assert e.mean_delay_s == pytest.approx(0.5)
    assert e.false_alarms == 1
    assert e.safe_minutes == pytest.approx(550 * dt / 60)
    assert e.false_alarms_per_min == pytest.approx(1 / (550 * dt / 60))


def test_calibration_perfect_and_overconfident():
    rng = np.random.default_rng(0)
    p = rng.random(20000)
    y = (rng.random(20000) < p).astype(int)
    assert calibration(y, p)["ece"] < 0.02
    assert calibration(y, (p > 0.5).astype(float))["ece"] > 0.2


# ------------------------------------------------------------------ scikit-learn as the oracle (issue 17)
# The project keeps its own implementations because they are faster at 10k-100k frames (scripts/bench_metrics.py
# has the numbers); these tests hold them to scikit-learn's results, and hold calibration() -- rewritten for
# speed in issue 17 -- to the numbers of its earlier implementation (_calibration_before_issue_17).


def _calibration_before_issue_17(y_true, prob, bins: int = 10) -> dict:
    """calibration() as it was before issue 17 (one mask per bin): the reference of its results."""
    y = np.asarray(y_true, dtype=np.float64)
    p = np.clip(np.asarray(prob, dtype=np.float64), 0.0, 1.0)
    edges = np.linspace(0.0, 1.0, bins + 1)
    idx = np.clip(np.digitize(p, edges[1:-1]), 0, bins - 1)
    mean_p, freq, count = [], [], []
    ece = 0.0
    for b in range(bins):
        m = idx == b
        count.append(int(m.sum()))
        if m.any():
            mean_p.append(float(p[m].mean()))
            freq.append(float(y[m].mean()))
            ece += m.sum() / max(len(y), 1) * abs(p[m].mean() - y[m].mean())
        else:
            mean_p.append(float("nan"))
            freq.append(float("nan"))
    return {"ece": float(ece), "bin_edges": edges.tolist(), "mean_predicted": mean_p, "observed": freq,
            "count": count}


def _frames(n: int, seed: int, positive: float = 0.2, decimals: int | None = 3):
    """Labels with ~``positive`` Fall Risk frames and probabilities that depend on them (ties if rounded)."""
    rng = np.random.default_rng(seed)
    y = (rng.random(n) < positive).astype(int)
    prob = np.clip(rng.beta(2, 5, n) + 0.35 * y, 0.0, 1.0)
    return y, (np.round(prob, decimals) if decimals is not None else prob)


SIZES = [(10, 0), (1_000, 1), (10_000, 2), (100_000, 3)]
TOL = dict(rtol=0, atol=1e-12)


@pytest.mark.parametrize("n, seed", SIZES)
def test_confusion_and_frame_metrics_equal_sklearn(n, seed):
    y, prob = _frames(n, seed)
    pred = (prob >= 0.5).astype(int)
    tn, fp, fn, tp = skm.confusion_matrix(y, pred, labels=[0, 1]).ravel()
    assert confusion(y, pred) == (tp, fp, fn, tn)
    p, r, f, _ = skm.precision_recall_fscore_support(y, pred, average="binary", zero_division=0)
    m = frame_metrics(y, pred)
    np.testing.assert_allclose([m["precision"], m["recall"], m["f_score"], m["accuracy"]],
                               [p, r, f, skm.accuracy_score(y, pred)], **TOL)


@pytest.mark.parametrize("y, pred", [([0, 0, 0], [0, 0, 0]), ([0, 0, 0], [0, 1, 1]), ([1, 1], [0, 0]),
                                     ([1, 1], [1, 1]), ([0, 1, 0, 1], [0, 0, 0, 0])],
                         ids=["all-safe", "false-alarms-only", "all-missed", "all-hit", "no-alarm"])
def test_frame_metrics_of_one_class_or_no_alarm_are_0_as_sklearn_with_zero_division_0(y, pred):
    p, r, f, _ = skm.precision_recall_fscore_support(y, pred, average="binary", zero_division=0)
    m = frame_metrics(y, pred)
    assert (m["precision"], m["recall"], m["f_score"]) == (p, r, f)
    assert m["accuracy"] == skm.accuracy_score(y, pred)
    tn, fp, fn, tp = skm.confusion_matrix(y, pred, labels=[0, 1]).ravel()
    assert confusion(y, pred) == (tp, fp, fn, tn)


def test_frame_metrics_of_no_frames_are_0():
    assert confusion([], []) == (0, 0, 0, 0)
    assert frame_metrics([], []) == {"precision": 0.0, "recall": 0.0, "f_score": 0.0, "accuracy": 0.0}


@pytest.mark.parametrize("decimals", [2, None], ids=["ties", "no-ties"])
@pytest.mark.parametrize("n, seed", SIZES)
def test_roc_curve_and_auc_equal_sklearn(n, seed, decimals):
    y, prob = _frames(n, seed, decimals=decimals)
    fpr, tpr, thr = roc_curve(y, prob)
    sfpr, stpr, sthr = skm.roc_curve(y, prob, drop_intermediate=False)
    np.testing.assert_allclose(fpr, sfpr, **TOL)
    np.testing.assert_allclose(tpr, stpr, **TOL)
    assert thr[0] == sthr[0] == np.inf
    np.testing.assert_array_equal(thr[1:], sthr[1:])
    assert auc(y, prob) == pytest.approx(skm.roc_auc_score(y, prob), abs=1e-12)


def test_roc_of_float32_scores_and_boolean_labels_equal_sklearn():
    y, prob = _frames(5_000, 7)
    fpr, tpr, thr = roc_curve(y.astype(bool), prob.astype(np.float32))
    sfpr, stpr, sthr = skm.roc_curve(y.astype(bool), prob.astype(np.float32), drop_intermediate=False)
    np.testing.assert_allclose(fpr, sfpr, **TOL)
    np.testing.assert_allclose(tpr, stpr, **TOL)
    np.testing.assert_array_equal(thr[1:], sthr[1:])


@pytest.mark.parametrize("label", [0, 1])
def test_one_class_only_roc_is_nan_where_sklearn_is_and_auc_nan(label):
    y, score = [label] * 4, [0.1, 0.4, 0.4, 0.9]
    fpr, tpr, thr = roc_curve(y, score)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UndefinedMetricWarning)
        sfpr, stpr, sthr = skm.roc_curve(y, score, drop_intermediate=False)
        sk_auc = skm.roc_auc_score(y, score)
    np.testing.assert_array_equal(fpr, sfpr)  # NaN where no negatives (or positives) exist, as sklearn
    np.testing.assert_array_equal(tpr, stpr)
    np.testing.assert_array_equal(thr, sthr)
    assert np.isnan(fpr).all() == (label == 1) and np.isnan(tpr).all() == (label == 0)
    assert np.isnan(auc(y, score)) and np.isnan(sk_auc)  # the project's: NaN without a warning


def test_nan_scores_rank_last_as_today():
    """scikit-learn refuses NaN scores (ValueError); the project's functions rank them below every number, each
    a threshold of its own (replay_report filters them before calling auc)."""
    y, score = [0, 1, 1, 0], [0.1, np.nan, 0.3, np.nan]
    with pytest.raises(ValueError):
        skm.roc_curve(y, score)
    fpr, tpr, thr = roc_curve(y, score)
    np.testing.assert_array_equal(fpr, [0.0, 0.0, 0.5, 0.5, 1.0])
    np.testing.assert_array_equal(tpr, [0.0, 0.5, 0.5, 1.0, 1.0])
    np.testing.assert_array_equal(thr, [np.inf, 0.3, 0.1, np.nan, np.nan])
    assert auc(y, score) == 0.75


def _off_edges(prob, bins: int = 10):
    """``prob`` with the values on an inner bin edge moved off it (the one place the bin conventions differ)."""
    edges = np.linspace(0.0, 1.0, bins + 1)[1:-1]
    on_edge = np.isin(prob, edges)
    return np.where(on_edge, prob + 1e-6, prob)


@pytest.mark.parametrize("bins", [5, 10, 20])
@pytest.mark.parametrize("n, seed", SIZES)
def test_calibration_curve_equals_sklearn_off_the_bin_edges(n, seed, bins):
    y, prob = _frames(n, seed, decimals=None)
    prob = _off_edges(prob, bins)
    c = calibration(y, prob, bins=bins)
    count = np.asarray(c["count"])
    sk_true, sk_pred = calibration_curve(y, prob, n_bins=bins, strategy="uniform")
    np.testing.assert_allclose(np.asarray(c["observed"])[count > 0], sk_true, **TOL)
    np.testing.assert_allclose(np.asarray(c["mean_predicted"])[count > 0], sk_pred, **TOL)
    assert np.isnan(np.asarray(c["observed"])[count == 0]).all()
    assert count.sum() == n
    # the expected calibration error from sklearn's curve and the bin counts
    ece = np.sum(count[count > 0] / n * np.abs(sk_pred - sk_true))
    assert c["ece"] == pytest.approx(ece, abs=1e-12)


def test_calibration_puts_an_edge_value_in_the_bin_above_where_sklearn_puts_it_below():
    c = calibration([1, 0], [0.5, 0.2])  # 0.5 and 0.2 are edges of the 10 bins
    assert c["count"][5] == 1 and c["count"][2] == 1
    sk_true, sk_pred = calibration_curve([1, 0], [0.5, 0.2], n_bins=10)
    assert list(sk_pred) == [0.2, 0.5] and list(sk_true) == [0.0, 1.0]  # the same points, in bins 1 and 4


@pytest.mark.parametrize("label", [0, 1])
def test_calibration_of_one_class_equals_sklearn(label):
    y, prob = np.full(200, label), _off_edges(np.random.default_rng(5).random(200))
    c = calibration(y, prob)
    sk_true, sk_pred = calibration_curve(y, prob, n_bins=10)
    count = np.asarray(c["count"])
    np.testing.assert_allclose(np.asarray(c["observed"])[count > 0], sk_true, **TOL)
    np.testing.assert_allclose(np.asarray(c["mean_predicted"])[count > 0], sk_pred, **TOL)


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys() and a["count"] == b["count"] and a["bin_edges"] == b["bin_edges"]
    for key in ("mean_predicted", "observed"):
        np.testing.assert_array_equal(a[key], b[key])  # NaN where NaN; otherwise the same bits
    np.testing.assert_array_equal(a["ece"], b["ece"])


@pytest.mark.parametrize("bins", [1, 10, 15])
@pytest.mark.parametrize("decimals", [1, 3, None], ids=["edges", "ties", "plain"])
@pytest.mark.parametrize("n, seed", SIZES)
def test_calibration_is_the_same_as_before_issue_17(n, seed, decimals, bins):
    y, prob = _frames(n, seed, decimals=decimals)
    _same(calibration(y, prob, bins=bins), _calibration_before_issue_17(y, prob, bins=bins))


@pytest.mark.parametrize("y, prob", [([], []), ([1, 1], [-0.5, 1.5]), ([0, 1, 1], [0.1, np.nan, 0.95]),
                                     ([1, 0, 1], [1.0, 0.0, 1.0]), ([1, 0, 1], [0.3, 0.3, 0.3])],
                         ids=["empty", "out-of-range-clipped", "nan", "certain", "one-value"])
def test_calibration_edge_cases_are_the_same_as_before_issue_17(y, prob):
    _same(calibration(y, prob), _calibration_before_issue_17(y, prob))


def test_calibration_of_nan_probabilities_counts_them_in_the_last_bin():
    c = calibration([0, 1, 1], [0.1, np.nan, 0.95])
    assert c["count"] == [0, 1, 0, 0, 0, 0, 0, 0, 0, 2] and np.isnan(c["ece"]) and np.isnan(c["mean_predicted"][9])


def test_calibration_of_labels_and_probabilities_of_different_lengths_fails():
    with pytest.raises(ValueError, match="differ in shape"):
        calibration([0, 1, 1], [0.2, 0.9])
    with pytest.raises(IndexError):  # the earlier implementation failed too
        _calibration_before_issue_17([0, 1, 1], [0.2, 0.9])
