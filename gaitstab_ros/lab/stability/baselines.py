"""The paper's baselines (Sec. V-B): the rule-based method and an RBF-kernel SVM.

(The plain LSTM baseline is ``ModelConfig(arch="lstm", hidden=256, layers=1)`` in ``model.py``.)

Rule-based: the ground truth's own biomechanical rule applied to *estimated* inputs. The laser sees the
tibiae at scan height, not the feet, so the feet are placed from the tibia points by offsets learnt on the
training subjects (the statistics "of the BoS size and position w.r.t. the users' tibia" of the paper);
the BoS follows the estimated phase, and the labelling thresholds are those of the ground truth. It gives
labels only — no probabilities, hence no AUC.
"""

from __future__ import annotations

import numpy as np

from gaitstab_ros.stability.estimated_bos import TibiaFootOffsets, margins_from_inputs
from gaitstab_ros.gait.margins import LabelThresholds, label_frames

from gaitstab_ros.stability.features import BosModel

__all__ = ["SvmBaseline", "TibiaFootOffsets", "fit_bos_model", "margins_from_inputs", "rule_based_labels"]


def fit_bos_model(sessions, thresholds: LabelThresholds = LabelThresholds()) -> BosModel:
    """The estimated-BoS geometry of training ``sessions`` (``SessionData``): tibia-to-foot offsets from their
    ground-truth shanks and feet, mean foot size, and the labelling thresholds. Used by the rule-based
    baseline and, as ``bos_excess``, by the networks' inputs."""
    tib_l = np.concatenate([s.gt_legs[:, :2] for s in sessions])
    tib_r = np.concatenate([s.gt_legs[:, 2:] for s in sessions])
    foot_l = np.concatenate([s.gt_feet[:, :2] for s in sessions])
    foot_r = np.concatenate([s.gt_feet[:, 2:] for s in sessions])
    return BosModel.fit(TibiaFootOffsets.fit(tib_l, tib_r, foot_l, foot_r),
                        float(np.mean([s.foot_length for s in sessions])),
                        float(np.mean([s.foot_width for s in sessions])), thresholds)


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
