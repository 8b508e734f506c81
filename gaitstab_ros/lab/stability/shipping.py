"""Training the shipped model (``gaitstab train``): all subjects of the benchmark, the chosen architecture.

Validation for model selection and for the alarm's threshold and hysteresis is the last 20 % of every
subject's session (never used for fitting); normalisation and augmentation use the training part only. Writes the bundle, the checksums that
``gaitstab doctor`` verifies, and the model card. The bundle's array file (what the nodes load, without torch)
is written with the torch weights; :func:`export_arrays` writes it again from the torch weights of an existing
bundle, without retraining (``gaitstab train --export-arrays``).
"""

from __future__ import annotations

import hashlib
import json
import platform
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from gaitstab_ros.stability.artifact import (FORMAT_VERSION, ModelFileError, array_entries, check_arrays,
                                            load_bundle, read_arrays, read_card, save_bundle, state_arrays,
                                            verify_card_checksum, verify_file, write_arrays, write_card)
from gaitstab_ros.lab.stability.experiments import (ALARM_KEYS, ARCHITECTURES, CHOSEN, ExperimentConfig,
                                                    _predict_sessions, split_for_training, train_and_calibrate,
                                                    tune_alarm)
from gaitstab_ros.stability.model import ModelConfig, build_model
from gaitstab_ros.lab.stability.session_data import SessionData

MODEL_NAME = "stability_fc_lstm"


def train_shipped(sessions: list[SessionData], out: Path, cfg: ExperimentConfig, progress: bool = True,
                  data_info: dict | None = None) -> dict:
    fold = split_for_training(sessions, cfg, np.random.default_rng(cfg.seed))
    model_cfg = ARCHITECTURES[CHOSEN]
    t0 = time.monotonic()
    tr = train_and_calibrate(fold, model_cfg, cfg, cfg.window, progress, "train shipped model")
    res = tr.result
    alarm, val_events = cfg.monitor, None
    if cfg.tune_alarm:
        alarm, val_events = tune_alarm(fold.val, tr.val_probs, cfg.monitor)
    meta = {
        "name": MODEL_NAME,
        "architecture": CHOSEN,
        "trained_on": data_info or {},
        "training": {**cfg.train.to_dict(), "window": cfg.window, "stride": cfg.stride,
                     "augment": asdict(cfg.augment), "thresholds": asdict(cfg.thresholds),
                     "train_clips": tr.train_clips, "val_clips": tr.val_clips, "best_epoch": res.best_epoch,
                     "fall_risk_weight": res.fall_risk_weight, "calibration": tr.calibration,
                     "logit_offset": res.logit_offset,
                     "history": res.history, "wall_s": round(time.monotonic() - t0, 1)},
        "subjects": sorted({s.subject for s in sessions}),
        # chosen on the validation split: config/stability_predictor.yaml carries these values
        "alarm": _alarm_entry(alarm, val_events),
        "train_label_share_fall_risk": tr.train_fall_risk_share,
        "software": {"torch": torch.__version__, "python": platform.python_version()},
    }
    weights, card = save_bundle(out, MODEL_NAME, res.model, model_cfg, fold.standardizer, cfg.window, meta)
    write_checksums(out)
    return {"weights": str(weights), "card": str(card), **meta}


def _alarm_entry(alarm, val_events: dict | None) -> dict:
    """The card's ``alarm``: the settings chosen on validation and what they gave there."""
    return {**{k: getattr(alarm, k) for k in ALARM_KEYS}, "validation_events": val_events}


def retune_alarm(sessions: list[SessionData], out: Path, cfg: ExperimentConfig) -> dict:
    """Choose the alarm again for the bundle in ``out`` (trained by :func:`train_shipped` on ``sessions``
    with ``cfg``): the same validation split, today's tuning rule; the weights are untouched. Rewrites the
    card's ``alarm`` entry and the checksums; returns it."""
    card = Path(out) / f"{MODEL_NAME}.json"
    bundle = load_bundle(card)
    fold = split_for_training(sessions, cfg, np.random.default_rng(cfg.seed))
    check_trained_on(bundle, fold, card)
    alarm, val_events = tune_alarm(fold.val, _predict_sessions(bundle.model, fold.standardizer, fold.val, bundle.window),
                                   cfg.monitor)
    doc = json.loads(card.read_text())
    doc["alarm"] = _alarm_entry(alarm, val_events)
    card.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")
    write_checksums(Path(out))
    return doc["alarm"]


def check_trained_on(bundle, split, card) -> None:
    """ValueError unless ``bundle``'s normalisation (statistics and BoS model) is the one of ``split``, the
    training split it is said to come from."""
    s = split.standardizer
    if not np.allclose(s.mean, bundle.standardizer.mean) or not np.allclose(s.std, bundle.standardizer.std) \
            or s.bos != bundle.standardizer.bos:
        raise ValueError(f"{card} was not trained on these sessions (normalisation differs): train it again")


def write_checksums(folder: Path) -> Path:
    """``SHA256SUMS`` over every shipped file in ``folder`` (what ``gaitstab doctor`` checks)."""
    lines = []
    for f in sorted(folder.iterdir()):
        if f.is_file() and f.name != "SHA256SUMS" and not f.name.startswith("."):
            lines.append(f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {f.name}")
    path = folder / "SHA256SUMS"
    path.write_text("\n".join(lines) + "\n")
    return path


def export_arrays(folder: Path, name: str = MODEL_NAME) -> Path:
    """Write ``<name>.npz`` in ``folder`` from the bundle's torch weights ``<name>.pt`` (no retraining) and
    name it in the card (format version 1 or 2 in, 2 out); renews ``SHA256SUMS``. The card and the weights
    are verified first (the card against ``SHA256SUMS``, the weights against the card), the bundle is loaded
    back through :func:`load_bundle` and its arrays compared with the weights, bit for bit. Returns the
    array file; ModelFileError if anything does not verify."""
    folder = Path(folder)
    card = folder / f"{name}.json"
    doc = read_card(card, versions=(1, FORMAT_VERSION))
    verify_card_checksum(card)
    weights = verify_file(card, doc, "weights_file", "weights_sha256")
    try:
        config = ModelConfig.from_dict(doc["model"])
        state = torch.load(weights, map_location="cpu", weights_only=True)
        model = build_model(config)
        model.load_state_dict(state, strict=True)
        arrays = state_arrays(model)
        check_arrays(arrays, config)
    except Exception as exc:
        first = str(exc).strip().splitlines()
        raise ModelFileError(f"weights {weights} cannot be exported ({type(exc).__name__}: "
                             f"{first[0] if first else ''})") from None
    path = write_arrays(folder / f"{name}.npz", arrays)
    back = read_arrays(path)
    if list(back) != list(arrays) or not all(
            back[k].dtype == a.dtype and back[k].shape == a.shape and np.array_equal(back[k], a)
            for k, a in arrays.items()):
        raise ModelFileError(f"{path} does not read back as the weights of {weights}")
    entries = array_entries(weights, path)
    out = {}
    for key, value in doc.items():
        if key == "weights_file":
            out.update(entries)
        elif key not in entries:
            out[key] = FORMAT_VERSION if key == "format_version" else value
    write_card(card, out)
    write_checksums(folder)
    load_bundle(card)  # the whole bundle as the nodes load it
    return path
