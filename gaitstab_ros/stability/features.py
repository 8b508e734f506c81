"""Per-frame features of the stability predictor and their standardisation (Chalvatzaki et al. 2019, III-C).

p_t = [CoM x, CoM y, left x, left y, right x, right y, phase, CoM age], positions in ``base_link`` [m], phase
the GaitPhase integer (0..3) as the paper feeds it. Beyond the paper, the CoM age: the time since the CoM
estimator last fused a camera detection [s], capped at ``COM_AGE_CAP``, so that the network knows when the
CoM is a UKF prediction through a camera gap and how old it is (issue 14: frames in camera gaps are kept, not
dropped). Standardisation (zero mean, unit variance) uses statistics from the training subjects only and
travels with the model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEATURES: tuple[str, ...] = ("com_x", "com_y", "left_x", "left_y", "right_x", "right_y", "phase", "com_age")
COM_AGE_CAP = 1.0  # [s] older CoM predictions all look alike to the network (the UKF error keeps growing)
N_FEATURES = len(FEATURES)


@dataclass(frozen=True)
class Standardizer:
    """x' = (x - mean) / std per feature; ``std`` is floored so a constant feature stays finite."""

    mean: np.ndarray
    std: np.ndarray

    @staticmethod
    def fit(x: np.ndarray, min_std: float = 1e-6) -> "Standardizer":
        x = np.asarray(x, dtype=np.float64).reshape(-1, N_FEATURES)
        if x.shape[0] < 2:
            raise ValueError("need at least two frames to fit a standardiser")
        return Standardizer(x.mean(axis=0), np.maximum(x.std(axis=0), min_std))

    def transform(self, x: np.ndarray) -> np.ndarray:
        return ((np.asarray(x, dtype=np.float64) - self.mean) / self.std).astype(np.float32)

    def to_dict(self) -> dict:
        return {"features": list(FEATURES), "mean": self.mean.tolist(), "std": self.std.tolist()}

    @staticmethod
    def from_dict(d: dict) -> "Standardizer":
        if list(d.get("features", [])) != list(FEATURES):
            raise ValueError(f"feature layout {d.get('features')} differs from {list(FEATURES)}")
        mean, std = np.asarray(d["mean"], float), np.asarray(d["std"], float)
        if mean.shape != (N_FEATURES,) or std.shape != (N_FEATURES,) or not (
                np.all(np.isfinite(mean)) and np.all(np.isfinite(std)) and np.all(std > 0)):
            raise ValueError("normalisation statistics have the wrong shape or are not finite/positive")
        return Standardizer(mean, std)


def capped_age(age) -> np.ndarray | float:
    """The CoM-age feature [s]: ``min(age, COM_AGE_CAP)``; inf (no detection yet) and NaN give the cap."""
    a = np.where(np.isfinite(age), np.minimum(np.maximum(age, 0.0), COM_AGE_CAP), COM_AGE_CAP)
    return float(a) if np.ndim(a) == 0 else a


def feature_vector(com_xy, left_xy, right_xy, phase: int, com_age: float) -> np.ndarray:
    """One raw (unstandardised) feature row; ``com_age`` [s] since the CoM's last camera detection."""
    return np.array([com_xy[0], com_xy[1], left_xy[0], left_xy[1], right_xy[0], right_xy[1], float(phase),
                     capped_age(com_age)])


IGNORE_LABEL = -100  # label of padded steps: the loss skips them (torch's CrossEntropyLoss ignore_index)


def make_clips(x: np.ndarray, y: np.ndarray, window: int, stride: int,
               min_length: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cut one continuous sequence (n, F) / (n,) into clips (k, window, F) / (k, window).

    Clips start every ``stride`` frames. A sequence shorter than ``window`` but at least ``min_length``
    frames long gives one clip padded at its end (features 0, labels ``IGNORE_LABEL``): the networks are
    causal, so the padding changes none of the real steps' outputs, and the node meets such windows too
    (it decides from ``warmup_frames`` on, before the window is full). Without ``min_length`` (or shorter
    than it) a short sequence gives no clip.
    """
    n = len(x)
    if n < window:
        if min_length is None or n < min_length or n == 0:
            return np.zeros((0, window, x.shape[1]), np.float32), np.zeros((0, window), np.int64)
        cx = np.zeros((1, window, x.shape[1]), np.float32)
        cy = np.full((1, window), IGNORE_LABEL, np.int64)
        cx[0, :n], cy[0, :n] = x, y
        return cx, cy
    starts = np.arange(0, n - window + 1, stride)
    idx = starts[:, None] + np.arange(window)[None, :]
    return x[idx].astype(np.float32), y[idx].astype(np.int64)
