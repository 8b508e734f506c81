"""Training of the stability networks as in the paper (Sec. V-A "Implementation").

Adam (β1 = 0.9), learning rate 1e-3 divided by 10 after half of the epochs, weight decay 0.01, mini-batches
of 256 clips, cross-entropy at every time step. Seeded and reproducible on a given machine (fixed thread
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

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrainResult:
    model: nn.Module
    history: list[dict] = field(default_factory=list)
    best_epoch: int = -1


def _loss_over(model: nn.Module, x: torch.Tensor, y: torch.Tensor, batch: int) -> float:
    model.eval()
    total, n = 0.0, 0
    ce = nn.CrossEntropyLoss(reduction="sum", ignore_index=IGNORE_LABEL)
    with torch.inference_mode():
        for i in range(0, len(x), batch):
            logits, _ = model(x[i:i + batch])
            total += float(ce(logits.reshape(-1, 2), y[i:i + batch].reshape(-1)))
            n += int((y[i:i + batch] != IGNORE_LABEL).sum())
    return total / max(n, 1)


def train_model(model_cfg: ModelConfig, x_train: np.ndarray, y_train: np.ndarray,
                x_val: np.ndarray | None = None, y_val: np.ndarray | None = None,
                cfg: TrainConfig = TrainConfig(), progress: bool = True, desc: str = "train") -> TrainResult:
    """Train on standardised clips ``x`` (k, T, F) with labels ``y`` (k, T) ∈ {0, 1} (``IGNORE_LABEL``: padding)."""
    if len(x_train) == 0:
        raise ValueError("no training clips")
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = build_model(model_cfg)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, betas=(cfg.beta1, 0.999), weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=max(cfg.epochs // 2, 1), gamma=0.1)
    ce = nn.CrossEntropyLoss(ignore_index=IGNORE_LABEL)  # padded steps of short clips do not count
    xt, yt = torch.from_numpy(np.ascontiguousarray(x_train, np.float32)), torch.from_numpy(
        np.ascontiguousarray(y_train, np.int64))
    have_val = x_val is not None and len(x_val) > 0
    if have_val:
        xv, yv = torch.from_numpy(np.asarray(x_val, np.float32)), torch.from_numpy(np.asarray(y_val, np.int64))
    result = TrainResult(model)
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
