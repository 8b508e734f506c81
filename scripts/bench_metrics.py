#!/usr/bin/env python3
"""The project's frame metrics (gaitstab_ros/lab/stability/metrics.py) against scikit-learn's, on realistic sizes.

The experiments score 10k-100k frames at a time (a model's test split, a replay). For each size this prints
the median wall time of the project's function and of its scikit-learn counterpart on the same inputs
(labels 0/1 with ~20 % Fall Risk, probabilities with ties), and the largest difference of their results:

* ``confusion`` vs ``sklearn.metrics.confusion_matrix(labels=[0, 1])``;
* ``frame_metrics`` vs ``precision_recall_fscore_support(average="binary", zero_division=0)`` + ``accuracy_score``;
* ``roc_curve`` vs ``sklearn.metrics.roc_curve(drop_intermediate=False)``;
* ``auc`` vs ``sklearn.metrics.roc_auc_score``;
* ``calibration`` vs ``sklearn.calibration.calibration_curve(n_bins=10)`` (no ECE nor counts there: the
  project's function computes those as well, so it is timed against the curve alone).

Usage::

    taskset -c 1 .venv/bin/python scripts/bench_metrics.py [--sizes 10000 100000] [--repeat 15]

Measured (issue 17, the 2-core development VM, ``taskset -c 1``, numpy 2.4.6, scikit-learn 1.9.1, median of
25, load average about 1: other work ran on the machine meanwhile):

=============  =======  ==========  ==========  =========  ===============================================
function       frames   project     sklearn     speed-up   kept
=============  =======  ==========  ==========  =========  ===============================================
confusion       10 000  0.045 ms    2.7 ms      60x        the project's
confusion      100 000  0.24 ms     14 ms       60x
frame_metrics   10 000  0.046 ms    4.8 ms      100x       the project's
frame_metrics  100 000  0.23 ms     21 ms       90x
roc_curve       10 000  0.87 ms     2.0 ms      2.3x       the project's (also ranks NaN scores: sklearn
roc_curve      100 000  12 ms       17 ms       1.4x       raises on them)
auc             10 000  0.91 ms     4.8 ms      5.3x       the project's (NaN for one class, no warning)
auc            100 000  12.4 ms     32.7 ms     2.6x
calibration     10 000  0.31 ms     0.95 ms     3.1x       the project's, rewritten in issue 17 (1.3 ms and
calibration    100 000  4.6 ms      6.7 ms      1.5x       14.5 ms before: one mask per bin), with ECE
=============  =======  ==========  ==========  =========  ===============================================

scikit-learn validates its inputs on every call (``type_of_target``, ``np.unique`` of the labels, finiteness,
``label_binarize`` for the AUC), which costs more than the computation itself at these sizes. The results agree:
counts exactly, rates and thresholds to the bit, the AUC to 1e-16 (scikit-learn drops collinear ROC points
before its trapezoids). The calibration curves differ (max |diff| 2-3e-3 here) only because the probabilities
here are rounded to 3 decimals and some lie on a bin edge: the project's bins are ``[lo, hi)``
(``np.digitize``), scikit-learn's ``(lo, hi]`` (``np.searchsorted``); off the edges they agree to 1e-15. So
scikit-learn is the tests' oracle (tests/unit/test_stability_metrics.py), not the implementation.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gaitstab_ros.lab.stability import metrics as own  # noqa: E402


def _median_ms(fn, repeat: int) -> float:
    fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def _inputs(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    y = (rng.random(n) < 0.2).astype(int)  # ~20 % Fall Risk frames
    prob = np.clip(np.round(rng.beta(2, 5, n) + 0.35 * y, 3), 0.0, 1.0)  # ties, as a model's rounded output
    pred = (prob >= 0.5).astype(int)
    return y, prob, pred


def _max_diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def bench(n: int, repeat: int) -> list[tuple[str, float, float, float]]:
    from sklearn import metrics as skm
    from sklearn.calibration import calibration_curve

    y, prob, pred = _inputs(n)

    def sk_confusion():
        tn, fp, fn, tp = skm.confusion_matrix(y, pred, labels=[0, 1]).ravel()
        return int(tp), int(fp), int(fn), int(tn)

    def sk_frame():
        p, r, f, _ = skm.precision_recall_fscore_support(y, pred, average="binary", zero_division=0)
        return {"precision": p, "recall": r, "f_score": f, "accuracy": skm.accuracy_score(y, pred)}

    def own_cal():
        c = own.calibration(y, prob)
        m = np.asarray(c["count"]) > 0
        return np.asarray(c["observed"])[m], np.asarray(c["mean_predicted"])[m]

    frame_keys = ("precision", "recall", "f_score", "accuracy")
    cases = [
        ("confusion", lambda: own.confusion(y, pred), sk_confusion, lambda a, b: _max_diff(a, b)),
        ("frame_metrics", lambda: own.frame_metrics(y, pred), sk_frame,
         lambda a, b: _max_diff([a[k] for k in frame_keys], [b[k] for k in frame_keys])),
        ("roc_curve", lambda: own.roc_curve(y, prob), lambda: skm.roc_curve(y, prob, drop_intermediate=False),
         lambda a, b: max(_max_diff(a[0], b[0]), _max_diff(a[1], b[1]), _max_diff(a[2][1:], b[2][1:]))),
        ("auc", lambda: own.auc(y, prob), lambda: skm.roc_auc_score(y, prob), _max_diff),
        ("calibration", own_cal, lambda: calibration_curve(y, prob, n_bins=10),
         lambda a, b: max(_max_diff(a[0], b[0]), _max_diff(a[1], b[1]))),
    ]
    rows = []
    for name, mine, theirs, diff in cases:
        rows.append((name, _median_ms(mine, repeat), _median_ms(theirs, repeat), diff(mine(), theirs())))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}; median of {args.repeat}")
    print(f"{'function':<14} {'frames':>8} {'project [ms]':>13} {'sklearn [ms]':>13} {'speed-up':>9} "
          f"{'max |diff|':>11}")
    for n in args.sizes:
        for name, t_own, t_sk, d in bench(n, args.repeat):
            print(f"{name:<14} {n:>8} {t_own:>13.3f} {t_sk:>13.3f} {t_sk / t_own:>8.1f}x {d:>11.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
