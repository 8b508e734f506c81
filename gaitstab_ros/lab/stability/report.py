"""Tables and figures of the stability experiments, in the paper's layout (numbers in %)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import numpy as np

PAPER_TABLE_V = {  # Chalvatzaki et al. 2019, Table V (mean over the five patients)
    "Rule-based": {"precision": 83.27, "recall": 77.29, "f_score": 80.09, "accuracy": 80.81, "auc": None},
    "SVM": {"precision": 80.59, "recall": 88.11, "f_score": 83.22, "accuracy": 80.62, "auc": 86.73},
    "LSTM": {"precision": 66.87, "recall": 64.36, "f_score": 63.58, "accuracy": 67.27, "auc": 58.93},
    "FC1+FC2+LSTM": {"precision": 88.84, "recall": 85.65, "f_score": 86.79, "accuracy": 84.36, "auc": 90.01},
}
PAPER_TABLE_III_MEAN = {  # (AUC, F-score, accuracy), T = 100
    "LSTM l=1 N=256": (66.87, 63.58, 58.93),
    "FC1+FC2+LSTM l=1 N=256": (90.61, 86.13, 83.60),
    "FC1+FC2+LSTM l=2 N=128": (90.01, 86.79, 84.36),
    "FC1+FC2+LSTM l=2 N=256": (90.28, 86.48, 84.00),
}
PAPER_TABLE_IV_MEAN = {"T=50": (89.24, 85.09, 83.26), "T=100": (90.01, 86.79, 84.36), "T=200": (89.72, 85.80, 83.22)}


def _pct(v) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{100 * v:.2f}"


def per_subject_table(rows: dict[str, dict], subjects: list[str], paper: dict | None = None) -> str:
    """Table III / IV layout: AUC, F-score, accuracy per test subject and mean."""
    head = ["model"]
    for metric in ("AUC", "F", "Acc"):
        head += [f"{metric} {s}" for s in subjects] + [f"{metric} mean"]
    if paper:
        head += ["paper mean AUC / F / Acc"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, res in rows.items():
        cells = [name]
        for key in ("auc", "f_score", "accuracy"):
            cells += [_pct(res["per_subject"][s].get(key)) for s in subjects] + [_pct(res["mean"][key])]
        if paper:
            p = paper.get(name)
            cells += [" / ".join(f"{v:.2f}" for v in p) if p else "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def baselines_table(rows: dict[str, dict]) -> str:
    """Table V layout plus the event metrics; the paper's numbers beside ours."""
    metrics = [("precision", "Precision"), ("recall", "Recall"), ("f_score", "F-score"), ("accuracy", "Accuracy"),
               ("auc", "AUC")]
    head = ["metric"] + [f"{n} (ours)" for n in rows] + [f"{n} (paper)" for n in rows]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, label in metrics:
        ours = [_pct(rows[n]["mean"].get(key)) if not (key == "auc" and n == "Rule-based") else "–" for n in rows]
        paper = []
        for n in rows:
            v = PAPER_TABLE_V.get(n, {}).get(key)
            paper.append("–" if v is None else f"{v:.2f}")
        lines.append("| " + " | ".join([label] + ours + paper) + " |")
    # event figures: what the node would publish, pooled over the folds (every episode counts once)
    ev = [("episodes_alarmed", "Episodes alarmed", lambda v: f"{v:d}"), ("episode_recall", "Episode recall", _pct),
          ("bouts_alarmed", "Bouts alarmed (episodes < 0.5 s apart merged)", lambda v: f"{v:d}"),
          ("mean_delay_s", "Alarm delay [s]", lambda v: f"{v:.2f}"),
          ("false_alarms_per_min", "False alarms / min Safe", lambda v: f"{v:.2f}"),
          ("nuisance_stops_per_min", "Nuisance stops / min Safe", lambda v: f"{v:.2f}"),
          ("unknown_share_of_safe", "UNKNOWN share of Safe frames", _pct), ("ece", "ECE", _pct)]
    for key, label, fmt in ev:
        vals = []
        for n in rows:
            src = rows[n]["mean"] if key == "ece" else rows[n].get("events", {})
            v = src.get(key)
            if key in ("episodes_alarmed", "bouts_alarmed") and v is not None:
                vals.append(f"{v} / {rows[n]['events'][key.split('_')[0]]}")
                continue
            vals.append("–" if v is None or not np.isfinite(v) else fmt(v))
        lines.append("| " + " | ".join([label] + vals + ["–"] * len(rows)) + " |")
    return "\n".join(lines)


def _fold_values(res: dict, subjects: list[str], key: str) -> list[dict]:
    """The per-subject entries ``key`` of one model's results, where present."""
    return [v for v in (res["per_subject"][s].get(key) for s in subjects) if v]


@contextmanager
def _square_figure(path: Path, title: str, xlabel: str, ylabel: str, diagonal: str, legend_loc: str):
    """A small square PNG with the unit diagonal (chance / perfect calibration) drawn, saved at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 4.0), dpi=110)
    yield ax
    ax.plot([0, 1], [0, 1], "k:", label=diagonal)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7, loc=legend_loc)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def roc_figure(rows: dict[str, dict], subjects: list[str], path: Path) -> None:
    """ROC of each model pooled over the folds' per-subject curves (mean TPR on a common FPR grid)."""
    grid = np.linspace(0, 1, 101)
    with _square_figure(path, "ROC, leave-one-subject-out", "false positive rate", "true positive rate",
                        "chance", "lower right") as ax:
        for name, res in rows.items():
            curves = _fold_values(res, subjects, "roc")
            if curves:
                tpr = np.mean([np.interp(grid, c["fpr"], c["tpr"]) for c in curves], axis=0)
                ax.plot(grid, tpr, label=f"{name} (AUC {100 * res['mean']['auc']:.1f})")


def reliability_figure(rows: dict[str, dict], subjects: list[str], path: Path) -> None:
    """Reliability diagram of each probabilistic model: observed Fall Risk frequency against the mean
    predicted probability per bin, the folds' test frames pooled (bins weighted by their frame counts)."""
    with _square_figure(path, "Reliability, leave-one-subject-out", "mean predicted P(Fall Risk)",
                        "observed Fall Risk frequency", "perfectly calibrated", "upper left") as ax:
        for name, res in rows.items():
            rel = _fold_values(res, subjects, "reliability")
            if not rel:
                continue
            count = np.sum([np.asarray(r["count"], float) for r in rel], axis=0)

            def pooled(key: str) -> np.ndarray:  # count-weighted sum over the folds (empty bins are NaN)
                return np.sum([np.nan_to_num(np.asarray(r[key], float)) * np.asarray(r["count"]) for r in rel],
                              axis=0)

            keep = count > 0
            ece = res["mean"].get("ece", float("nan"))
            ax.plot(pooled("mean_predicted")[keep] / count[keep], pooled("observed")[keep] / count[keep], "o-",
                    ms=3, label=f"{name} (ECE {100 * ece:.1f} %)")
