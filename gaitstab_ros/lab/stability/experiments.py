"""The paper's experiments on this project's data: leave-one-subject-out over the sessions.

Tables (Chalvatzaki et al. 2019): III architectures (AUC, F-score, accuracy per test subject and mean),
IV window sizes for the chosen model, V baselines (precision, recall, F-score, accuracy, AUC), and the ROC
figure. Beyond the paper: per-episode recall, alarm delay, false alarms per minute, calibration (ECE).

Per fold: the test subject's sessions are only evaluated; the other subjects' sessions are split in time
into training (first 80%) and validation (last 20%: model selection, the output's calibration, and the
alarm's threshold and hysteresis); normalisation statistics and augmentation use the training part only.

Frames (issue 14): every frame in the predictor's window is used for training, camera gaps included (the CoM
age is a feature); frame scores are over the frames the node answers (CoM within the prediction horizon), the
frames beyond it are scored apart ("beyond_horizon": what a legs-only answer would be worth); event figures
come from what the node would publish (``decisions.node_states``) over every frame.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from gaitstab_ros.lab.stability.augment import AugmentConfig, augment_session
from gaitstab_ros.lab.stability.baselines import SvmBaseline, TibiaFootOffsets, fit_bos_model, rule_based_labels
from gaitstab_ros.stability.features import IGNORE_LABEL, Standardizer, make_clips
from gaitstab_ros.gait.margins import LabelThresholds
from gaitstab_ros.stability.alarm import MonitorConfig
from gaitstab_ros.lab.stability.decisions import EventCounts, node_states
from gaitstab_ros.stability.features import N_FEATURES, RAW_FEATURES
from gaitstab_ros.lab.stability.metrics import auc, calibration, frame_metrics, roc_curve
from gaitstab_ros.stability.model import ModelConfig
from gaitstab_ros.lab.stability.session_data import SessionData, valid_runs
from gaitstab_ros.lab.stability.train import (TrainConfig, TrainResult, apply_logit_offset, fit_logit_offset,
                                              predict_sequence, train_model)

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
    train: TrainConfig = TrainConfig(epochs=40, batch_size=16, class_weight="sqrt")
    augment: AugmentConfig = AugmentConfig()
    thresholds: LabelThresholds = LabelThresholds()
    svm_max_train: int = 8000
    seed: int = 0
    # undo the prior shift of augmentation and class weights (train.py): "validation" fits the output's log-odds
    # offset on the validation split, "prior" is the Saerens formula from the training prior, "none" keeps it
    calibration: str = "validation"
    tune_alarm: bool = True  # choose the alarm's threshold and hysteresis on the validation split
    monitor: MonitorConfig = MonitorConfig()  # the node's rules (and the alarm when not tuned)
    # ablation switches (the issue-13 pipeline: horizon 0.2, use_age False, class_weight none, no prior
    # correction, no tuning): frames whose CoM is older than ``drop_beyond`` [s] break the window, as before
    drop_beyond: float | None = None
    use_age: bool = True
    # the estimated CoM-BoS margin as an input (features.py ``bos_excess``); False: a constant 0 (ablation)
    use_bos: bool = True

    def __post_init__(self):
        if self.calibration not in CALIBRATIONS:
            raise ValueError(f"calibration must be one of {CALIBRATIONS}, not {self.calibration!r}")

    def to_dict(self) -> dict:
        return asdict(self)


CALIBRATIONS = ("validation", "prior", "none")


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
    sessions = [variant(s, cfg) for s in sessions]
    train, val = [], []
    for s in sessions:
        cut = int(round(s.n * (1.0 - cfg.val_fraction)))
        train.append(s.slice(slice(0, cut)))
        val.append(s.slice(slice(cut, s.n)))
    bos = replace(fit_bos_model(train, cfg.thresholds), enabled=cfg.use_bos)
    std = Standardizer.fit(np.concatenate([s.features[s.valid] for s in train]), bos)
    aug = list(train)
    for s in train:
        for _ in range(cfg.augment.copies):
            aug.append(augment_session(s, cfg.augment, cfg.thresholds, rng))
    return TrainingSplit(train, val, std, aug)


AGE = RAW_FEATURES.index("com_age")  # a column of the sessions' raw rows


def variant(s: SessionData, cfg: ExperimentConfig) -> SessionData:
    """A session as an ablation variant sees it (unchanged under the default configuration)."""
    feats, valid = s.features.copy(), s.valid.copy()
    # answered: the CoM within the monitor's horizon (the estimator's status horizon is at least as long)
    com_ok = s.com_ok & (feats[:, AGE] <= cfg.monitor.max_com_age)
    if cfg.drop_beyond is not None:
        valid &= feats[:, AGE] <= cfg.drop_beyond
        com_ok &= valid
    if not cfg.use_age:
        feats[:, AGE] = 0.0
    return replace(s, features=feats, valid=valid, com_ok=com_ok)


def make_folds(sessions: list[SessionData], cfg: ExperimentConfig) -> list[Fold]:
    subjects = sorted({s.subject for s in sessions})
    if len(subjects) < 2:
        raise ValueError("leave-one-subject-out needs at least two subjects")
    folds = []
    for k, test_subject in enumerate(subjects):
        sp = split_for_training([s for s in sessions if s.subject != test_subject], cfg,
                                np.random.default_rng(cfg.seed + 1000 * k))
        folds.append(Fold(test_subject, sp.train, sp.val,
                          [variant(s, cfg) for s in sessions if s.subject == test_subject],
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
        return np.zeros((0, window, N_FEATURES), np.float32), np.zeros((0, window), np.int64)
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


AGE_BINS = ((0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 0.99), (0.99, 1.01))  # [s]; 1.0 = the feature's cap
# off_gap up to 0.4: with calibrated outputs the alarm sits higher in probability than with the old prior-corrected
# ones, and on_threshold - 0.2 could no longer express the hysteresis of the alarm before (0.3 / 0.1 there is about
# 0.76 / 0.45 after the calibration shift of +2.0 log-odds; on the shipped model's validation split 12 episodes
# against 10 with the best of the old grid, at the same 3 false alarms)
ALARM_GRID = {"on_threshold": tuple(np.round(np.arange(0.15, 0.91, 0.05), 2)), "off_gap": (0.0, 0.1, 0.2, 0.3, 0.4),
              "min_off_frames": (4, 8, 16), "min_on_frames": (1, 2, 3),
              # (evidence_level, evidence_threshold): the plain rule, or the CUSUM on-rule of alarm.Hysteresis
              "evidence": ((0.5, 0.0), *((lv, th) for lv in (0.2, 0.3, 0.4, 0.5) for th in (2.0, 4.0, 8.0, 16.0)))}
ALARM_KEYS = ("on_threshold", "off_threshold", "min_off_frames", "min_on_frames", "evidence_level",
              "evidence_threshold")  # what tune_alarm chooses (the node's RUNTIME_PARAMS)
MAX_FALSE_ALARMS_PER_MIN = 1.0  # the tuning's constraint on the validation split (the target)


def alarm_score(sessions: list[SessionData], probs: list[np.ndarray], cfg: MonitorConfig) -> tuple[tuple, dict]:
    """The tuning's sort key of one alarm on a validation split (higher is better; :func:`tune_alarm`) and its
    event figures."""
    ev = EventCounts()
    for s, p in zip(sessions, probs):
        ev.add(s.labels, node_states(s.valid, s.com_ok, p, cfg), s.dt)
    e = ev.summary()
    fa = e["false_alarms_per_min"] if np.isfinite(e["false_alarms_per_min"]) else 0.0
    rec = e["episode_recall"] if np.isfinite(e["episode_recall"]) else 0.0
    # the budget as a count: on a 45-s split "1 per minute" allows one false alarm, not none
    ok = ev.false_alarms <= max(1, int(MAX_FALSE_ALARMS_PER_MIN * ev.safe_minutes))
    return (ok, rec if ok else -fa, -fa, -round(e["nuisance_stops_per_min"], 6)), e


def tune_alarm(sessions: list[SessionData], probs: list[np.ndarray], base: MonitorConfig,
               evidence=None) -> tuple[MonitorConfig, dict]:
    """The alarm threshold and hysteresis for ``sessions`` (a validation split): the most episodes alarmed
    with at most ``MAX_FALSE_ALARMS_PER_MIN`` false alarms per Safe minute (as a count over the split's Safe
    minutes, at least one: validation splits are short), then the fewest false alarms and
    nuisance stops; with no setting inside the limit, the fewest false alarms. A validation split holds few
    episodes, so many settings tie: of the tied ones the median threshold (the middle of the plateau, not
    its edge), then the plain rule before the evidence rule (``ALARM_GRID["evidence"]``), then the longest
    debounce and off-delay. ``evidence``: the (evidence_level, evidence_threshold) pairs to try instead of
    ``ALARM_GRID["evidence"]``."""
    scored = []
    evidence = ALARM_GRID["evidence"] if evidence is None else evidence
    for on in ALARM_GRID["on_threshold"]:
        for gap in ALARM_GRID["off_gap"]:
            off = round(on - gap, 2)
            if off <= 0.0:  # a rule that can never turn off is a latch, not an alarm
                continue
            for k, j, (lv, th) in ((k, j, ev) for k in ALARM_GRID["min_off_frames"]
                                   for j in ALARM_GRID["min_on_frames"] for ev in evidence):
                cfg = replace(base, on_threshold=float(on), off_threshold=float(off), min_off_frames=int(k),
                              min_on_frames=int(j), evidence_level=float(lv), evidence_threshold=float(th))
                key, e = alarm_score(sessions, probs, cfg)
                scored.append((key, cfg, e))
    best_key = max(k for k, _, _ in scored)
    tied = [(c, e) for k, c, e in scored if k == best_key]
    ons = sorted({c.on_threshold for c, _ in tied})
    mid = ons[(len(ons) - 1) // 2]
    # of the tied: the plain rule before the evidence rule, then the highest evidence threshold (the least
    # eager), the longest debounce, off-delay and hysteresis
    cfg, e = max(((c, e) for c, e in tied if c.on_threshold == mid),
                 key=lambda ce: (ce[0].evidence_threshold == 0.0, ce[0].evidence_threshold, ce[0].min_on_frames,
                                 ce[0].min_off_frames, ce[0].on_threshold - ce[0].off_threshold))
    return cfg, e


def _score(sessions: list[SessionData], probs=None, preds=None, monitor: MonitorConfig = MonitorConfig()) -> dict:
    """Frame metrics over the answered frames (valid, CoM within the horizon) of all sessions together, at
    P ≥ 0.5 (the paper) and at the alarm's ``on_threshold``; ``beyond_horizon``: the same over the valid
    frames whose CoM is beyond the horizon; event figures from what the node would publish (the hysteresis
    of ``monitor``, or ``preds`` per frame when given) over every frame. Coverage = share of answered frames."""
    y, p, yp, yb, pb, ypb = [], [], [], [], [], []
    ev = EventCounts()
    for i, s in enumerate(sessions):
        m = s.com_ok
        mb = s.valid & ~s.com_ok
        y.append(s.labels[m])
        yb.append(s.labels[mb])
        if probs is not None:
            p.append(probs[i][m])
            pb.append(probs[i][mb])
        if preds is not None:
            yp.append(preds[i][m])
            ypb.append(preds[i][mb])
        states = node_states(s.valid, s.com_ok, probs[i] if preds is None else None, monitor,
                             preds=None if preds is None else preds[i])
        ev.add(s.labels, states, s.dt)
    y, yb = np.concatenate(y), np.concatenate(yb)
    prob = np.concatenate(p) if probs is not None else None
    prob_b = np.concatenate(pb) if probs is not None else None
    pred = np.concatenate(yp) if preds is not None else (prob >= 0.5).astype(int)
    pred_b = np.concatenate(ypb) if preds is not None else (prob_b >= 0.5).astype(int)
    out = frame_metrics(y, pred)
    out["auc"] = auc(y, prob) if prob is not None else float("nan")
    if prob is not None and preds is None:
        out["f_score_at_alarm_threshold"] = frame_metrics(y, (prob >= monitor.on_threshold).astype(int))["f_score"]
    if prob is not None:
        cal = calibration(y, prob)
        out["ece"] = cal["ece"]
        out["reliability"] = {k: cal[k] for k in ("bin_edges", "mean_predicted", "observed", "count")}
    beyond = frame_metrics(yb, pred_b) if len(yb) else {}
    beyond["auc"] = auc(yb, prob_b) if prob_b is not None and len(np.unique(yb)) == 2 else float("nan")
    beyond["frames"] = int(len(yb))
    beyond["fall_risk_frames"] = int(np.sum(yb == 1))
    out["beyond_horizon"] = beyond
    if prob is not None:  # how good the network is against the CoM's age (valid frames; the last bin is capped)
        by_age = {}
        ya = np.concatenate([s.labels[s.valid] for s in sessions])
        pa = np.concatenate([probs[i][s.valid] for i, s in enumerate(sessions)])
        aa = np.concatenate([s.features[s.valid, AGE] for s in sessions])
        for lo, hi in AGE_BINS:
            m = (aa >= lo) & (aa < hi)
            if m.any():
                f = frame_metrics(ya[m], (pa[m] >= 0.5).astype(int))
                by_age[f"{lo:g}-{hi:g}"] = {"frames": int(m.sum()), "fall_risk_frames": int(np.sum(ya[m] == 1)),
                                           "auc": auc(ya[m], pa[m]) if len(np.unique(ya[m])) == 2 else float("nan"),
                                           "f_score": f["f_score"]}
        out["by_com_age"] = by_age
    out.update(ev.summary())
    out["alarm"] = {k: getattr(monitor, k) for k in ALARM_KEYS}
    out["coverage"] = float(np.mean(np.concatenate([s.com_ok for s in sessions])))
    out["frames"] = int(len(y))
    if prob is not None:
        fpr, tpr, _ = roc_curve(y, prob)
        keep = np.unique(np.linspace(0, len(fpr) - 1, min(len(fpr), 200)).astype(int))
        out["roc"] = {"fpr": fpr[keep].tolist(), "tpr": tpr[keep].tolist()}
    return out


EVENT_KEYS = ("episodes", "episodes_alarmed", "episode_recall", "bouts", "bouts_alarmed", "bout_recall",
              "mean_delay_s", "false_alarms_per_min", "nuisance_stops_per_min", "unknown_share_of_safe",
              "safe_minutes")


def reference_prior(sessions: list[SessionData]) -> float:
    """Fall Risk share of the valid frames of (unaugmented) sessions."""
    y = np.concatenate([s.labels[s.valid] for s in sessions])
    return float(np.mean(y == 1)) if len(y) else 0.5


@dataclass
class TrainedSplit:
    """A network trained and calibrated on one split, with its calibrated validation probabilities."""

    result: TrainResult
    val_probs: list[np.ndarray]  # per validation session, P(Fall Risk) per frame (NaN outside the valid runs)
    calibration: str  # what was done: "validation", "prior", "none", or why the validation fit was not made
    train_clips: int
    val_clips: int
    train_fall_risk_share: float | None  # of the (augmented) training clips' frames


def train_and_calibrate(split: "Fold | TrainingSplit", model_cfg: ModelConfig, cfg: ExperimentConfig, window: int,
                        progress: bool = True, desc: str = "train") -> TrainedSplit:
    """Train on ``split``'s training clips (epoch selected on its validation clips), then calibrate the Fall
    Risk log-odds as ``cfg.calibration`` says: "validation" fits the offset on the validation split's answered
    frames (valid, CoM within the horizon), each scored as the node would (the window ending there)."""
    xt, yt, xv, yv = training_clips(split, cfg, window)
    res = train_model(model_cfg, xt, yt, xv, yv, cfg.train, progress=progress, desc=desc,
                      reference_prior=reference_prior(split.train) if cfg.calibration == "prior" else None)
    val_probs = _predict_sessions(res.model, split.standardizer, split.val, window)
    done = cfg.calibration
    if cfg.calibration == "validation":
        offset = fit_logit_offset(np.concatenate([p[s.com_ok] for s, p in zip(split.val, val_probs)]),
                                  np.concatenate([s.labels[s.com_ok] for s in split.val]))
        if offset is None:
            done = "none (the validation split has too few frames of a class to fit an offset)"
        else:
            apply_logit_offset(res.model, offset)
            res.logit_offset = offset
            val_probs = _predict_sessions(res.model, split.standardizer, split.val, window)
    labels = yt[yt != IGNORE_LABEL]
    return TrainedSplit(res, val_probs, done, int(len(xt)), int(len(xv)),
                        float(np.mean(labels)) if len(labels) else None)


def probs_file(folder: Path, model_cfg: ModelConfig, window: int, test_subject: str) -> Path:
    """Where ``run_nn_fold(save_probs=folder)`` writes one fold's probabilities."""
    return Path(folder) / f"{model_cfg.arch}_N{model_cfg.hidden}_l{model_cfg.layers}_T{window}_{test_subject}.npz"


def run_nn_fold(fold: Fold, model_cfg: ModelConfig, cfg: ExperimentConfig, window: int | None = None,
                progress: bool = True, save_probs: Path | None = None) -> tuple[dict, object]:
    """Train, calibrate and tune on the fold's training subjects, score on its test subject. ``save_probs``: a
    folder for the calibrated P(Fall Risk) per frame of every validation (``val0``, ...) and test (``test0``,
    ...) session, in the fold's order (:func:`probs_file`)."""
    window = cfg.window if window is None else window
    tr = train_and_calibrate(fold, model_cfg, cfg, window, progress,
                             f"{model_cfg.arch} N={model_cfg.hidden} l={model_cfg.layers} T={window} test={fold.test_subject}")
    res = tr.result
    monitor = cfg.monitor
    if cfg.tune_alarm:
        monitor, _ = tune_alarm(fold.val, tr.val_probs, monitor)
    probs = _predict_sessions(res.model, fold.standardizer, fold.test, window)
    if save_probs is not None:
        Path(save_probs).mkdir(parents=True, exist_ok=True)
        np.savez_compressed(probs_file(save_probs, model_cfg, window, fold.test_subject),
                            **{f"val{i}": p for i, p in enumerate(tr.val_probs)},
                            **{f"test{i}": p for i, p in enumerate(probs)})
    scores = _score(fold.test, probs=probs, monitor=monitor)
    if cfg.tune_alarm:  # what the fixed default alarm would have done with the same model (ablation)
        untuned = _score(fold.test, probs=probs, monitor=cfg.monitor)
        scores["untuned"] = {k: untuned[k] for k in EVENT_KEYS}
    # the legs-only question: the same alarm also published while the CoM is beyond the horizon
    legs_only = _score(fold.test, probs=probs, monitor=replace(monitor, alarm_beyond_horizon=True))
    scores["alarm_beyond_horizon"] = {k: legs_only[k] for k in EVENT_KEYS}
    scores["best_epoch"] = res.best_epoch
    scores["train_clips"] = tr.train_clips
    scores["calibration"] = tr.calibration
    scores["fall_risk_weight"] = res.fall_risk_weight
    scores["logit_offset"] = res.logit_offset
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
    bos = fit_bos_model(fold.train, cfg.thresholds)
    offsets = TibiaFootOffsets(bos.left_offset, bos.right_offset)
    foot_length, foot_width = bos.foot_length, bos.foot_width
    preds = []
    for s in fold.test:
        f = s.features
        preds.append(rule_based_labels(f[:, :2], f[:, 2:4], f[:, 4:6], np.rint(f[:, 6]).astype(int),
                                       foot_length, foot_width, offsets, cfg.thresholds))
    out = _score(fold.test, preds=preds)
    out["offsets"] = asdict(offsets)
    return out


def _summarise(per_fold: dict[str, dict]) -> dict:
    keys = ["auc", "f_score", "f_score_at_alarm_threshold", "accuracy", "precision", "recall", "episode_recall",
            "mean_delay_s", "false_alarms_per_min", "nuisance_stops_per_min", "unknown_share_of_safe", "ece",
            "coverage"]
    mean = {}
    for k in keys:
        vals = [v.get(k, np.nan) for v in per_fold.values()]
        vals = [x for x in vals if x is not None and np.isfinite(x)]
        mean[k] = float(np.mean(vals)) if vals else float("nan")
    out = {"per_subject": per_fold, "mean": mean, "events": pool_events(list(per_fold.values()))}
    for key in ("untuned", "alarm_beyond_horizon"):
        if all(key in v for v in per_fold.values()):
            out[f"events_{key}"] = pool_events([v[key] for v in per_fold.values()])
    return out


def pool_events(f: list[dict]) -> dict:
    """Event figures pooled over folds (every episode and Safe minute counts once)."""
    eps = sum(v["episodes"] for v in f)
    safe_min = sum(v["safe_minutes"] for v in f)
    delays = [v["mean_delay_s"] for v in f for _ in range(v["episodes_alarmed"]) if np.isfinite(v["mean_delay_s"])]
    pooled = {"episodes": eps, "episodes_alarmed": sum(v["episodes_alarmed"] for v in f),
              "episode_recall": sum(v["episodes_alarmed"] for v in f) / eps if eps else float("nan"),
              "mean_delay_s": float(np.mean(delays)) if delays else float("nan"),
              "false_alarms_per_min": sum(v["false_alarms_per_min"] * v["safe_minutes"] for v in f) / safe_min,
              "nuisance_stops_per_min": sum(v["nuisance_stops_per_min"] * v["safe_minutes"] for v in f) / safe_min,
              "bouts": sum(v.get("bouts", 0) for v in f),
              "bouts_alarmed": sum(v.get("bouts_alarmed", 0) for v in f),
              "unknown_share_of_safe": float(np.average([v["unknown_share_of_safe"] for v in f],
                                                        weights=[v["safe_minutes"] for v in f])),
              "safe_minutes": safe_min}
    pooled["bout_recall"] = pooled["bouts_alarmed"] / pooled["bouts"] if pooled["bouts"] else float("nan")
    return pooled


def _events_line(summary: dict) -> str:
    e = summary["events"]
    return (f"episodes {e['episodes_alarmed']}/{e['episodes']} (bouts {e['bouts_alarmed']}/{e['bouts']}), delay {e['mean_delay_s']:.2f} s, "
            f"{e['false_alarms_per_min']:.2f} false alarms and {e['nuisance_stops_per_min']:.2f} nuisance stops per "
            f"Safe min, UNKNOWN {100 * e['unknown_share_of_safe']:.1f} % of Safe frames")


def run_experiments(sessions: list[SessionData], tables: list[str], cfg: ExperimentConfig = ExperimentConfig(),
                    progress: bool = True, log=print, save_probs: Path | None = None) -> dict:
    t0 = time.monotonic()
    folds = make_folds(sessions, cfg)
    results: dict = {"config": cfg.to_dict(), "subjects": [f.test_subject for f in folds], "tables": {}}
    nn_cache: dict[tuple[str, int], dict] = {}

    def nn(name: str, window: int) -> dict:
        key = (name, window)
        if key not in nn_cache:
            per = {}
            for f in folds:
                per[f.test_subject], _ = run_nn_fold(f, ARCHITECTURES[name], cfg, window, progress, save_probs)
            nn_cache[key] = _summarise(per)
            log(f"  {name} T={window}: mean AUC {nn_cache[key]['mean']['auc']:.3f} "
                f"F {nn_cache[key]['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s); {_events_line(nn_cache[key])}")
        return nn_cache[key]

    if "architectures" in tables:
        results["tables"]["architectures"] = {name: nn(name, cfg.window) for name in ARCHITECTURES}
    if "windows" in tables:
        results["tables"]["windows"] = {f"T={w}": nn(CHOSEN, w) for w in (50, 100, 200)}
    if "baselines" in tables:
        rule = _summarise({f.test_subject: run_rule_fold(f, cfg) for f in folds})
        log(f"  rule-based: mean F {rule['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s); {_events_line(rule)}")
        svm = _summarise({f.test_subject: run_svm_fold(f, cfg) for f in folds})
        log(f"  SVM: mean AUC {svm['mean']['auc']:.3f} F {svm['mean']['f_score']:.3f} ({time.monotonic() - t0:.0f} s); "
            f"{_events_line(svm)}")
        results["tables"]["baselines"] = {"Rule-based": rule, "SVM": svm, "LSTM": nn(PLAIN_LSTM, cfg.window),
                                          "FC1+FC2+LSTM": nn(CHOSEN, cfg.window)}
    results["wall_s"] = time.monotonic() - t0
    return results
