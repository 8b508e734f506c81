"""The shipped stability model: weights + normalisation + configuration, verified when loaded.

A bundle is two files in one folder: ``<name>.pt`` (a torch ``state_dict``, loaded with
``weights_only=True``) and ``<name>.json`` (format version, model and training configuration, feature
layout, normalisation statistics, window, the weights' sha256, metrics), with their checksums in the
folder's ``SHA256SUMS`` (which ``gaitstab doctor`` checks too). Loading checks every one of those, the card
itself against ``SHA256SUMS`` (an edited normalisation or window would otherwise load and change every
decision), and raises :class:`ModelFileError` with a message that says what is wrong and how to rebuild.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch import nn

from gaitstab_ros.stability.features import FEATURES, Standardizer
from gaitstab_ros.stability.model import ModelConfig, build_model

FORMAT_VERSION = 1
REBUILD_HINT = "rebuild it with `gaitstab train`"
CHECKSUMS = "SHA256SUMS"


class ModelFileError(RuntimeError):
    """The model bundle is missing, corrupt, or does not match this code."""


@dataclass
class ModelBundle:
    model: nn.Module
    config: ModelConfig
    standardizer: Standardizer
    window: int
    meta: dict = field(default_factory=dict)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_bundle(folder: Path | str, name: str, model: nn.Module, config: ModelConfig, standardizer: Standardizer,
                window: int, meta: dict | None = None) -> tuple[Path, Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    weights, card = folder / f"{name}.pt", folder / f"{name}.json"
    state = {k: v.detach().clone().contiguous() for k, v in model.state_dict().items()}
    torch.save(state, weights)
    doc = {
        "format_version": FORMAT_VERSION,
        "model": config.to_dict(),
        "window": int(window),
        "normalisation": standardizer.to_dict(),
        "weights_file": weights.name,
        "weights_sha256": _sha256(weights),
        **(meta or {}),
    }
    card.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")
    sums = _read_checksums(folder)
    sums.update({weights.name: _sha256(weights), card.name: _sha256(card)})
    (folder / CHECKSUMS).write_text("".join(f"{d}  {n}\n" for n, d in sorted(sums.items())))
    return weights, card


def _read_checksums(folder: Path) -> dict[str, str]:
    """{file name: sha256} of the folder's ``SHA256SUMS`` (empty if there is none; malformed lines skipped)."""
    path = folder / CHECKSUMS
    if not path.is_file():
        return {}
    out = {}
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) == 2 and not line.startswith("#"):
            out[parts[1].lstrip("*")] = parts[0]
    return out


def load_bundle(card_path: Path | str) -> ModelBundle:
    """Load ``<name>.json`` and its weights; every mismatch is a ModelFileError."""
    card_path = Path(card_path)
    if not card_path.is_file():
        raise ModelFileError(f"model file {card_path} not found; {REBUILD_HINT}")
    try:
        doc = json.loads(card_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"model file {card_path} is not valid JSON ({exc}); {REBUILD_HINT}") from None
    if not isinstance(doc, dict) or doc.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"model file {card_path} has format version {doc.get('format_version') if isinstance(doc, dict) else None}, "
                             f"this code reads version {FORMAT_VERSION}; {REBUILD_HINT}")
    try:
        config = ModelConfig.from_dict(doc["model"])
        standardizer = Standardizer.from_dict(doc["normalisation"])
        window = int(doc["window"])
        weights = card_path.parent / doc["weights_file"]
        want = doc["weights_sha256"]
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"model file {card_path} is incomplete or does not match this code "
                             f"(features {list(FEATURES)}): {exc}; {REBUILD_HINT}") from None
    if window < 1:
        raise ModelFileError(f"model file {card_path}: window must be positive")
    if not weights.is_file():
        raise ModelFileError(f"weights {weights} named by {card_path.name} not found; {REBUILD_HINT}")
    if _sha256(weights) != want:
        raise ModelFileError(f"weights {weights} do not match the checksum in {card_path.name} "
                             f"(corrupt or replaced file); {REBUILD_HINT}")
    try:
        state = torch.load(weights, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ModelFileError(f"weights {weights} cannot be read ({type(exc).__name__}: {exc}); {REBUILD_HINT}") from None
    model = build_model(config)
    try:
        model.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        first = str(exc).strip().splitlines()
        raise ModelFileError(f"weights {weights} do not fit the model {config.to_dict()}: "
                             f"{first[0] if first else exc}; {REBUILD_HINT}") from None
    model.eval()
    listed = _read_checksums(card_path.parent)
    if card_path.name not in listed:
        raise ModelFileError(f"model card {card_path} is not listed in {card_path.parent / CHECKSUMS}: its "
                             f"normalisation and configuration cannot be verified; {REBUILD_HINT}")
    if _sha256(card_path) != listed[card_path.name]:
        raise ModelFileError(f"model card {card_path} does not match its checksum in {CHECKSUMS} (edited or corrupt: "
                             f"normalisation, window or configuration changed); {REBUILD_HINT}")
    meta = {k: v for k, v in doc.items() if k not in ("model", "normalisation")}
    return ModelBundle(model, config, standardizer, window, meta)
