"""The paper's experiments on this project's data: leave-one-subject-out over the sessions.

Tables (Chalvatzaki et al. 2019): III architectures (AUC, F-score, accuracy per test subject and mean),
IV window sizes for the chosen model, V baselines (precision, recall, F-score, accuracy, AUC), and the ROC
figure. Beyond the paper: per-episode recall, alarm delay, false alarms per minute, calibration (ECE).

Per fold: the test subject's sessions are only evaluated; the other subjects' sessions are split in time
into training (first 80%) and validation (last 20%, model selection only); normalisation statistics and
augmentation use the training part only.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from gaitstab_ros.stability.augment import AugmentConfig, augment_session
from gaitstab_ros.stability.baselines import SvmBaseline, TibiaFootOffsets, rule_based_labels
from gaitstab_ros.stability.features import Standardizer, make_clips
from gaitstab_ros.stability.margins import LabelThresholds
from gaitstab_ros.stability.alarm import MonitorConfig, apply_hysteresis
from gaitstab_ros.stability.metrics import auc, calibration, episode_metrics, frame_metrics, roc_curve
from gaitstab_ros.stability.model import ModelConfig
from gaitstab_ros.stability.session_data import SessionData, valid_runs
from gaitstab_ros.stability.train import TrainConfig, predict_sequence, train_model

ARCHITECTURES: dict[str, ModelConfig] = {
    "LSTM l=1 N=256": ModelConfig(arch="lstm", hidden=256, layers=1),
    "FC1+FC2+LSTM l=1 N=256": ModelConfig(arch="fc_lstm", hidden=256, layers=1),
    "FC1+FC2+LSTM l=2 N=128": ModelConfig(arch="fc_lstm", hidden=128, layers=2),
    "FC1+FC2+LSTM l=2 N=256": ModelConfig(arch="fc_lstm", hidden=256, layers=2),
}
CHOSEN = "FC1+FC2+LSTM l=2 N=128"
PLAIN_LSTM = "LSTM l=1 N=256"


@dataclass(frozen=True)
class ExperimentConfig:
    window: int = 100
    stride: int = 25
    # valid runs shorter than the window but at least this long give one padded clip: the node decides
    # from MonitorConfig.warmup_frames (40) frames on, and stumbles cut the valid runs short (CoM STALE)
    min_clip_length: int = 40
    val_fraction: float = 0.2
    # The paper's optimiser and schedule, with mini-batches of 16 clips instead of 256 and 40 epochs: this
    # dataset gives only ~200-270 training clips per fold, so 256-clip batches would mean one step per epoch.
    # Chosen by the validation loss of the training subjects (folds S1 and S3: 0.231/0.234 with 64 x 15,
    # 0.183-0.203 with 16 x 30, 0.186 with 16 x 40), never by test-subject scores (docs/results.md).
    train: TrainConfig = TrainConfig(epochs=40, batch_size=16)
    augment: AugmentConfig = AugmentConfig()
    thresholds: LabelThresholds = LabelThresholds()
    svm_max_train: int = 8000
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Fold:
    test_subject: str
    train: list[SessionData]
    val: list[SessionData]
    test: list[SessionData]
    standardizer: Standardizer
    train_aug: list[SessionData] = field(default_factory=list)  # train + augmented copies


@dataclass
class TrainingSplit:
    train: list[SessionData]
    val: list[SessionData]
    standardizer: Standardizer
    train_aug: list[SessionData]  # train + augmented copies


def split_for_training(sessions: list[SessionData], cfg: ExperimentConfig, rng: np.random.Generator) -> TrainingSplit:
    """First (1 - val_fraction) of each session to train, the rest to validate; statistics and augmentation
    from the training part only."""
    train, val = [], []
    for s in sessions:
        cut = int(round(s.n * (1.0 - cfg.val_fraction)))
        train.append(s.slice(slice(0, cut)))
        val.append(s.slice(slice(cut, s.n)))
    std = Standardizer.fit(np.concatenate([s.features[s.valid] for s in train]))
    aug = list(train)
    for s in train:
        for _ in range(cfg.augment.copies):
            aug.append(augment_session(s, cfg.augment, cfg.thresholds, rng))
    return TrainingSplit(train, val, std, aug)


def make_folds(sessions: list[SessionData], cfg: ExperimentConfig) -> list[Fold]:
    subjects = sorted({s.subject for s in sessions})
    if len(subjects) < 2:
        raise ValueError("leave-one-subject-out needs at least two subjects")
    folds = []
    for k, test_subject in enumerate(subjects):
        sp = split_for_training([s for s in sessions if s.subject != test_subject], cfg,
                                np.random.default_rng(cfg.seed + 1000 * k))
        folds.append(Fold(test_subject, sp.train, sp.val, [s for s in sessions if s.subject == test_subject],
                          sp.standardizer, sp.train_aug))
    return folds


def _clips(sessions: list[SessionData], std: Standardizer, window: int, stride: int, min_length: int | None = None):
    """Clips of the valid runs; runs from ``min_length`` to ``window`` frames give one padded clip each."""
    xs, ys = [], []
    for s in sessions:
        x = std.transform(s.features)
        for a, b in valid_runs(s.valid, min(window, min_length or window)):
            cx, cy = make_clips(x[a:b], s.labels[a:b], window, stride, min_length)
            xs.append(cx)
            ys.append(cy)
    if not xs:
        return np.zeros((0, window, 7), np.float32), np.zeros((0, window), np.int64)
    return np.concatenate(xs), np.concatenate(ys)


def training_clips(split: "Fold | TrainingSplit", cfg: ExperimentConfig, window: int):
    """Training clips (augmented training part, stride ``cfg.stride``) and validation clips (stride half a
    window) of one split: ``(x_train, y_train, x_val, y_val)``."""
    xt, yt = _clips(split.train_aug, split.standardizer, window, cfg.stride, cfg.min_clip_length)
    xv, yv = _clips(split.val, split.standardizer, window, max(window // 2, 1), cfg.min_clip_length)
    return xt, yt, xv, yv


def _predict_sessions(model, std: Standardizer, sessions: list[SessionData], window: int):
    """Per-frame P(Fall Risk) over the valid runs of each session (NaN elsewhere)."""
    out = []
    for s in sessions:
        p = np.full(s.n, np.nan)
        x = std.transform(s.features)
        for a, b in valid_runs(s.valid, 1):
            p[a:b] = predict_sequence(model, x[a:b], window)
        out.append(p)
    return out


def _score(sessions: list[SessionData], probs=None, preds=None, monitor: MonitorConfig = MonitorConfig()) -> dict:
    """Metrics over the valid frames of all sessions together (coverage = share of valid frames).

    Frame metrics use P ≥ 0.5 (the paper); event metrics use the alarm the node would raise (the
    hysteresis of ``MonitorConfig``) on each session's own sequence, or ``preds`` when given.
    """
    y, p, yp = [], [], []
    eps = {"episodes": 0, "detected": 0, "false_alarms": 0, "safe_minutes": 0.0, "delays": []}
    for i, s in enumerate(sessions):
        m = s.valid
        y.append(s.labels[m])
        if probs is not None:
            p.append(probs[i][m])
        if preds is not None:
            yp.append(preds[i][m])
        alarm = preds[i] if preds is not None else apply_hysteresis(np.where(m, probs[i], np.nan), monitor)
        e = episode_metrics(s.labels[m], alarm[m], s.dt)
        eps["episodes"] += e.episodes
        eps["detected"] += e.detected
        eps["false_alarms"] += e.false_alarms
        eps["safe_minutes"] += e.safe_minutes
        if e.detected:
            eps["delays"] += [e.mean_delay_s] * e.detected
    y = np.concatenate(y)
    prob = np.concatenate(p) if probs is not None else None
    pred = np.concatenate(yp) if preds is not None else (prob >= 0.5).astype(int)
    out = frame_metrics(y, pred)
    out["auc"] = auc(y, prob) if prob is not None else float("nan")
    if prob is not None:
        cal = calibration(y, prob)
        out["ece"] = cal["ece"]
        out["reliability"] = {k: cal[k] for k in ("bin_edges", "mean_predicted", "observed", "count")}
    out["episodes"] = eps["episodes"]
    out["episode_recall"] = eps["detected"] / eps["episodes"] if eps["episodes"] else float("nan")
    out["mean_delay_s"] = float(np.mean(eps["delays"])) if eps["delays"] else float("nan")
    out["false_alarms_per_min"] = eps["false_alarms"] / eps["safe_minutes"] if eps["safe_minutes"] else float("nan")
    out["coverage"] = float(np.mean(np.concatenate([s.valid for s in sessions])))
    out["frames"] = int(len(y))
    if prob is not None:
        fpr, tpr, _ = roc_curve(y, prob)
        keep = np.unique(np.linspace(0, len(fpr) - 1, min(len(fpr), 200)).astype(int))
        out["roc"] = {"fpr": fpr[keep].tolist(), "tpr": tpr[keep].tolist()}
    return out


def run_nn_fold(fold: Fold, model_cfg: ModelConfig, cfg: ExperimentConfig, window: int | None = None,
                progress: bool = True) -> tuple[dict, object]:
    window = cfg.window if window is None else window
    xt, yt, xv, yv = training_clips(fold, cfg, window)
    res = train_model(model_cfg, xt, yt, xv, yv, cfg.train, progress=progress,
                      desc=f"{model_cfg.arch} N={model_cfg.hidden} l={model_cfg.layers} T={window} test={fold.test_subject}")
    probs = _predict_sessions(res.model, fold.standardizer, fold.test, window)
    scores = _score(fold.test, probs=probs)
    scores["best_epoch"] = res.best_epoch
    scores["train_clips"] = int(len(xt))
    return scores, res.model


def run_svm_fold(fold: Fold, cfg: ExperimentConfig) -> dict:
    x = np.concatenate([fold.standardizer.transform(s.features[s.valid]) for s in fold.train_aug])
    y = np.concatenate([s.labels[s.valid] for s in fold.train_aug])
    svm = SvmBaseline(max_train=cfg.svm_max_train, seed=cfg.seed).fit(x, y)
    scores, preds = [], []
    for s in fold.test:
        xs = fold.standardizer.transform(s.features)
        sc = np.full(s.n, np.nan)
        pr = np.zeros(s.n, np.int64)
        sc[s.valid] = svm.score(xs[s.valid])
        pr[s.valid] = (sc[s.valid] > 0).astype(np.int64)
        scores.append(sc)
        preds.append(pr)
    out = _score(fold.test, probs=scores, preds=preds)
    out.pop("ece", None)  # decision values are not probabilities
    out.pop("reliability", None)
    return out


def run_rule_fold(fold: Fold, cfg: ExperimentConfig) -> dict:
    tib_l = np.concatenate([s.gt_legs[:, :2] for s in fold.train])
    tib_r = np.concatenate([s.gt_legs[:, 2:] for s in fold.train])
    foot_l = np.concatenate([s.gt_feet[:, :2] for s in fold.train])
    foot_r = np.concatenate([s.gt_feet[:, 2:] for s in fold.train])
    offsets = TibiaFootOffsets.fit(tib_l, tib_r, foot_l, foot_r)
    foot_length = float(np.mean([s.foot_length for s in fold.train]))
    foot_width = float(np.mean([s.foot_width for s in fold.train]))
    preds = []
    for s in fold.test:
        f = s.features
        preds.append(rule_based_labels(f[:, :2], f[:, 2:4], f[:, 4:6], np.rint(f[:, 6]).astype(int),
                                       foot_length, foot_width, offsets, cfg.thresholds))
    out = _score(fold.test, preds=preds)
    out["offsets"] = asdict(offsets)
    return out


def _summarise(per_fold: dict[str, dict]) -> dict:
    keys = ["auc", "f_score", "accuracy", "precision", "recall", "episode_recall", "mean_delay_s",
            "false_alarms_per_min", "ece"]
    mean = {}
    for k in keys:
        vals = [v.get(k, np.nan) for v in per_fold.values()]
        vals = [x for x in vals if x is not None and np.isfinite(x)]
        mean[k] = float(np.mean(vals)) if vals else float("nan")
    return {"per_subject": per_fold, "mean": mean}


def run_experiments(sessions: list[SessionData], tables: list[str], cfg: ExperimentConfig = ExperimentConfig(),
                    progress: bool = True, log=print) -> dict:
    t0 = time.monotonic()
    folds = make_folds(sessions, cfg)
    results: dict = {"config": cfg.to_dict(), "subjects": [f.test_subject for f in folds], "tables": {}}
    nn_cache: dict[tuple[str, int], dict] = {}

    def nn(name: str, window: int) -> dict:
        key = (name, window)
        if key not in nn_cache:
            per = {}
            for f in folds:
                per[f.test_subject], _ = run_nn_fold(f, ARCHITECTURES[name], cfg, window, progress)
            nn_cache[key] = _summarise(per)
            log(f"  {name} T={window}: mean AUC {nn_cache[key]['mean']['auc']:.3f} "
                f"F {nn_cache[key]['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s)")
        return nn_cache[key]

    if "architectures" in tables:
        results["tables"]["architectures"] = {name: nn(name, cfg.window) for name in ARCHITECTURES}
    if "windows" in tables:
        results["tables"]["windows"] = {f"T={w}": nn(CHOSEN, w) for w in (50, 100, 200)}
    if "baselines" in tables:
        rule = _summarise({f.test_subject: run_rule_fold(f, cfg) for f in folds})
        log(f"  rule-based: mean F {rule['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s)")
        svm = _summarise({f.test_subject: run_svm_fold(f, cfg) for f in folds})
        log(f"  SVM: mean AUC {svm['mean']['auc']:.3f} F {svm['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s)")
        results["tables"]["baselines"] = {"Rule-based": rule, "SVM": svm, "LSTM": nn(PLAIN_LSTM, cfg.window),
                                          "FC1+FC2+LSTM": nn(CHOSEN, cfg.window)}
    results["wall_s"] = time.monotonic() - t0
    return results
