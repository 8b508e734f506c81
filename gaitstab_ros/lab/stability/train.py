"""Training of the stability networks as in the paper (Sec. V-A "Implementation").

Adam (β1 = 0.9), learning rate 1e-3 divided by 10 after half of the epochs, weight decay 0.01, mini-batches
of 256 clips, cross-entropy at every time step.

Beyond the paper (issue 14): Fall Risk frames are rare (8 % of the benchmark), so the cross-entropy can weight
the classes (``class_weight``: "balanced" weights Fall Risk by n_safe / n_fall_risk of the training clips,
"sqrt" by its square root). Weights and augmentation both move the prior the network learns away from the
real one. Two ways to undo that, both a shift of the output layer's Fall Risk bias (so nothing changes at
inference):

- ``reference_prior`` (the Fall Risk share of the *unaugmented* training frames): the log-odds shift between
  the prior seen in training (weighted) and the reference (prior correction, Saerens et al. 2002). It assumes
  that weights and augmentation change only the prior, not what the frames look like in each class, and that
  the kept epoch is calibrated to the training prior. Neither holds here: the epoch is selected on the
  *unweighted* validation loss, which already favours outputs calibrated to the real prior, and on the
  validation frames the formula's shift (-2.1 log-odds for the shipped model of 18 Dec) was answered by a
  fitted one of +2.0 (docs/results.md, "Issue 14, 18 Dec (later)").
- :func:`fit_logit_offset`: the shift that maximises the likelihood of the validation frames' labels, as the
  node would score them (the default of the experiments and of ``gaitstab train``).

Seeded and reproducible on a given machine (fixed thread
count, deterministic algorithms). Model selection keeps the epoch with the lowest loss on a validation
split made from the *training* subjects only; the caller never passes the test subject here.
"""

from __future__ import annotations

import copy
import sys
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn

from gaitstab_ros.stability.alarm import logit
from gaitstab_ros.stability.features import IGNORE_LABEL
from gaitstab_ros.stability.model import ModelConfig, build_model


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 30
    batch_size: int = 256
    lr: float = 1e-3
    beta1: float = 0.9
    weight_decay: float = 0.01
    seed: int = 0
    threads: int = 1  # fixed so that results do not depend on the machine's core count
    class_weight: str = "none"  # none | balanced | sqrt (see the module docstring)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrainResult:
    model: nn.Module
    history: list[dict] = field(default_factory=list)
    best_epoch: int = -1
    fall_risk_weight: float = 1.0
    logit_offset: float = 0.0  # added to the Fall Risk log-odds (prior correction); already in the weights


CLASS_WEIGHTS = ("none", "balanced", "sqrt")


def fall_risk_weight(y: np.ndarray, mode: str) -> float:
    """Weight of the Fall Risk class in the cross-entropy (Safe: 1) for training labels ``y``."""
    if mode not in CLASS_WEIGHTS:
        raise ValueError(f"class_weight must be one of {CLASS_WEIGHTS}, got {mode!r}")
    y = np.asarray(y).reshape(-1)
    n1, n0 = int(np.sum(y == 1)), int(np.sum(y == 0))
    if mode == "none" or n1 == 0 or n0 == 0:
        return 1.0
    w = n0 / n1
    return float(np.sqrt(w) if mode == "sqrt" else w)


def prior_offset(y_train: np.ndarray, weight: float, reference_prior: float) -> float:
    """Log-odds shift from the effective training prior (labels ``y_train`` with Fall Risk weighted by
    ``weight``) to ``reference_prior``."""
    y = np.asarray(y_train).reshape(-1)
    n1, n0 = float(np.sum(y == 1)) * weight, float(np.sum(y == 0))
    if n1 <= 0 or n0 <= 0:
        return 0.0
    return logit(reference_prior) - logit(n1 / (n0 + n1))


MIN_CALIBRATION_FALL_RISK = 20  # Fall Risk frames a validation split needs for a fitted offset
MAX_LOGIT_OFFSET = 8.0  # |offset| bound [log-odds]: beyond it the fit is degenerate (nearly separable frames)


def fit_logit_offset(probs: np.ndarray, labels: np.ndarray) -> float | None:
    """The log-odds shift ``d`` that maximises the likelihood of ``labels`` (0/1) under
    sigmoid(logit(``probs``) + d): an intercept-only (Platt) recalibration. ``None`` when the frames hold fewer
    than :data:`MIN_CALIBRATION_FALL_RISK` Fall Risk or Safe frames (no fit; the caller keeps the model as it
    is). Convex in ``d``; bounded to ±:data:`MAX_LOGIT_OFFSET`."""
    from scipy.optimize import minimize_scalar

    p = np.asarray(probs, np.float64).reshape(-1)
    y = np.asarray(labels).reshape(-1).astype(np.float64)
    keep = np.isfinite(p)
    p, y = p[keep], y[keep]
    n1 = float(y.sum())
    if n1 < MIN_CALIBRATION_FALL_RISK or len(y) - n1 < MIN_CALIBRATION_FALL_RISK:
        return None
    z = np.log(np.clip(p, 1e-7, 1 - 1e-7)) - np.log(np.clip(1 - p, 1e-7, 1 - 1e-7))

    def nll(d: float) -> float:  # mean negative log-likelihood, written stably: log(1 + e^-s) = logaddexp(0, -s)
        s = z + d
        return float(np.mean(y * np.logaddexp(0.0, -s) + (1 - y) * np.logaddexp(0.0, s)))

    r = minimize_scalar(nll, bounds=(-MAX_LOGIT_OFFSET, MAX_LOGIT_OFFSET), method="bounded",
                        options={"xatol": 1e-6})
    return float(r.x)


def apply_logit_offset(model: nn.Module, offset: float) -> None:
    """Add ``offset`` to the Fall Risk log-odds of ``model`` (its output layer's class-1 bias)."""
    with torch.no_grad():
        model.head.bias[1] += float(offset)


def _loss_over(model: nn.Module, x: torch.Tensor, y: torch.Tensor, batch: int, w1: float = 1.0) -> float:
    """Mean (class-weighted) cross-entropy over the non-padded steps."""
    model.eval()
    total, n = 0.0, 0.0
    ce = nn.CrossEntropyLoss(weight=torch.tensor([1.0, w1]), reduction="sum", ignore_index=IGNORE_LABEL)
    with torch.inference_mode():
        for i in range(0, len(x), batch):
            logits, _ = model(x[i:i + batch])
            total += float(ce(logits.reshape(-1, 2), y[i:i + batch].reshape(-1)))
            yb = y[i:i + batch]
            n += float((yb == 0).sum()) + w1 * float((yb == 1).sum())
    return total / max(n, 1)


def train_model(model_cfg: ModelConfig, x_train: np.ndarray, y_train: np.ndarray,
                x_val: np.ndarray | None = None, y_val: np.ndarray | None = None,
                cfg: TrainConfig = TrainConfig(), progress: bool = True, desc: str = "train",
                reference_prior: float | None = None) -> TrainResult:
    """Train on standardised clips ``x`` (k, T, F) with labels ``y`` (k, T) ∈ {0, 1} (``IGNORE_LABEL``: padding).
    With ``reference_prior`` the trained model's prior is corrected to it (module docstring)."""
    if len(x_train) == 0:
        raise ValueError("no training clips")
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = build_model(model_cfg)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, betas=(cfg.beta1, 0.999), weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=max(cfg.epochs // 2, 1), gamma=0.1)
    w1 = fall_risk_weight(y_train[y_train != IGNORE_LABEL], cfg.class_weight)
    # padded steps of short clips do not count; with weights the loss is the weighted mean (torch's rule)
    ce = nn.CrossEntropyLoss(weight=torch.tensor([1.0, w1]), ignore_index=IGNORE_LABEL)
    xt, yt = torch.from_numpy(np.ascontiguousarray(x_train, np.float32)), torch.from_numpy(
        np.ascontiguousarray(y_train, np.int64))
    have_val = x_val is not None and len(x_val) > 0
    if have_val:
        xv, yv = torch.from_numpy(np.asarray(x_val, np.float32)), torch.from_numpy(np.asarray(y_val, np.int64))
    result = TrainResult(model, fall_risk_weight=w1)
    best = (np.inf, None)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.epochs, desc=desc, file=sys.stderr, leave=False)
    for epoch in range(cfg.epochs):
        model.train()
        order = rng.permutation(len(xt))
        total, batches = 0.0, 0
        for i in range(0, len(order), cfg.batch_size):
            idx = torch.from_numpy(order[i:i + cfg.batch_size])
            if len(idx) < 2:  # batch norm needs more than one sample
                continue
            logits, _ = model(xt[idx])
            loss = ce(logits.reshape(-1, 2), yt[idx].reshape(-1))
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach())
            batches += 1
        sched.step()
        row = {"epoch": epoch, "train_loss": total / max(batches, 1), "lr": opt.param_groups[0]["lr"]}
        if have_val:
            # selection on the plain (unweighted) loss: the validation split has the real prior. The weighted
            # loss bottoms out within the first epochs (best epochs 5-8 of 40 in the LOSO folds, 17 Dec) as the
            # weights push the Fall Risk logits up, long before the network has learnt the gait.
            row["val_loss"] = _loss_over(model, xv, yv, 1024)
            if row["val_loss"] < best[0]:
                best = (row["val_loss"], copy.deepcopy(model.state_dict()))
                result.best_epoch = epoch
        result.history.append(row)
        if bar is not None:
            bar.set_postfix(loss=f"{row['train_loss']:.3f}", val=f"{row.get('val_loss', float('nan')):.3f}")
            bar.update(1)
    if bar is not None:
        bar.close()
    if best[1] is not None:
        model.load_state_dict(best[1])
    else:
        result.best_epoch = cfg.epochs - 1
    if reference_prior is not None:
        result.logit_offset = prior_offset(y_train[y_train != IGNORE_LABEL], w1, reference_prior)
        apply_logit_offset(model, result.logit_offset)
    model.eval()
    return result


def predict_clips(model: nn.Module, x: np.ndarray, batch: int = 512) -> np.ndarray:
    """P(Fall Risk) at every step of every clip: (k, T)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, len(x), batch):
            logits, _ = model(torch.from_numpy(np.asarray(x[i:i + batch], np.float32)))
            out.append(torch.softmax(logits, -1)[..., 1].numpy())
    return np.concatenate(out) if out else np.zeros((0, x.shape[1] if x.ndim > 1 else 0))


def predict_sequence(model: nn.Module, x: np.ndarray, window: int) -> np.ndarray:
    """P(Fall Risk) per frame of one continuous sequence (n, F), each from the window ending there.

    The first ``window - 1`` frames use the frames so far (as the node does while warming up). This is
    the windowed model exactly: frame t sees frames max(0, t - window + 1) .. t.
    """
    n = len(x)
    probs = np.empty(n, np.float32)
    model.eval()
    xt = torch.from_numpy(np.asarray(x, np.float32))
    with torch.inference_mode():
        head = min(window, n)
        logits, _ = model(xt[None, :head])
        probs[:head] = torch.softmax(logits[0], -1)[:, 1].numpy()
        if n > window:
            idx = torch.arange(window)[None, :] + torch.arange(1, n - window + 1)[:, None]
            for i in range(0, idx.shape[0], 512):
                logits, _ = model(xt[idx[i:i + 512]])
                probs[window + i: window + i + logits.shape[0]] = torch.softmax(logits[:, -1], -1)[:, 1].numpy()
    return probs
