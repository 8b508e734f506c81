"""Scores of a leg tracker's estimates against ground truth (positions in ``base_link``, gait phases).

- **position RMSE** [m]: over the frames where the tracker has a track (status not LOST) and the true leg is
  visible to the laser, both legs pooled; also per leg.
- **phase accuracy**: share of frames whose most probable phase is the true one, over tracked frames and
  over all frames (LOST counts as wrong); the 4x4 confusion matrix (rows true, columns estimated).
- **swap rate**: share of tracked frames in which the estimates fit the truth better with left and right
  exchanged (an identity swap), and the number of swap episodes.
- **track loss**: frames LOST (share) and loss events (a tracked frame followed by a LOST one) per minute.
- **capture** (only with ground truth of other objects: the simulator's busy scene): share of tracked frames
  in which a leg estimate sits on something other than the user — within ``CAPTURE_NEAR`` of another
  person's leg or a furniture leg and farther than ``CAPTURE_FAR`` from its own true leg — and its episodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.legs.estimate import GaitEstimate, TrackStatus

CAPTURE_NEAR = 0.10  # [m] a leg estimate this close to another object's leg sits on it ...
CAPTURE_FAR = 0.20  # [m] ... unless it is also within this of the user's own leg


@dataclass(frozen=True)
class Truth:
    """Ground truth per frame: stamps (T,) [s], leg centres (T, 2) [m], visibility (T,), phase (T,)."""

    stamp: np.ndarray
    left: np.ndarray
    right: np.ndarray
    left_visible: np.ndarray
    right_visible: np.ndarray
    phase: np.ndarray
    others: np.ndarray | None = None  # (T, K, 2) [m] other people's and furniture legs (NaN: absent), if known

    def __len__(self) -> int:
        return len(self.stamp)


def captured(est_legs: np.ndarray, true_legs: np.ndarray, others: np.ndarray, near: float = CAPTURE_NEAR,
             far: float = CAPTURE_FAR) -> np.ndarray:
    """(T, 2) bool: leg estimate ``est_legs`` (T, 2, 2) within ``near`` [m] of one of ``others`` (T, K, 2;
    NaN absent) and farther than ``far`` [m] from its own true leg ``true_legs`` (T, 2, 2)."""
    if others.shape[1] == 0:
        return np.zeros(est_legs.shape[:2], bool)
    d = est_legs[:, :, None, :] - others[:, None, :, :]  # (T, 2, K, 2)
    d_other = np.hypot(d[..., 0], d[..., 1])
    d_other = np.where(np.isnan(d_other), np.inf, d_other).min(axis=2)
    d_user = np.hypot(*(est_legs - true_legs).transpose(2, 0, 1))
    return (d_other <= near) & (d_user > far)


@dataclass(frozen=True)
class EstimateArrays:
    """A run of :class:`GaitEstimate` as arrays."""

    stamp: np.ndarray
    left: np.ndarray
    right: np.ndarray
    phase: np.ndarray
    probabilities: np.ndarray
    status: np.ndarray
    left_visible: np.ndarray
    right_visible: np.ndarray

    @staticmethod
    def from_estimates(est: list[GaitEstimate]) -> "EstimateArrays":
        return EstimateArrays(
            stamp=np.array([e.stamp for e in est], float),
            left=np.array([e.left.position for e in est], float).reshape(-1, 2),
            right=np.array([e.right.position for e in est], float).reshape(-1, 2),
            phase=np.array([int(e.phase) for e in est], int),
            probabilities=np.array([e.phase_probabilities for e in est], float).reshape(-1, 4),
            status=np.array([int(e.status) for e in est], int),
            left_visible=np.array([e.left.visible for e in est], bool),
            right_visible=np.array([e.right.visible for e in est], bool))


def _episodes(flag: np.ndarray) -> int:
    """Number of runs of True in a boolean series."""
    f = np.asarray(flag, bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if len(f) and f[0] else 0))


def score(est: EstimateArrays, truth: Truth) -> dict:
    """All metrics of one run (frames aligned one to one); JSON-ready."""
    n = len(truth)
    assert len(est.stamp) == n, "one estimate per ground-truth frame"
    tracked = est.status != TrackStatus.LOST
    dl = np.hypot(*(est.left - truth.left).T)
    dr = np.hypot(*(est.right - truth.right).T)
    ml, mr = tracked & truth.left_visible, tracked & truth.right_visible
    sq = np.concatenate([dl[ml] ** 2, dr[mr] ** 2])
    rmse = float(np.sqrt(sq.mean())) if sq.size else float("nan")
    cross = np.hypot(*(est.left - truth.right).T) + np.hypot(*(est.right - truth.left).T)
    both = tracked & truth.left_visible & truth.right_visible
    swapped = both & (cross < dl + dr)
    conf = np.zeros((4, 4), int)
    np.add.at(conf, (truth.phase[tracked].astype(int), est.phase[tracked]), 1)
    correct = (est.phase == truth.phase) & tracked
    duration = float(truth.stamp[-1] - truth.stamp[0]) if n > 1 else 0.0
    losses = int(np.count_nonzero(tracked[:-1] & ~tracked[1:])) if n > 1 else 0
    per_phase = {int(k): float(conf[k, k] / conf[k].sum()) if conf[k].sum() else float("nan") for k in range(4)}
    extra = {}
    if truth.others is not None:
        cap = captured(np.stack([est.left, est.right], 1), np.stack([truth.left, truth.right], 1),
                       truth.others).any(axis=1) & tracked
        extra = {"captured_fraction": float(cap[tracked].mean()) if tracked.any() else float("nan"),
                 "capture_episodes": _episodes(cap)}
    return extra | {
        "frames": n,
        "duration_s": duration,
        "tracked_fraction": float(tracked.mean()) if n else 0.0,
        "rmse_m": rmse,
        "rmse_left_m": float(np.sqrt(np.mean(dl[ml] ** 2))) if ml.any() else float("nan"),
        "rmse_right_m": float(np.sqrt(np.mean(dr[mr] ** 2))) if mr.any() else float("nan"),
        "phase_accuracy_tracked": float(correct[tracked].mean()) if tracked.any() else float("nan"),
        "phase_accuracy_all": float(correct.mean()) if n else float("nan"),
        "phase_recall": per_phase,
        "confusion": conf.tolist(),
        "swap_fraction": float(swapped[both].mean()) if both.any() else float("nan"),
        "swap_episodes": _episodes(swapped),
        "lost_fraction": float((~tracked).mean()) if n else 0.0,
        "loss_events": losses,
        "losses_per_min": float(losses / duration * 60.0) if duration > 0 else float("nan"),
    }


def pool(scores: list[dict]) -> dict:
    """Frame-weighted summary over several runs (RMSE pooled over squared errors, confusion summed)."""
    frames = np.array([s["frames"] for s in scores], float)
    conf = np.sum([np.array(s["confusion"]) for s in scores], axis=0)
    tracked = np.array([s["tracked_fraction"] for s in scores]) * frames
    dur = sum(s["duration_s"] for s in scores)
    losses = sum(s["loss_events"] for s in scores)

    def wmean(key, w):
        v = np.array([s[key] for s in scores], float)
        ok = np.isfinite(v) & (w > 0)
        return float(np.sum(v[ok] * w[ok]) / np.sum(w[ok])) if ok.any() else float("nan")

    rm = np.array([s["rmse_m"] for s in scores], float)
    ok = np.isfinite(rm)
    return {
        "runs": len(scores),
        "frames": int(frames.sum()),
        "duration_s": dur,
        "tracked_fraction": float(tracked.sum() / frames.sum()) if frames.sum() else 0.0,
        "rmse_m": float(np.sqrt(np.sum(rm[ok] ** 2 * tracked[ok]) / np.sum(tracked[ok]))) if ok.any() else float("nan"),
        "phase_accuracy_tracked": float(np.trace(conf) / conf.sum()) if conf.sum() else float("nan"),
        "phase_accuracy_all": float(np.trace(conf) / frames.sum()) if frames.sum() else float("nan"),
        "phase_recall": {k: float(conf[k, k] / conf[k].sum()) if conf[k].sum() else float("nan") for k in range(4)},
        "confusion": conf.tolist(),
        "swap_fraction": wmean("swap_fraction", tracked),
        "swap_episodes": int(sum(s["swap_episodes"] for s in scores)),
        "lost_fraction": float(1.0 - tracked.sum() / frames.sum()) if frames.sum() else 0.0,
        "loss_events": int(losses),
        "losses_per_min": float(losses / dur * 60.0) if dur > 0 else float("nan"),
    } | _pool_capture(scores, tracked)


def _pool_capture(scores: list[dict], tracked: np.ndarray) -> dict:
    """Capture figures pooled over the runs that have them (tracked-frame weighted), or nothing."""
    have = np.array(["captured_fraction" in s for s in scores])
    if not have.any():
        return {}
    v = np.array([s.get("captured_fraction", np.nan) for s in scores], float)
    ok = have & np.isfinite(v) & (tracked > 0)
    return {"captured_fraction": float(np.sum(v[ok] * tracked[ok]) / np.sum(tracked[ok])) if ok.any() else float("nan"),
            "capture_episodes": int(sum(s.get("capture_episodes", 0) for s in scores)),
            "runs_with_others": int(have.sum())}
