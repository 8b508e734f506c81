"""What a replay's output bag says about the walk: alarm timeline and metrics against ground truth.

Reads the input (simulated) bag's ``/ground_truth/margin`` (x: CoM–BoS distance, y: label) and the
output bag's ``/fall_risk``, pairs them by stamp, and reports alarm episodes, frame and event metrics,
and a figure (probability and state against the ground truth, with the margin).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitstab_ros.bag import read_topic
from gaitstab_ros.stability.alarm import FALL_RISK, SAFE, UNKNOWN
from gaitstab_ros.lab.stability.decisions import EventCounts
from gaitstab_ros.gait.margins import episodes
from gaitstab_ros.lab.stability.metrics import auc, episode_metrics, frame_metrics

GT_MARGIN = "/ground_truth/margin"
FALL_RISK_TOPIC = "/fall_risk"


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@dataclass
class ReplayOutcome:
    t: np.ndarray  # [s] since the first frame
    label: np.ndarray  # ground truth 0/1
    margin: np.ndarray  # [m]
    prob: np.ndarray  # NaN where not computed
    state: np.ndarray  # SAFE / FALL_RISK / UNKNOWN; -1 where no fall_risk was published for the frame
    reasons: np.ndarray

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0


def load_outcome(input_bag: Path, output_bag: Path) -> ReplayOutcome:
    gt = {_ns(m.header.stamp): m for _, m in read_topic(input_bag, GT_MARGIN)}
    fr = {_ns(m.header.stamp): m for _, m in read_topic(output_bag, FALL_RISK_TOPIC)}
    keys = sorted(gt)
    if not keys:
        raise ValueError(f"{input_bag}: no {GT_MARGIN} (not a simulated bag?)")
    t0 = keys[0]
    state = np.array([int(fr[k].state) if k in fr else -1 for k in keys])
    return ReplayOutcome(
        t=(np.array(keys) - t0) * 1e-9,
        label=np.array([int(round(gt[k].point.y)) for k in keys]),
        margin=np.array([gt[k].point.x for k in keys]),
        prob=np.array([float(fr[k].probability) if k in fr else np.nan for k in keys]),
        state=state,
        reasons=np.array([int(fr[k].reasons) if k in fr else 0 for k in keys]))


def summarise(o: ReplayOutcome) -> dict:
    decided = (o.state == SAFE) | (o.state == FALL_RISK)
    alarm = (o.state == FALL_RISK).astype(int)
    unsafe = ((o.state == FALL_RISK) | (o.state == UNKNOWN) | (o.state == -1)).astype(int)
    fm = frame_metrics(o.label[decided], alarm[decided]) if decided.any() else {}
    finite = np.isfinite(o.prob) & decided
    ev = episode_metrics(o.label, alarm, o.dt)
    return {
        "frames": int(len(o.t)),
        "published": int(np.sum(o.state >= 0)),
        "decided_share": float(decided.mean()),
        "unknown_share": float(np.mean(o.state == UNKNOWN)),
        "ground_truth_fall_risk_share": float(o.label.mean()),
        "frame_metrics_decided": fm,
        "auc_decided": auc(o.label[finite], o.prob[finite]) if finite.any() else float("nan"),
        "episodes": ev.to_dict(),
        "unsafe_recall": float(np.mean(unsafe[o.label == 1])) if (o.label == 1).any() else float("nan"),
        # what a controller lives with: episodes alarmed, false alarms, nuisance stops, UNKNOWN in Safe walking
        "events": EventCounts().add(o.label, np.where(o.state < 0, UNKNOWN, o.state), o.dt).summary(),
    }


def timeline(o: ReplayOutcome, max_rows: int = 40) -> str:
    """Alarm episodes and ground-truth Fall Risk episodes side by side, in seconds."""
    lines = ["  alarm episodes (FALL_RISK state)            ground-truth Fall Risk episodes"]
    al = episodes((o.state == FALL_RISK).astype(int), 1)
    gt = episodes(o.label, 1)
    for i in range(min(max(len(al), len(gt)), max_rows)):
        left = ""
        if i < len(al):
            a, b = al[i]
            left = f"{o.t[a]:7.2f} – {o.t[b - 1]:7.2f} s  p_max {np.nanmax(o.prob[a:b]):.2f}"
        right = ""
        if i < len(gt):
            a, b = gt[i]
            right = f"{o.t[a]:7.2f} – {o.t[b - 1]:7.2f} s  margin_min {np.min(o.margin[a:b]):+.2f} m"
        lines.append(f"  {left:<44} {right}")
    if max(len(al), len(gt)) > max_rows:
        lines.append(f"  ... ({len(al)} alarm episodes, {len(gt)} ground-truth episodes in all)")
    unk = episodes((o.state == UNKNOWN).astype(int), 1)
    lines.append(f"  UNKNOWN: {len(unk)} stretch(es), {np.mean(o.state == UNKNOWN) * 100:.1f} % of frames"
                 + (f" (first {o.t[unk[0][0]]:.2f}–{o.t[unk[0][1] - 1]:.2f} s: warm-up)" if unk else ""))
    return "\n".join(lines)


def figure(o: ReplayOutcome, path: Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 5.2), sharex=True, dpi=100,
                                 gridspec_kw={"height_ratios": [2, 1.2]})
    a1.fill_between(o.t, 0, 1, where=o.label == 1, color="tab:red", alpha=0.15, step="mid",
                    label="ground truth Fall Risk")
    a1.plot(o.t, o.prob, color="tab:blue", lw=1, label="P(fall risk)")
    a1.fill_between(o.t, 1.02, 1.10, where=o.state == FALL_RISK, color="tab:red", step="mid", label="alarm (FALL_RISK)")
    a1.fill_between(o.t, 1.02, 1.10, where=o.state == UNKNOWN, color="0.6", step="mid", label="UNKNOWN")
    a1.set_ylim(-0.02, 1.12)
    a1.set_ylabel("probability / state")
    a1.legend(loc="upper right", fontsize=7, ncol=4)
    if title:
        a1.set_title(title, fontsize=9)
    a2.plot(o.t, o.margin * 100, color="k", lw=0.8)
    a2.axhline(0, color="0.5", lw=0.5)
    a2.set_ylabel("CoM–BoS distance [cm]")
    a2.set_xlabel("time [s]")
    a2.set_ylim(max(np.nanmin(o.margin) * 100, -80) - 5, np.nanmax(o.margin) * 100 + 5)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
