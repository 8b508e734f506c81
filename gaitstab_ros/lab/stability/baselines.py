"""The paper's baselines (Sec. V-B): the rule-based method and an RBF-kernel SVM.

(The plain LSTM baseline is ``ModelConfig(arch="lstm", hidden=256, layers=1)`` in ``model.py``.)

Rule-based: the ground truth's own biomechanical rule applied to *estimated* inputs. The laser sees the
tibiae at scan height, not the feet, so the feet are placed from the tibia points by offsets learnt on the
training subjects (the statistics "of the BoS size and position w.r.t. the users' tibia" of the paper);
the BoS follows the estimated phase, and the labelling thresholds are those of the ground truth. It gives
labels only — no probabilities, hence no AUC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.gait.margins import (LabelThresholds, base_of_support_batch, label_frames,
                                            signed_distance_batch)


@dataclass(frozen=True)
class TibiaFootOffsets:
    """Mean foot-centre position relative to the tibia point at scan height, per side [m] (base_link)."""

    left: tuple[float, float] = (0.0, 0.0)
    right: tuple[float, float] = (0.0, 0.0)

    @staticmethod
    def fit(left_tibia, right_tibia, left_foot, right_foot) -> "TibiaFootOffsets":
        """Fit from aligned training arrays (n, 2); frames with any NaN are skipped."""
        def mean_offset(t, f):
            d = np.asarray(f, float) - np.asarray(t, float)
            ok = np.all(np.isfinite(d), axis=1)
            if not ok.any():
                raise ValueError("no finite tibia/foot pairs to fit offsets from")
            return tuple(float(v) for v in np.median(d[ok], axis=0))

        return TibiaFootOffsets(mean_offset(left_tibia, left_foot), mean_offset(right_tibia, right_foot))


def margins_from_inputs(com_xy, left_xy, right_xy, phase, foot_length: float, foot_width: float,
                        offsets: TibiaFootOffsets = TibiaFootOffsets(), left_heading=None,
                        right_heading=None) -> np.ndarray:
    """Signed CoM–BoS distance per frame [m] from per-frame arrays; NaN where an input is not finite."""
    com = np.asarray(com_xy, float)
    lf = np.asarray(left_xy, float) + np.asarray(offsets.left)
    rf = np.asarray(right_xy, float) + np.asarray(offsets.right)
    phase = np.asarray(phase)
    ok = np.all(np.isfinite(com), 1) & np.all(np.isfinite(lf), 1) & np.all(np.isfinite(rf), 1)
    ok &= np.isin(phase, (0, 1, 2, 3))
    out = np.full(len(com), np.nan)
    if ok.any():
        lh = None if left_heading is None else np.asarray(left_heading, float)[ok]
        rh = None if right_heading is None else np.asarray(right_heading, float)[ok]
        polys = base_of_support_batch(phase[ok], lf[ok], rf[ok], foot_length, foot_width, lh, rh)
        out[ok] = signed_distance_batch(com[ok], polys)
    return out


def rule_based_labels(com_xy, left_xy, right_xy, phase, foot_length: float, foot_width: float,
                      offsets: TibiaFootOffsets = TibiaFootOffsets(),
                      thresholds: LabelThresholds = LabelThresholds(), **headings) -> np.ndarray:
    """Safe (0) / Fall Risk (1) per frame by the ground truth's rule on the given inputs."""
    m = margins_from_inputs(com_xy, left_xy, right_xy, phase, foot_length, foot_width, offsets, **headings)
    return label_frames(m, phase, thresholds).astype(np.int64)


class SvmBaseline:
    """RBF-kernel SVM on the standardised per-frame features (the LSTM's inputs, one frame at a time)."""

    def __init__(self, C: float = 1.0, gamma: str | float = "scale", max_train: int = 12000, seed: int = 0):
        self.C, self.gamma, self.max_train, self.seed = C, gamma, max_train, seed
        self._svm = None

    def fit(self, x: np.ndarray, y: np.ndarray) -> "SvmBaseline":
        from sklearn.svm import SVC

        x, y = np.asarray(x, np.float64), np.asarray(y, np.int64)
        if len(x) > self.max_train:  # kernel SVMs scale quadratically; a random subset keeps it bounded
            idx = np.random.default_rng(self.seed).choice(len(x), self.max_train, replace=False)
            x, y = x[idx], y[idx]
        self._svm = SVC(C=self.C, kernel="rbf", gamma=self.gamma, random_state=self.seed).fit(x, y)
        return self

    def score(self, x: np.ndarray) -> np.ndarray:
        """Decision values (higher = more Fall Risk), used for the ROC/AUC."""
        return self._svm.decision_function(np.asarray(x, np.float64))

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self._svm.predict(np.asarray(x, np.float64)).astype(np.int64)
