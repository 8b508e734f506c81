"""Per-frame features of the stability predictor and their standardisation (Chalvatzaki et al. 2019, III-C).

Raw row (what the node builds from one gait_state + com_state pair, and what datasets store),
``RAW_FEATURES``: [CoM x, CoM y, left x, left y, right x, right y, phase, CoM age], positions in ``base_link``
[m], phase the GaitPhase integer (0..3) as the paper feeds it. Beyond the paper, the CoM age: the time since
the CoM estimator last fused a camera detection [s], capped at ``COM_AGE_CAP``, so that the network knows when
the CoM is a UKF prediction through a camera gap and how old it is (issue 14: frames in camera gaps are kept,
not dropped).

Network inputs, ``FEATURES``: the raw row and one derived input, ``bos_excess`` [m]: the signed distance of
the estimated CoM to the base of support that the estimated legs and phase give (``stability.estimated_bos``:
feet placed from the tibia points by offsets learnt on the training subjects), minus the labelling rule's
limit for that phase (``margins.LabelThresholds``), clipped to ±``BOS_EXCESS_CAP``. It is the rule-based
baseline's decision variable (below 0: the rule says Fall Risk). The paper's network must find the CoM–BoS
geometry, whose BoS changes shape with the phase, from the seven coordinates by itself; given the margin, the
network ranks the frames of the leave-one-subject-out benchmark far better (docs/results.md, issue 14).

:class:`Standardizer` maps raw rows to standardised network inputs: it derives ``bos_excess`` with its
:class:`BosModel`, then subtracts the mean and divides by the std. The BoS model and the statistics come from
the training subjects only and travel with the model (its card).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gaitstab_ros.stability.estimated_bos import TibiaFootOffsets, margin_one, margins_from_inputs
from gaitstab_ros.gait.margins import LabelThresholds, is_double_support

RAW_FEATURES: tuple[str, ...] = ("com_x", "com_y", "left_x", "left_y", "right_x", "right_y", "phase", "com_age")
N_RAW = len(RAW_FEATURES)
FEATURES: tuple[str, ...] = RAW_FEATURES + ("bos_excess",)  # the network's inputs
N_FEATURES = len(FEATURES)
COM_AGE_CAP = 1.0  # [s] older CoM predictions all look alike to the network (the UKF error keeps growing)
BOS_EXCESS_CAP = 0.5  # [m] beyond half a metre either way the margin says nothing more (and outliers stay bounded)
_CX, _LX, _RX, _PH = 0, 2, 4, RAW_FEATURES.index("phase")


def _raw_rows(raw) -> np.ndarray:
    raw = np.asarray(raw, dtype=np.float64)
    if raw.ndim not in (1, 2) or raw.shape[-1] != N_RAW:
        raise ValueError(f"raw feature rows must have {N_RAW} columns {list(RAW_FEATURES)}, got shape {raw.shape}")
    return raw.reshape(-1, N_RAW)


def _finite_pair(v, name: str) -> tuple[float, float]:
    t = tuple(float(x) for x in v)
    if len(t) != 2 or not all(np.isfinite(t)):
        raise ValueError(f"BoS model: {name} must be two finite numbers, got {v!r}")
    return t


@dataclass(frozen=True)
class BosModel:
    """How the ``bos_excess`` input places the base of support from the estimated tibia points.

    ``left_offset`` / ``right_offset``: foot centre minus tibia point [m] (``TibiaFootOffsets``);
    ``foot_length`` / ``foot_width`` [m]; ``double_support`` / ``single_support``: the labelling rule's limits
    on the signed distance [m] (``LabelThresholds``). ``enabled`` False makes the input a constant 0 (the
    ablation without it; the layout stays the same).
    """

    left_offset: tuple[float, float] = (0.0, 0.0)
    right_offset: tuple[float, float] = (0.0, 0.0)
    foot_length: float = 0.26
    foot_width: float = 0.10
    double_support: float = LabelThresholds().double_support
    single_support: float = LabelThresholds().single_support
    enabled: bool = True

    def __post_init__(self):
        object.__setattr__(self, "left_offset", _finite_pair(self.left_offset, "left_offset"))
        object.__setattr__(self, "right_offset", _finite_pair(self.right_offset, "right_offset"))
        for name in ("foot_length", "foot_width"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and 0.0 < v < 1.0):
                raise ValueError(f"BoS model: {name} must be in (0, 1) m, got {v!r}")
        for name in ("double_support", "single_support"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and abs(v) < 1.0):
                raise ValueError(f"BoS model: {name} must be a finite limit under 1 m, got {v!r}")
        # made once: the node's per-frame path uses it (not a field: equality and the card are the offsets')
        object.__setattr__(self, "_offsets", TibiaFootOffsets(self.left_offset, self.right_offset))

    @staticmethod
    def fit(offsets: TibiaFootOffsets, foot_length: float, foot_width: float,
            thresholds: LabelThresholds = LabelThresholds()) -> "BosModel":
        return BosModel(tuple(offsets.left), tuple(offsets.right), float(foot_length), float(foot_width),
                        float(thresholds.double_support), float(thresholds.single_support))

    def excess(self, raw: np.ndarray) -> np.ndarray:
        """``bos_excess`` [m] of raw rows (n, N_RAW); NaN where the row's positions or phase are not valid."""
        raw = _raw_rows(raw)
        if not self.enabled:
            return np.zeros(len(raw))
        if len(raw) == 1:  # the node's per-frame call
            return np.array([self._excess_one(raw[0])])
        ph = raw[:, _PH]
        phase = np.where(np.isfinite(ph), np.rint(np.nan_to_num(ph, nan=-1.0)), -1).astype(np.int64)
        m = margins_from_inputs(raw[:, _CX:_CX + 2], raw[:, _LX:_LX + 2], raw[:, _RX:_RX + 2], phase,
                                self.foot_length, self.foot_width, self._offsets)
        limit = np.where(is_double_support(phase), self.double_support, self.single_support)
        return np.clip(m - limit, -BOS_EXCESS_CAP, BOS_EXCESS_CAP)  # NaN stays NaN

    def _excess_one(self, row: np.ndarray) -> float:
        ph = row[_PH]
        phase = int(round(ph)) if math.isfinite(ph) else -1
        m = margin_one(row[_CX:_CX + 2], row[_LX:_LX + 2], row[_RX:_RX + 2], phase, self.foot_length,
                       self.foot_width, self._offsets)
        limit = self.double_support if phase in (0, 2) else self.single_support
        return min(max(m - limit, -BOS_EXCESS_CAP), BOS_EXCESS_CAP) if math.isfinite(m) else math.nan

    def inputs(self, raw: np.ndarray) -> np.ndarray:
        """Raw rows (n, N_RAW) → unstandardised network inputs (n, N_FEATURES)."""
        raw = _raw_rows(raw)
        return np.column_stack([raw, self.excess(raw)])

    def to_dict(self) -> dict:
        return {"left_offset": list(self.left_offset), "right_offset": list(self.right_offset),
                "foot_length": self.foot_length, "foot_width": self.foot_width,
                "double_support": self.double_support, "single_support": self.single_support,
                "enabled": self.enabled}

    @staticmethod
    def from_dict(d: dict) -> "BosModel":
        keys = {"left_offset", "right_offset", "foot_length", "foot_width", "double_support", "single_support",
                "enabled"}
        if not isinstance(d, dict) or set(d) != keys:
            raise ValueError(f"BoS model must have exactly the keys {sorted(keys)}, got "
                             f"{sorted(d) if isinstance(d, dict) else d!r}")
        if not isinstance(d["enabled"], bool):
            raise ValueError("BoS model: enabled must be true or false")
        return BosModel(**{k: (tuple(v) if k.endswith("offset") else v) for k, v in d.items()})


@dataclass(frozen=True)
class Standardizer:
    """Raw rows → standardised network inputs: ``bos`` derives ``bos_excess``, then x' = (x - mean) / std per
    input; ``std`` is floored so a constant input stays finite."""

    mean: np.ndarray
    std: np.ndarray
    bos: BosModel = field(default_factory=BosModel)

    @staticmethod
    def fit(raw: np.ndarray, bos: BosModel = BosModel(), min_std: float = 1e-6) -> "Standardizer":
        """Statistics of the inputs that ``bos`` derives from raw rows (n, N_RAW) (finite rows only)."""
        x = bos.inputs(raw)
        x = x[np.all(np.isfinite(x), axis=1)]
        if x.shape[0] < 2:
            raise ValueError("need at least two finite frames to fit a standardiser")
        return Standardizer(x.mean(axis=0), np.maximum(x.std(axis=0), min_std), bos)

    def transform(self, raw: np.ndarray) -> np.ndarray:
        """Raw rows (n, N_RAW) or one row (N_RAW,) → standardised inputs (n, N_FEATURES) / (N_FEATURES,)."""
        raw = np.asarray(raw, dtype=np.float64)
        x = (self.bos.inputs(raw) - self.mean) / self.std
        return (x[0] if raw.ndim == 1 else x).astype(np.float32)

    def to_dict(self) -> dict:
        return {"features": list(FEATURES), "mean": self.mean.tolist(), "std": self.std.tolist(),
                "bos": self.bos.to_dict()}

    @staticmethod
    def from_dict(d: dict) -> "Standardizer":
        if list(d.get("features", [])) != list(FEATURES):
            raise ValueError(f"feature layout {d.get('features')} differs from {list(FEATURES)}")
        mean, std = np.asarray(d["mean"], float), np.asarray(d["std"], float)
        if mean.shape != (N_FEATURES,) or std.shape != (N_FEATURES,) or not (
                np.all(np.isfinite(mean)) and np.all(np.isfinite(std)) and np.all(std > 0)):
            raise ValueError("normalisation statistics have the wrong shape or are not finite/positive")
        if "bos" not in d:
            raise ValueError("normalisation has no BoS model (bos)")
        return Standardizer(mean, std, BosModel.from_dict(d["bos"]))


def capped_age(age) -> np.ndarray | float:
    """The CoM-age feature [s]: ``min(age, COM_AGE_CAP)``; inf (no detection yet) and NaN give the cap."""
    a = np.where(np.isfinite(age), np.minimum(np.maximum(age, 0.0), COM_AGE_CAP), COM_AGE_CAP)
    return float(a) if np.ndim(a) == 0 else a


def feature_vector(com_xy, left_xy, right_xy, phase: int, com_age: float) -> np.ndarray:
    """One raw row (N_RAW,); ``com_age`` [s] since the CoM's last camera detection."""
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
