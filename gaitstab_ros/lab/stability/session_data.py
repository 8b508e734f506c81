"""Per-frame arrays of one simulated session, as the stability experiments consume them.

One row per LRF frame (scan stamp): the *estimated* inputs (what the leg tracker and CoM estimator cores
produced offline, the same code the nodes run) and the *ground truth* (CoM, feet, phase, labels).
Positions in ``base_link`` [m]; stamps in integer ns.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np


@dataclass
class SessionData:
    subject: str
    profile: str
    stamps: np.ndarray  # (n,) int64 [ns]
    features: np.ndarray  # (n, 8) estimated [com x, com y, left x, left y, right x, right y, phase, com age]
    valid: np.ndarray  # (n,) bool: in the predictor's window (legs tracked and seen, CoM initialised)
    com_ok: np.ndarray  # (n,) bool: valid and the CoM within the estimator's prediction horizon (answered)
    labels: np.ndarray  # (n,) int64 ground truth (0 Safe, 1 Fall Risk)
    gt_phase: np.ndarray  # (n,) int64
    gt_com: np.ndarray  # (n, 2)
    gt_com_vel: np.ndarray  # (n, 2) [m/s]
    gt_legs: np.ndarray  # (n, 4) shanks at scan height: left x, y, right x, y
    gt_feet: np.ndarray  # (n, 4) foot centres: left x, y, right x, y
    gt_heading: np.ndarray  # (n, 2) foot headings [rad]
    gt_margin: np.ndarray  # (n,) CoM-BoS signed distance [m]
    foot_length: float
    foot_width: float
    com_height: float  # [m], the pendulum length of the XCoM
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.stamps)

    @property
    def dt(self) -> float:
        """Median frame period [s]."""
        return float(np.median(np.diff(self.stamps)) * 1e-9) if self.n > 1 else 0.0

    def slice(self, sl: slice) -> "SessionData":
        kw = {}
        for f in fields(self):
            v = getattr(self, f.name)
            kw[f.name] = v[sl] if isinstance(v, np.ndarray) else v
        return SessionData(**kw)

    def save(self, path: Path) -> None:
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}
        scalars = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in arrays}
        import json

        np.savez_compressed(path, __scalars__=np.array(json.dumps(scalars)), **arrays)

    @staticmethod
    def load(path: Path) -> "SessionData":
        import json

        with np.load(path, allow_pickle=False) as z:
            scalars = json.loads(str(z["__scalars__"]))
            arrays = {k: z[k] for k in z.files if k != "__scalars__"}
        return SessionData(**scalars, **arrays)


def valid_runs(valid: np.ndarray, min_length: int = 1) -> list[tuple[int, int]]:
    """Maximal runs [a, b) of True in ``valid`` at least ``min_length`` long."""
    v = np.concatenate([[False], np.asarray(valid, bool), [False]])
    edges = np.flatnonzero(np.diff(v.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_length]
