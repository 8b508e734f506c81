"""Offline evaluation of the CoM estimator on simulated bags (the paper's Table II and Fig. 4).

For each bag, the same :class:`~gaitstab_ros.com.pipeline.ComPipeline` the node runs is fed the bag's
``/camera/depth/camera_info``, ``/camera/depth/image_raw`` and ``/body_keypoints`` in bag order, and asked for
an estimate at every stamp of the gait clock (``/ground_truth/gait_state``: the laser's stamps; the node
gets the same stamps from the leg tracker). Scores against ``/ground_truth/com``:

* at the laser rate (what the node publishes and the predictor consumes): the **UKF** estimate at every
  gait stamp whose status is OK, against the **raw detections held** (the newest CoM detection, body model
  applied, no filter, no gate) at the same stamps;
* at the detection stamps: the UKF estimate at each detection's stamp against the **raw detection**
  itself (the raw detections' own accuracy, gaps left out);
* for the record: the UKF at every gait stamp after the first detection (STALE ones included), the NEES of
  (x, y), and the share of gait stamps with status OK.

RMSE is sqrt(mean(dx^2 + dy^2)) per subject, in metres here and in centimetres in the printed table.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from gaitstab_ros.bag import BagReader
from gaitstab_ros.com.config import build_pipeline
from gaitstab_ros.messages.camera import CameraInput, feed, stamp_ns
from gaitstab_ros.com.types import ComStatus

TOPIC_DEPTH = "/camera/depth/image_raw"
TOPIC_DEPTH_INFO = "/camera/depth/camera_info"
TOPIC_KEYPOINTS = "/body_keypoints"
TOPIC_GAIT = "/ground_truth/gait_state"
TOPIC_TRUTH = "/ground_truth/com"
TOPICS = (TOPIC_DEPTH_INFO, TOPIC_DEPTH, TOPIC_KEYPOINTS, TOPIC_GAIT, TOPIC_TRUTH)
CAMERA_INPUTS = {TOPIC_DEPTH_INFO: CameraInput.CAMERA_INFO, TOPIC_DEPTH: CameraInput.DEPTH,
                 TOPIC_KEYPOINTS: CameraInput.KEYPOINTS}


@dataclass
class SessionTrace:
    """Everything one bag gave: estimates at gait stamps, raw detections, ground truth (times in ns)."""

    name: str
    gait_t: np.ndarray                 # (G,)
    est: np.ndarray                    # (G, 2) UKF position, NaN before the first detection
    est_cov: np.ndarray                # (G, 2, 2)
    status: np.ndarray                 # (G,) ComStatus
    measured: np.ndarray               # (G,) bool
    age: np.ndarray                    # (G,) [s] time since the last accepted detection (inf before the first)
    raw_t: np.ndarray                  # (D,)
    raw: np.ndarray                    # (D, 2) CoM detections
    raw_spread: np.ndarray             # (D, 2) SD of each detection's votes
    raw_n: np.ndarray                  # (D,) votes per detection
    post: np.ndarray                   # (D, 2) UKF estimate at each detection's stamp (NaN if not available)
    truth_t: np.ndarray                # (T,)
    truth: np.ndarray                  # (T, 2)
    counters: dict[str, int] = field(default_factory=dict)

    def truth_at(self, t: np.ndarray) -> np.ndarray:
        """Ground truth linearly interpolated to stamps ``t`` (ns)."""
        t0 = self.truth_t[0] if len(self.truth_t) else 0
        tt = (np.asarray(t) - t0) / 1e9
        ts = (self.truth_t - t0) / 1e9
        return np.column_stack([np.interp(tt, ts, self.truth[:, 0]), np.interp(tt, ts, self.truth[:, 1])])


@dataclass(frozen=True)
class SessionScore:
    """RMSEs [m] of one session (see the module docstring)."""

    name: str
    rmse_ukf: float          # UKF at every gait stamp with status OK
    rmse_hold: float         # the newest raw detection, held, at the same gait stamps
    rmse_ukf_det: float      # UKF at the detection stamps
    rmse_raw: float          # every raw detection at its own stamp
    rmse_ukf_all: float      # UKF at every gait stamp after the first detection, STALE ones included
    rmse_ukf_x: float
    rmse_ukf_y: float
    rmse_raw_x: float
    rmse_raw_y: float
    nees_xy: float           # mean NEES of (x, y) over OK estimates (2 if consistent)
    ok_share: float          # share of gait stamps with status OK
    detections: int
    estimates: int
    counters: dict[str, int]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def run_session(path: Path | str, values: dict[str, Any] | None = None, gait_topic: str = TOPIC_GAIT) -> SessionTrace:
    """Run the pipeline (parameters ``values``, defaults if None) over one bag."""
    pipe = build_pipeline(values)
    gait_t, est, cov, status, measured, age = [], [], [], [], [], []
    raw_t, raw, raw_sp, raw_n, post, truth_t, truth = [], [], [], [], [], [], []
    topics = (TOPIC_DEPTH_INFO, TOPIC_DEPTH, TOPIC_KEYPOINTS, gait_topic, TOPIC_TRUTH)
    with BagReader(path) as bag:
        for rm, msg in bag.decoded(topics):
            if rm.topic == TOPIC_TRUTH:
                truth_t.append(stamp_ns(msg.header.stamp))
                truth.append((msg.x, msg.y))
                continue
            if rm.topic == gait_topic:
                e = pipe.estimate(stamp_ns(msg.header.stamp))
                gait_t.append(e.stamp_ns)
                est.append((e.x, e.y))
                cov.append(np.asarray(e.covariance)[:2, :2])
                status.append(int(e.status))
                measured.append(e.measured)
                age.append(e.time_since_measurement)
                continue
            for r in feed(pipe, CAMERA_INPUTS[rm.topic], msg).records:  # a malformed message: counted, no records
                if r.measurement is not None:
                    raw_t.append(r.stamp_ns)
                    raw.append(r.measurement.xy)
                    raw_sp.append(r.measurement.spread)
                    raw_n.append(r.measurement.n_points)
                    at = pipe.tracker.time_ns == r.stamp_ns
                    post.append(pipe.tracker.filter.position if at else (math.nan, math.nan))
    def arr(a, shape):
        return np.asarray(a, dtype=float).reshape(shape)
    return SessionTrace(Path(path).name, np.asarray(gait_t, dtype=np.int64), arr(est, (-1, 2)), arr(cov, (-1, 2, 2)),
                        np.asarray(status, dtype=int), np.asarray(measured, dtype=bool),
                        np.asarray(age, dtype=float),
                        np.asarray(raw_t, dtype=np.int64), arr(raw, (-1, 2)), arr(raw_sp, (-1, 2)),
                        np.asarray(raw_n, dtype=int), arr(post, (-1, 2)),
                        np.asarray(truth_t, dtype=np.int64), arr(truth, (-1, 2)), pipe.counters.as_dict())


def _rmse(err: np.ndarray) -> tuple[float, float, float]:
    if len(err) == 0:
        return math.nan, math.nan, math.nan
    return (float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)))), float(np.sqrt(np.mean(err[:, 0] ** 2))),
            float(np.sqrt(np.mean(err[:, 1] ** 2))))


def _held(trace: SessionTrace, t: np.ndarray) -> np.ndarray:
    """The newest raw detection at or before each stamp ``t`` (NaN before the first)."""
    k = np.searchsorted(trace.raw_t, t, side="right") - 1
    out = np.full((len(t), 2), np.nan)
    have = k >= 0
    out[have] = trace.raw[k[have]]
    return out


def score(trace: SessionTrace) -> SessionScore:
    ok = np.all(np.isfinite(trace.est), axis=1)
    g = trace.truth_at(trace.gait_t)
    r_all = _rmse(trace.est[ok] - g[ok])[0]
    good = ok & (trace.status == int(ComStatus.OK))
    r_ukf, r_ukf_x, r_ukf_y = _rmse(trace.est[good] - g[good])
    hold = _held(trace, trace.gait_t)
    r_hold = _rmse(hold[good] - g[good])[0]
    gd = trace.truth_at(trace.raw_t) if len(trace.raw) else np.zeros((0, 2))
    r_raw, r_raw_x, r_raw_y = _rmse(trace.raw - gd)
    has_post = np.all(np.isfinite(trace.post), axis=1)
    r_det = _rmse(trace.post[has_post] - gd[has_post])[0]
    e_ok = trace.est[good] - g[good]
    nees = [float(d @ np.linalg.solve(P, d)) for d, P in zip(e_ok, trace.est_cov[good])]
    return SessionScore(trace.name, r_ukf, r_hold, r_det, r_raw, r_all, r_ukf_x, r_ukf_y, r_raw_x, r_raw_y,
                        float(np.mean(nees)) if nees else math.nan,
                        float(np.mean(trace.status == int(ComStatus.OK))) if len(trace.status) else 0.0,
                        int(len(trace.raw)), int(ok.sum()), trace.counters)


def find_bags(root: Path | str) -> list[Path]:
    """Bag directories under ``root`` (``root`` itself if it is one), sorted by name."""
    root = Path(root)
    if (root / "metadata.yaml").is_file():
        return [root]
    return sorted(p.parent for p in root.rglob("metadata.yaml"))


def evaluate(bags: Iterable[Path], values: dict[str, Any] | None = None) -> tuple[list[SessionScore], list[SessionTrace]]:
    traces = [run_session(b, values) for b in bags]
    return [score(t) for t in traces], traces


ROWS = (
    ("UKF, laser rate", "rmse_ukf"),
    ("raw held, laser", "rmse_hold"),
    ("UKF at detections", "rmse_ukf_det"),
    ("raw at detections", "rmse_raw"),
    ("UKF incl. STALE", "rmse_ukf_all"),
)


def table(scores: list[SessionScore]) -> str:
    """The paper's Table II layout: one column per subject plus the mean; RMSE in cm."""
    names = [s.name.split("_")[0] for s in scores]
    w = max(6, *(len(n) for n in names)) if names else 6
    head = "RMSE (cm)".ljust(19) + "".join(n.rjust(w + 1) for n in names) + "mean".rjust(w + 1)

    def row(label: str, vals: list[float]) -> str:
        return label.ljust(19) + "".join(f"{100 * v:{w + 1}.2f}" for v in vals) + f"{100 * np.mean(vals):{w + 1}.2f}"

    lines = [head] + [row(label, [getattr(s, key) for s in scores]) for label, key in ROWS]
    lines.append("status OK (%)".ljust(19) + "".join(f"{100 * s.ok_share:{w + 1}.1f}" for s in scores))
    return "\n".join(lines)


def summary(scores: list[SessionScore]) -> dict[str, Any]:
    mean = {key: float(np.mean([getattr(s, key) for s in scores])) for _, key in ROWS}
    return {"mean": mean,
            "ukf_beats_held_raw_everywhere": bool(all(s.rmse_ukf < s.rmse_hold for s in scores)),
            "ukf_beats_raw_at_detections_everywhere": bool(all(s.rmse_ukf_det < s.rmse_raw for s in scores)),
            "target_mean_rmse": 0.0371, "meets_target": bool(mean["rmse_ukf"] <= 0.0371),
            "sessions": [s.as_dict() for s in scores]}


def plot_forward_displacement(trace: SessionTrace, path: Path | str, seconds: float = 12.0, start: float = 5.0) -> Path:
    """A figure like the paper's Fig. 4: forward CoM displacement (base_link x) over time for ground truth,
    raw detections and the UKF (STALE stretches shaded), over ``seconds`` from ``start`` s into the
    session; PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = trace.gait_t[0] if len(trace.gait_t) else 0
    lo, hi = t0 + int(start * 1e9), t0 + int((start + seconds) * 1e9)
    g = (trace.gait_t >= lo) & (trace.gait_t <= hi)
    r = (trace.raw_t >= lo) & (trace.raw_t <= hi)
    tr = (trace.truth_t >= lo) & (trace.truth_t <= hi)
    fig, ax = plt.subplots(figsize=(6.4, 3.2), dpi=100)
    ax.plot((trace.truth_t[tr] - t0) / 1e9, trace.truth[tr, 0], color="tab:red", lw=1.6, label="ground truth")
    ax.plot((trace.raw_t[r] - t0) / 1e9, trace.raw[r, 0], ".", color="tab:orange", ms=3, label="detected CoM (raw)")
    ax.plot((trace.gait_t[g] - t0) / 1e9, trace.est[g, 0], color="tab:blue", lw=1.2, label="UKF")
    stale = g & (trace.status == int(ComStatus.STALE))
    ts = (trace.gait_t - t0) / 1e9
    for k in np.flatnonzero(stale):
        ax.axvspan(ts[k] - 0.014, ts[k] + 0.014, color="0.85", lw=0, zorder=0)
    if stale.any():
        ax.plot([], [], color="0.85", lw=6, label="status STALE")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("CoM x in base_link [m]")
    ax.set_title(f"CoM forward displacement ({trace.name})", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
