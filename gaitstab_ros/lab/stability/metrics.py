"""Frame, episode and calibration metrics of a Safe / Fall Risk predictor.

Frame metrics follow the paper (precision, recall, F-score, accuracy of the Fall Risk class; AUC of the
ROC). Beyond the paper, because a controller acts on alarms, not frames: per-episode recall, the delay
from an episode's onset to the first alarm, false alarms per minute of Safe walking, and calibration
(reliability curve, expected calibration error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.gait.margins import episodes


def confusion(y_true, y_pred) -> tuple[int, int, int, int]:
    """(tp, fp, fn, tn) with Fall Risk (1) as the positive class."""
    t = np.asarray(y_true).astype(bool)
    p = np.asarray(y_pred).astype(bool)
    return int(np.sum(t & p)), int(np.sum(~t & p)), int(np.sum(t & ~p)), int(np.sum(~t & ~p))


def frame_metrics(y_true, y_pred) -> dict[str, float]:
    tp, fp, fn, tn = confusion(y_true, y_pred)
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    n = tp + fp + fn + tn
    return {"precision": precision, "recall": recall, "f_score": f, "accuracy": (tp + tn) / n if n else 0.0}


def roc_curve(y_true, score) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """False-positive rates, true-positive rates and thresholds (descending), ties handled as sklearn."""
    y = np.asarray(y_true).astype(bool)
    s = np.asarray(score, dtype=np.float64)
    order = np.argsort(-s, kind="mergesort")
    s, y = s[order], y[order]
    distinct = np.r_[np.nonzero(np.diff(s))[0], y.size - 1]
    tps = np.cumsum(y)[distinct]
    fps = (1 + distinct) - tps
    P, N = y.sum(), (~y).sum()
    tpr = np.r_[0.0, tps / P] if P else np.full(tps.size + 1, np.nan)
    fpr = np.r_[0.0, fps / N] if N else np.full(fps.size + 1, np.nan)
    return fpr, tpr, np.r_[np.inf, s[distinct]]


def auc(y_true, score) -> float:
    """Area under the ROC curve (trapezoidal); NaN when only one class is present."""
    y = np.asarray(y_true).astype(bool)
    if y.all() or not y.any():
        return float("nan")
    fpr, tpr, _ = roc_curve(y, score)
    return float(np.trapezoid(tpr, fpr))


def _bin_index(p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``np.clip(np.digitize(p, edges[1:-1]), 0, bins - 1)`` for ``p`` in [0, 1] or NaN: the number of inner
    edges at or below ``p`` (NaN: past every edge), counted with one comparison per edge instead of
    digitize's binary search (several times faster for the usual 10 bins), as the smallest unsigned type."""
    inner = edges[1:-1]
    if len(inner) > 32:
        return np.clip(np.digitize(p, inner), 0, len(inner))
    k = np.zeros(p.shape, np.uint8)
    for e in inner:
        k += p >= e
    k[np.isnan(p)] = len(inner)
    return k


def calibration(y_true, prob, bins: int = 10) -> dict:
    """Reliability curve (mean predicted vs observed frequency per equal-width bin) and ECE.

    Bin ``b`` holds ``edges[b] <= p < edges[b + 1]`` (as ``np.digitize``; the last bin also 1.0): a probability
    on an inner edge goes to the bin above it, where ``sklearn.calibration.calibration_curve`` puts it in the
    one below. Probabilities are clipped to [0, 1]; a NaN one counts in the last bin and makes that bin's mean
    and the ECE NaN. Empty bins have NaN means and count 0.
    """
    y = np.asarray(y_true, dtype=np.float64)
    p = np.clip(np.asarray(prob, dtype=np.float64), 0.0, 1.0)
    if y.shape != p.shape:
        raise ValueError(f"y_true and prob differ in shape: {y.shape} and {p.shape}")
    edges = np.linspace(0.0, 1.0, bins + 1)
    idx = _bin_index(p, edges)
    # the frames grouped by bin, each bin's in their original order (a stable sort): each bin's means are
    # np.mean over the same numbers in the same order as over ``p[idx == b]``, the same bits in one pass
    # instead of a mask per bin
    counts = np.bincount(idx, minlength=bins)
    order = np.argsort(idx if idx.dtype == np.uint8 else idx.astype(np.uint16 if bins <= 1 << 16 else np.intp),
                       kind="stable")  # a radix sort for 8 and 16 bit
    ps, ys = p[order], y[order]
    starts = np.r_[0, np.cumsum(counts)]
    n = max(len(y), 1)
    mean_p, freq, count = [], [], []
    ece = 0.0
    for b in range(bins):
        k = int(counts[b])
        count.append(k)
        if k:
            mp, fy = ps[starts[b]:starts[b + 1]].mean(), ys[starts[b]:starts[b + 1]].mean()
            mean_p.append(float(mp))
            freq.append(float(fy))
            ece += k / n * abs(mp - fy)
        else:
            mean_p.append(float("nan"))
            freq.append(float("nan"))
    return {"ece": float(ece), "bin_edges": edges.tolist(), "mean_predicted": mean_p, "observed": freq,
            "count": count}


@dataclass(frozen=True)
class EpisodeMetrics:
    episodes: int  # ground-truth Fall Risk episodes
    detected: int  # of those, with at least one alarm frame inside [onset, end + tolerance)
    mean_delay_s: float  # onset → first alarm, over detected episodes
    median_delay_s: float
    false_alarms: int  # alarm episodes that overlap no true episode (± tolerance)
    safe_minutes: float
    false_alarms_per_min: float

    @property
    def recall(self) -> float:
        return self.detected / self.episodes if self.episodes else float("nan")

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["episode_recall"] = self.recall
        return d


def episode_metrics(y_true, y_pred, dt: float, tolerance_s: float = 0.5) -> EpisodeMetrics:
    """Event-level scores at frame period ``dt`` [s]: episodes are maximal runs of Fall Risk frames."""
    y_true = np.asarray(y_true).astype(int)
    y_pred = np.asarray(y_pred).astype(int)
    tol = int(round(tolerance_s / dt))
    true_eps = episodes(y_true)
    alarm_eps = episodes(y_pred)
    delays = []
    for a, b in true_eps:
        hit = np.nonzero(y_pred[a: min(b + tol, len(y_pred))])[0]
        if hit.size:
            delays.append(hit[0] * dt)
    false = 0
    for a, b in alarm_eps:
        lo, hi = max(a - tol, 0), min(b + tol, len(y_true))
        if not y_true[lo:hi].any():
            false += 1
    safe_min = float(np.sum(y_true == 0) * dt / 60.0)
    return EpisodeMetrics(
        episodes=len(true_eps), detected=len(delays),
        mean_delay_s=float(np.mean(delays)) if delays else float("nan"),
        median_delay_s=float(np.median(delays)) if delays else float("nan"),
        false_alarms=false, safe_minutes=safe_min,
        false_alarms_per_min=false / safe_min if safe_min > 0 else float("nan"))


def all_metrics(y_true, prob=None, y_pred=None, *, dt: float, threshold: float = 0.5) -> dict:
    """Everything at once; ``prob`` gives AUC and calibration, ``y_pred`` defaults to prob ≥ threshold."""
    if y_pred is None:
        if prob is None:
            raise ValueError("need prob or y_pred")
        y_pred = (np.asarray(prob) >= threshold).astype(int)
    out = frame_metrics(y_true, y_pred)
    out["auc"] = auc(y_true, prob) if prob is not None else float("nan")
    out.update({f"episode_{k}" if not k.startswith("episode") else k: v
                for k, v in episode_metrics(y_true, y_pred, dt).to_dict().items()})
    if prob is not None:
        out["ece"] = calibration(y_true, prob)["ece"]
    return out
