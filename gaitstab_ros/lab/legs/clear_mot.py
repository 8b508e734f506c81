"""CLEAR-MOT scores of tracked persons against true person positions (Bernardin & Stiefelhagen 2008), as the
angusleigh/leg_tracker benchmarks report them, plus the single-user figures this project uses.

Positions are 2-D points [m] in one frame; ids are any hashable values. Per frame (:meth:`ClearMot.update`):

1. a true person matched in the previous frame keeps its hypothesis if that hypothesis is still there and within
   ``threshold`` [m] (CLEAR-MOT's continuity rule);
2. the rest are matched by Munkres (``scipy.optimize.linear_sum_assignment``) on the Euclidean distance, pairs
   farther than ``threshold`` forbidden: the most matches, and among those the least total distance;
3. an **id switch** is a true person matched to another hypothesis id than the one it was last matched to
   (counted once, when it happens); an unmatched true person is a **miss**, an unmatched hypothesis a
   **false positive**.

``MOTA = 1 - (misses + false positives + id switches) / true persons`` (summed over frames),
``MOTP`` = mean distance [m] of the matches.

:func:`proximity_scores` gives the single-user figures: the share of truth frames with the tracked person within
``radius`` [m] of the nearest true person, and the RMSE [m] of that distance. :func:`assign_truth_ids` names
true persons that come without ids (a PoseArray) by following them from frame to frame.

Pure numpy / scipy; no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Hashable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

MATCH_DISTANCE = 0.75  # [m] the leg_tracker benchmarks' CLEAR-MOT threshold
NEAR_DISTANCE = 0.3  # [m] "on the person" for the single-user share


def _points(xy) -> np.ndarray:
    return np.asarray(xy, float).reshape(-1, 2)


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) Euclidean distances [m]."""
    return np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1)) if len(a) and len(b) else \
        np.zeros((len(a), len(b)))


def gated_assignment(dist: np.ndarray, gate: float) -> list[tuple[int, int]]:
    """Row/column pairs of the Munkres assignment of ``dist`` with pairs above ``gate`` forbidden.

    Forbidden pairs cost more than any sum of allowed ones, so the assignment has the most pairs within the
    gate and, among those, the least total distance. Only pairs within ``gate`` are returned."""
    if dist.size == 0:
        return []
    allowed = dist <= gate
    if not allowed.any():
        return []
    big = (float(dist[allowed].sum()) + 1.0) * (min(dist.shape) + 1)
    rows, cols = linear_sum_assignment(np.where(allowed, dist, big))
    return [(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]]


@dataclass(frozen=True)
class FrameEvents:
    """One frame's outcome: matches ``(truth id, hypothesis id, distance [m])``, unmatched ids, switches."""

    matches: list[tuple[Hashable, Hashable, float]]
    misses: list[Hashable]
    false_positives: list[Hashable]
    switches: list[Hashable]  # truth ids whose hypothesis changed in this frame


@dataclass
class ClearMot:
    """Accumulates CLEAR-MOT events frame by frame (see the module docstring); ``threshold`` [m]."""

    threshold: float = MATCH_DISTANCE
    frames: int = 0
    objects: int = 0  # true persons, summed over frames
    hypotheses: int = 0  # tracked persons, summed over frames
    matches: int = 0
    distance_sum: float = 0.0  # [m] over matches
    misses: int = 0
    false_positives: int = 0
    id_switches: int = 0
    _current: dict = field(default_factory=dict)  # truth id -> hypothesis id matched in the previous frame
    _last: dict = field(default_factory=dict)  # truth id -> hypothesis id it was last matched to (ever)

    def update(self, truth_xy, truth_ids: Sequence[Hashable], hyp_xy, hyp_ids: Sequence[Hashable]) -> FrameEvents:
        """Score one frame: true persons (K, 2) with ids, hypotheses (M, 2) with ids, all in one frame [m]."""
        t, h = _points(truth_xy), _points(hyp_xy)
        truth_ids, hyp_ids = list(truth_ids), list(hyp_ids)
        if len(truth_ids) != len(t) or len(hyp_ids) != len(h):
            raise ValueError("one id per position is needed")
        if len(set(truth_ids)) != len(truth_ids) or len(set(hyp_ids)) != len(hyp_ids):
            raise ValueError("ids must be unique within a frame")
        dist = _distances(t, h)
        pairs: list[tuple[int, int]] = []
        t_free, h_free = set(range(len(t))), set(range(len(h)))
        h_index = {hid: j for j, hid in enumerate(hyp_ids)}
        for i, tid in enumerate(truth_ids):  # 1. continuity
            j = h_index.get(self._current.get(tid, object()))
            if j is not None and j in h_free and dist[i, j] <= self.threshold:
                pairs.append((i, j))
                t_free.discard(i)
                h_free.discard(j)
        rows, cols = sorted(t_free), sorted(h_free)  # 2. Munkres on the rest
        for r, c in gated_assignment(dist[np.ix_(rows, cols)], self.threshold):
            pairs.append((rows[r], cols[c]))
            t_free.discard(rows[r])
            h_free.discard(cols[c])
        matches, switches, current = [], [], {}
        for i, j in pairs:  # 3. switches
            tid, hid = truth_ids[i], hyp_ids[j]
            if tid in self._last and self._last[tid] != hid:
                switches.append(tid)
            self._last[tid] = hid
            current[tid] = hid
            matches.append((tid, hid, float(dist[i, j])))
        self._current = current
        ev = FrameEvents(matches, [truth_ids[i] for i in sorted(t_free)], [hyp_ids[j] for j in sorted(h_free)],
                         switches)
        self.frames += 1
        self.objects += len(t)
        self.hypotheses += len(h)
        self.matches += len(matches)
        self.distance_sum += sum(d for _, _, d in matches)
        self.misses += len(ev.misses)
        self.false_positives += len(ev.false_positives)
        self.id_switches += len(switches)
        return ev

    @property
    def mota(self) -> float:
        """1 - (misses + false positives + id switches) / true persons; nan without true persons."""
        if not self.objects:
            return math.nan
        return 1.0 - (self.misses + self.false_positives + self.id_switches) / self.objects

    @property
    def motp(self) -> float:
        """Mean distance [m] of the matches; nan without matches."""
        return self.distance_sum / self.matches if self.matches else math.nan

    def summary(self) -> dict:
        return {"threshold_m": self.threshold, "frames": self.frames, "objects": self.objects,
                "hypotheses": self.hypotheses, "matches": self.matches, "misses": self.misses,
                "false_positives": self.false_positives, "id_switches": self.id_switches,
                "mota": self.mota, "motp_m": self.motp}


def clear_mot(frames, threshold: float = MATCH_DISTANCE) -> dict:
    """CLEAR-MOT summary of ``frames``: an iterable of ``(truth_xy, truth_ids, hyp_xy, hyp_ids)``."""
    acc = ClearMot(threshold)
    for truth_xy, truth_ids, hyp_xy, hyp_ids in frames:
        acc.update(truth_xy, truth_ids, hyp_xy, hyp_ids)
    return acc.summary()


def proximity_scores(truth: Sequence, person: Sequence, radius: float = NEAR_DISTANCE) -> dict:
    """Single-user figures over frames that have at least one true person.

    ``truth[k]``: true persons (K, 2) [m] of frame k; ``person[k]``: the tracked person (2,) [m] or None.
    ``within``: share of those frames with the tracked person within ``radius`` [m] of the nearest true person
    (an untracked frame counts as not within); ``rmse_m``: RMSE [m] of that distance over the frames where a
    person is tracked; ``tracked``: how many such frames.
    """
    if len(truth) != len(person):
        raise ValueError("truth and person must have one entry per frame")
    d = []
    frames = 0
    for t, p in zip(truth, person):
        t = _points(t)
        if not len(t):
            continue
        frames += 1
        if p is not None:
            d.append(float(_distances(_points(p), t).min()))
    d_ = np.asarray(d, float)
    return {"truth_frames": frames, "tracked": len(d), "radius_m": radius,
            "within": float(np.sum(d_ <= radius) / frames) if frames else math.nan,
            "rmse_m": float(np.sqrt(np.mean(d_ ** 2))) if len(d_) else math.nan}


def assign_truth_ids(frames: Sequence, gate: float = 0.5) -> list[list[int]]:
    """Ids for true persons given without ids: each frame's positions (K, 2) [m] are matched (Munkres, ``gate``
    [m]) to the persons of the last frame that had any; a match keeps its id, the rest get new ones."""
    out: list[list[int]] = []
    prev_xy, prev_ids = np.zeros((0, 2)), []
    next_id = 0
    for xy in frames:
        xy = _points(xy)
        ids = [-1] * len(xy)
        for r, c in gated_assignment(_distances(xy, prev_xy), gate):
            ids[r] = prev_ids[c]
        for k in range(len(ids)):
            if ids[k] < 0:
                ids[k] = next_id
                next_id += 1
        out.append(ids)
        if len(xy):
            prev_xy, prev_ids = xy, ids
    return out
