"""The shipped stability model: weights + normalisation + configuration, verified when loaded.

A bundle is three files in one folder: ``<name>.npz`` (the network's ``state_dict`` as numpy arrays named by
parameter, float32 as trained, batch-norm counters int64; read with ``allow_pickle=False``: what inference
loads), ``<name>.pt`` (the same ``state_dict`` saved by torch: the training artefact, never deserialised when
loading) and ``<name>.json`` (format version, model and training configuration, feature layout,
normalisation statistics, window, both files' names and sha256, metrics), with their checksums in the
folder's ``SHA256SUMS`` (which ``gaitstab doctor`` checks too). Loading checks every one of those, the card
itself against ``SHA256SUMS`` (an edited normalisation or window would otherwise load and change every
decision), the arrays' names, shapes, dtypes and finiteness against the configuration, and raises
:class:`ModelFileError` with a message that says what is wrong and how to rebuild.

Loading imports no torch (the nodes run numpy inference); ``ModelBundle.model`` builds the torch module from
the arrays on first use, for training, experiments and the torch reference predictors.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from gaitstab_ros.stability.features import FEATURES, Standardizer
from gaitstab_ros.stability.model import ModelConfig, parameter_shapes

FORMAT_VERSION = 2  # 2: the card names the array file (1: torch weights only)
REBUILD_HINT = "rebuild it with `gaitstab train`"
EXPORT_HINT = "export the array file with `gaitstab train --export-arrays` (no retraining)"
CHECKSUMS = "SHA256SUMS"
_COUNTER = "num_batches_tracked"  # the only integer entries of a state_dict (batch-norm counters)


class ModelFileError(RuntimeError):
    """The model bundle is missing, corrupt, or does not match this code."""


@dataclass
class ModelBundle:
    config: ModelConfig
    standardizer: Standardizer
    window: int
    arrays: dict[str, np.ndarray]  # the state_dict, as loaded from the array file (read-only)
    meta: dict = field(default_factory=dict)
    _model: object = field(default=None, init=False, repr=False, compare=False)

    @property
    def model(self):
        """The network as a torch module in eval mode, built from :attr:`arrays` on first use (imports torch)."""
        if self._model is None:
            self._model = model_from_arrays(self.config, self.arrays)
        return self._model


def model_from_arrays(config: ModelConfig, arrays: Mapping[str, np.ndarray]):
    """A torch module for ``config`` with the parameters ``arrays`` (eval mode; imports torch)."""
    import torch

    from gaitstab_ros.stability.model import build_model

    model = build_model(config)
    model.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in arrays.items()}, strict=True)
    return model.eval()


def state_arrays(model) -> dict[str, np.ndarray]:
    """A torch module's ``state_dict`` as numpy arrays (copies, dtypes as they are: float32 as trained)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in model.state_dict().items()}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_arrays(path: Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """``arrays`` as an uncompressed ``.npz`` that ``np.load(path, allow_pickle=False)`` reads; byte for byte
    the same file for the same arrays (fixed member order and time stamps), so its sha256 is reproducible."""
    path = Path(path)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as z:
        for name, value in arrays.items():
            a = np.asarray(value)
            if a.dtype == object:
                raise ValueError(f"array {name} has dtype object: the array file holds numbers only")
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(a, order="C"), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), member.getvalue())
    path.write_bytes(buf.getvalue())
    return path


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` (no pickle); read-only."""
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    for a in out.values():
        a.flags.writeable = False
    return out


def check_arrays(arrays: Mapping[str, np.ndarray], config: ModelConfig) -> None:
    """ValueError unless ``arrays`` are exactly the parameters of ``config``'s network: names, shapes,
    float32 (int64 batch-norm counters), all finite."""
    want = parameter_shapes(config)
    missing, extra = sorted(set(want) - set(arrays)), sorted(set(arrays) - set(want))
    if missing or extra:
        raise ValueError(f"missing arrays {missing[:4]}{' ...' if len(missing) > 4 else ''}, unexpected arrays "
                         f"{extra[:4]}{' ...' if len(extra) > 4 else ''}")
    for name, shape in want.items():
        a = arrays[name]
        if a.shape != shape:
            raise ValueError(f"array {name} has shape {a.shape}, the model needs {shape}")
        kind = np.int64 if name.endswith(_COUNTER) else np.float32
        if a.dtype != kind:
            raise ValueError(f"array {name} is {a.dtype}, the model's is {np.dtype(kind)}")
        if kind is np.float32 and not np.all(np.isfinite(a)):
            raise ValueError(f"array {name} has non-finite values")


def save_bundle(folder: Path | str, name: str, model, config: ModelConfig, standardizer: Standardizer,
                window: int, meta: dict | None = None) -> tuple[Path, Path]:
    """Write ``<name>.pt``, ``<name>.npz`` and ``<name>.json`` of a torch ``model`` (imports torch) and
    add them to the folder's ``SHA256SUMS``; returns (weights, card)."""
    import torch

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    weights, arrays, card = folder / f"{name}.pt", folder / f"{name}.npz", folder / f"{name}.json"
    state = {k: v.detach().clone().contiguous() for k, v in model.state_dict().items()}
    torch.save(state, weights)
    values = {k: v.cpu().numpy() for k, v in state.items()}
    check_arrays(values, config)
    write_arrays(arrays, values)
    doc = {
        "format_version": FORMAT_VERSION,
        "model": config.to_dict(),
        "window": int(window),
        "normalisation": standardizer.to_dict(),
        **array_entries(weights, arrays),
        **(meta or {}),
    }
    write_card(card, doc)
    return weights, card


def array_entries(weights: Path, arrays: Path) -> dict:
    """The card's entries that name the weight files and their checksums."""
    return {"weights_file": weights.name, "weights_sha256": _sha256(weights),
            "arrays_file": arrays.name, "arrays_sha256": _sha256(arrays),
            "arrays_format": "npz: the state_dict, one array per parameter name, float32 (batch-norm counters "
                             "int64); np.load(..., allow_pickle=False)"}


def write_card(card: Path, doc: dict) -> None:
    """Write the card and renew the checksums of the card and of the files it names in ``SHA256SUMS``."""
    card.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")
    folder = card.parent
    sums = _read_checksums(folder)
    for key in ("weights_file", "arrays_file"):
        if doc.get(key) and (folder / doc[key]).is_file():
            sums[doc[key]] = _sha256(folder / doc[key])
    sums[card.name] = _sha256(card)
    (folder / CHECKSUMS).write_text("".join(f"{d}  {n}\n" for n, d in sorted(sums.items())))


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


def read_card(card_path: Path | str, versions: tuple[int, ...] = (FORMAT_VERSION,)) -> dict:
    """The card's JSON, if it exists, parses and has one of ``versions``; ModelFileError otherwise."""
    card_path = Path(card_path)
    if not card_path.is_file():
        raise ModelFileError(f"model file {card_path} not found; {REBUILD_HINT}")
    try:
        doc = json.loads(card_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"model file {card_path} is not valid JSON ({exc}); {REBUILD_HINT}") from None
    version = doc.get("format_version") if isinstance(doc, dict) else None
    if version not in versions:
        hint = EXPORT_HINT if version == 1 else REBUILD_HINT
        raise ModelFileError(f"model file {card_path} has format version {version}, this code reads version "
                             f"{FORMAT_VERSION}; {hint}")
    return doc


def verify_file(card_path: Path, doc: dict, file_key: str, sha_key: str) -> Path:
    """The file the card names under ``file_key``, present and matching the card's ``sha_key``."""
    try:
        path, want = card_path.parent / doc[file_key], doc[sha_key]
    except (KeyError, TypeError) as exc:
        hint = EXPORT_HINT if file_key == "arrays_file" else REBUILD_HINT
        raise ModelFileError(f"model file {card_path} is incomplete: no {exc}; {hint}") from None
    what = file_key.split("_")[0]  # weights | arrays
    hint = (f"export it again from the torch weights with `gaitstab train --export-arrays`, or {REBUILD_HINT}"
            if what == "arrays" else REBUILD_HINT)
    if not path.is_file():
        raise ModelFileError(f"{what} {path} named by {card_path.name} not found; {hint}")
    if _sha256(path) != want:
        raise ModelFileError(f"{what} {path} do not match the checksum in {card_path.name} "
                             f"(corrupt or replaced file); {hint}")
    return path


def verify_card_checksum(card_path: Path) -> None:
    """The card is listed in its folder's ``SHA256SUMS`` and matches it."""
    listed = _read_checksums(card_path.parent)
    if card_path.name not in listed:
        raise ModelFileError(f"model card {card_path} is not listed in {card_path.parent / CHECKSUMS}: its "
                             f"normalisation and configuration cannot be verified; {REBUILD_HINT}")
    if _sha256(card_path) != listed[card_path.name]:
        raise ModelFileError(f"model card {card_path} does not match its checksum in {CHECKSUMS} (edited or corrupt: "
                             f"normalisation, window or configuration changed); {REBUILD_HINT}")


def load_bundle(card_path: Path | str) -> ModelBundle:
    """Load ``<name>.json`` and its arrays (no torch); every mismatch is a ModelFileError."""
    card_path = Path(card_path)
    doc = read_card(card_path)
    try:
        config = ModelConfig.from_dict(doc["model"])
        standardizer = Standardizer.from_dict(doc["normalisation"])
        window = int(doc["window"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"model file {card_path} is incomplete or does not match this code "
                             f"(features {list(FEATURES)}): {exc}; {REBUILD_HINT}") from None
    if window < 1:
        raise ModelFileError(f"model file {card_path}: window must be positive")
    verify_file(card_path, doc, "weights_file", "weights_sha256")  # the training artefact: checksum only
    path = verify_file(card_path, doc, "arrays_file", "arrays_sha256")
    try:
        arrays = read_arrays(path)
    except Exception as exc:  # zip, npy header or pickled content: all "cannot be read"
        raise ModelFileError(f"arrays {path} cannot be read ({type(exc).__name__}: {exc}); {REBUILD_HINT}") from None
    try:
        check_arrays(arrays, config)
    except ValueError as exc:
        raise ModelFileError(f"arrays {path} do not fit the model {config.to_dict()}: {exc}; {REBUILD_HINT}") from None
    verify_card_checksum(card_path)
    meta = {k: v for k, v in doc.items() if k not in ("model", "normalisation")}
    return ModelBundle(config, standardizer, window, arrays, meta)
