"""Torch-free runtime (issue 16, item 4): the nodes' import chain and the model loader never import torch; the
shipped array file holds the trained weights exactly and gives the torch model's probabilities; the loader
refuses an array file that is corrupt, unreadable or does not fit, with a clear message."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.stability.artifact import (CHECKSUMS, ModelFileError, load_bundle, read_arrays, save_bundle,
                                            write_arrays, write_card)
from gaitstab_ros.stability.features import N_FEATURES, N_RAW, Standardizer
from gaitstab_ros.stability.model import ModelConfig, parameter_shapes

ROOT = Path(__file__).resolve().parents[2]
CARD = ROOT / "models" / "stability_fc_lstm.json"
NODE_MODULES = ("gaitstab_nodes.stability_node", "gaitstab_nodes.leg_tracker_node",
                "gaitstab_nodes.com_estimator_node", "gaitstab_nodes.pose_detector_node")

# run in a fresh interpreter: this test process has torch loaded by other tests
_CHAIN = f"""
import sys
import numpy as np
for m in {NODE_MODULES!r}:
    __import__(m)
assert "torch" not in sys.modules, "importing the nodes loaded torch"
from gaitstab_ros.stability.artifact import load_bundle
from gaitstab_ros.stability.inference import make_predictor
bundle = load_bundle({str(CARD)!r})
p = make_predictor(bundle, "windowed", 1)
x = bundle.standardizer.mean[:-1].copy()  # a raw row (bos_excess is derived from it)
x[6] = 1.0  # a gait phase
print([p.step(x) for _ in range(3)][-1])
print("torch" in sys.modules, sorted(m for m in sys.modules if m.split(".")[0] == "torch")[:5])
"""


def test_node_import_chain_and_inference_leave_torch_out():
    res = subprocess.run([sys.executable, "-c", _CHAIN], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    prob, loaded = res.stdout.strip().splitlines()[-2:]
    assert 0.0 <= float(prob) <= 1.0
    assert loaded == "False []", loaded


def _torch_model_from_pt():
    import torch

    from gaitstab_ros.stability.model import build_model

    doc = json.loads(CARD.read_text())
    model = build_model(ModelConfig.from_dict(doc["model"]))
    model.load_state_dict(torch.load(CARD.parent / doc["weights_file"], map_location="cpu", weights_only=True))
    return model.eval()


def test_shipped_arrays_are_the_trained_weights_and_give_the_same_probabilities():
    from gaitstab_ros.stability.inference import WindowedPredictor
    from gaitstab_ros.stability.ring_lstm import RingWindowNet
    from gaitstab_ros.lab.stability.train import predict_sequence

    bundle = load_bundle(CARD)
    doc = json.loads(CARD.read_text())
    assert doc["arrays_file"] == "stability_fc_lstm.npz" and len(doc["arrays_sha256"]) == 64
    assert f"{doc['arrays_sha256']}  stability_fc_lstm.npz" in (CARD.parent / CHECKSUMS).read_text()
    model = _torch_model_from_pt()
    state = model.state_dict()
    assert list(bundle.arrays) == list(state)
    for k, v in state.items():  # bit for bit, float32 as trained
        assert bundle.arrays[k].dtype == v.numpy().dtype and np.array_equal(bundle.arrays[k], v.numpy()), k
    # a walk around the normalisation mean (smooth, a few std wide), longer than the window
    rng = np.random.default_rng(3)
    std = bundle.standardizer
    walk = np.cumsum(rng.normal(size=(260, N_RAW)) * 0.25, axis=0)
    seq = std.mean[:N_RAW] + std.std[:N_RAW] * (walk - walk.mean(0))  # raw rows; bos_excess is derived from them
    seq[:, 6] = np.clip(np.rint(seq[:, 6]), 0, 3)  # a gait phase
    reference = predict_sequence(model, std.transform(seq), bundle.window)  # torch, from the .pt
    wp = WindowedPredictor(bundle)  # numpy, from the .npz
    online = np.array([wp.step(r) for r in seq])
    assert np.ptp(reference) > 1e-3, np.ptp(reference)  # the comparison means something
    np.testing.assert_allclose(online, reference, atol=1e-6, rtol=0)
    # the numpy network from the arrays is the one the torch module gave before (from_model)
    a, b = RingWindowNet.from_arrays(bundle.arrays, "fc_lstm"), RingWindowNet.from_model(model)
    for x, y in zip([a.w_in, a.b_in, a.w_out, a.b_out, *a.w_rec, *a.b_rec],
                    [b.w_in, b.b_in, b.w_out, b.b_out, *b.w_rec, *b.b_rec]):
        assert np.array_equal(x, y)


def test_parameter_layout_is_the_torch_state_dict():
    import torch

    from gaitstab_ros.stability.model import build_model

    for cfg in (ModelConfig(), ModelConfig(hidden=8, layers=1), ModelConfig(arch="lstm", hidden=8, layers=3)):
        sd = build_model(cfg).state_dict()
        assert {k: tuple(v.shape) for k, v in sd.items()} == parameter_shapes(cfg)
        assert {v.dtype for k, v in sd.items() if not k.endswith("num_batches_tracked")} == {torch.float32}


def _bundle(folder: Path) -> Path:
    import torch

    from gaitstab_ros.stability.model import build_model

    cfg = ModelConfig(hidden=8)
    torch.manual_seed(0)
    save_bundle(folder, "m", build_model(cfg).eval(), cfg, Standardizer(np.zeros(N_FEATURES), np.ones(N_FEATURES)),
                20, {"note": "test"})
    return folder / "m.json"


def _rechecksum(card: Path) -> None:
    """Renew the card's checksum of its array file, and the card's in SHA256SUMS."""
    doc = json.loads(card.read_text())
    doc["arrays_sha256"] = hashlib.sha256((card.parent / doc["arrays_file"]).read_bytes()).hexdigest()
    write_card(card, doc)


def _rewrite_arrays(card: Path, arrays: dict) -> None:
    """Replace the array file and renew its checksums (a consistently checksummed, wrong file)."""
    write_arrays(card.parent / json.loads(card.read_text())["arrays_file"], arrays)
    _rechecksum(card)


def test_array_file_errors_are_clear(tmp_path):
    card = _bundle(tmp_path)
    good = dict(read_arrays(tmp_path / "m.npz"))
    assert load_bundle(card).meta["note"] == "test"
    npz = tmp_path / "m.npz"
    raw = npz.read_bytes()
    npz.write_bytes(raw[:-10] + b"0123456789")
    with pytest.raises(ModelFileError, match="arrays .* do not match the checksum"):
        load_bundle(card)
    npz.unlink()
    with pytest.raises(ModelFileError, match="m.npz named by m.json not found"):
        load_bundle(card)
    npz.write_bytes(raw)
    assert load_bundle(card).window == 20
    cases = [
        ({**good, "head.bias": good["head.bias"].astype(np.float64)}, "head.bias is float64"),
        ({**good, "head.bias": np.array([0.0, np.nan], np.float32)}, "head.bias has non-finite"),
        ({k: v for k, v in good.items() if k != "lstm.weight_hh_l1"}, r"missing arrays \['lstm.weight_hh_l1'\]"),
        ({**good, "extra": np.zeros(1, np.float32)}, r"unexpected arrays \['extra'\]"),
        ({**good, "head.weight": good["head.weight"].T.copy()}, r"head.weight has shape \(8, 2\)"),
    ]
    for arrays, message in cases:
        _rewrite_arrays(card, arrays)
        with pytest.raises(ModelFileError, match="do not fit the model") as err:
            load_bundle(card)
        assert err.match(message), (message, str(err.value))
    # pickled content is never read
    np.savez(npz, **{**good, "head.bias": np.array([object()], dtype=object)})
    _rechecksum(card)
    with pytest.raises(ModelFileError, match="cannot be read"):
        load_bundle(card)
    _rewrite_arrays(card, good)
    assert load_bundle(card).window == 20
    # the card's other checks stay: an edited (even re-checksummed) non-finite normalisation is refused
    doc = json.loads(card.read_text())
    write_card(card, {**doc, "normalisation": {**doc["normalisation"], "std": [float("nan")] * N_FEATURES}})
    with pytest.raises(ModelFileError, match="not finite"):
        load_bundle(card)


def test_a_card_without_arrays_says_how_to_export_them(tmp_path):
    from gaitstab_ros.lab.stability.shipping import export_arrays

    card = _bundle(tmp_path)
    v2 = json.loads(card.read_text())
    before = load_bundle(card).arrays
    v1 = {k: v for k, v in v2.items() if not k.startswith("arrays_")}
    write_card(card, {**v1, "format_version": 1})
    (tmp_path / "m.npz").unlink()
    with pytest.raises(ModelFileError, match="format version 1.*--export-arrays"):
        load_bundle(card)
    write_card(card, {**v1})  # version 2 without the array file's entries
    with pytest.raises(ModelFileError, match="incomplete: no 'arrays_file'.*--export-arrays"):
        load_bundle(card)
    write_card(card, {**v1, "format_version": 1})
    assert export_arrays(tmp_path, "m") == tmp_path / "m.npz"
    after = load_bundle(card)
    assert after.meta["format_version"] == 2 and after.meta["note"] == "test"
    assert list(after.arrays) == list(before) and all(np.array_equal(after.arrays[k], v) for k, v in before.items())
    assert json.loads(card.read_text())["arrays_sha256"] == v2["arrays_sha256"]  # the same bytes as save_bundle's
    # the torch weights must match the card before anything is exported
    (tmp_path / "m.pt").write_bytes(b"not a torch file")
    with pytest.raises(ModelFileError, match="weights .* do not match the checksum"):
        export_arrays(tmp_path, "m")


def test_torch_model_is_built_from_the_arrays_on_demand(tmp_path):
    import torch

    bundle = load_bundle(_bundle(tmp_path))
    m = bundle.model
    assert m is bundle.model and not m.training
    for k, v in m.state_dict().items():
        assert torch.equal(v, torch.from_numpy(np.array(bundle.arrays[k])))
