"""Stability networks: shapes, causality, learning, bundles that refuse to load when wrong."""

import json

import numpy as np
import pytest
import torch

from gaitstab_ros.stability.artifact import ModelFileError, load_bundle, save_bundle
from gaitstab_ros.stability.features import IGNORE_LABEL, N_FEATURES, N_RAW, BosModel, Standardizer, make_clips
from gaitstab_ros.stability.inference import StreamingPredictor, TorchWindowedPredictor, WindowedPredictor
from gaitstab_ros.stability.model import ModelConfig, build_model
from gaitstab_ros.lab.stability.train import (MIN_CALIBRATION_FALL_RISK, TrainConfig, apply_logit_offset,
                                              fit_logit_offset, predict_clips, predict_sequence, train_model)

ARCHS = [ModelConfig(arch="fc_lstm", hidden=16, layers=2), ModelConfig(arch="lstm", hidden=16, layers=1)]


@pytest.mark.parametrize("cfg", ARCHS, ids=lambda c: c.arch)
def test_shapes_and_causality(cfg):
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    x = torch.randn(3, 50, N_FEATURES)
    logits, _ = model(x)
    assert logits.shape == (3, 50, 2)
    t = 29
    x2 = x.clone()
    x2[:, t + 1:] = torch.randn(3, 50 - t - 1, N_FEATURES) * 10
    logits2, _ = model(x2)
    torch.testing.assert_close(logits[:, : t + 1], logits2[:, : t + 1])
    assert not torch.allclose(logits[:, t + 1:], logits2[:, t + 1:])


def test_paper_architecture_sizes():
    m = build_model(ModelConfig())  # N = 128, 2 layers
    assert m.encoder[0].out_features == 512 and m.encoder[4].out_features == 256
    assert m.lstm.hidden_size == 128 and m.lstm.num_layers == 2
    assert m.encoder[3].p == pytest.approx(0.7)


def _raw_rows(rng, n, scale=1.0):
    """Random raw feature rows (n, N_RAW) with a valid gait phase (0..3) in the phase column."""
    x = rng.normal(size=(n, N_RAW)) * scale
    x[:, 6] = rng.integers(0, 4, n)
    return x


def _separable(n_seq=40, length=120, seed=0, width=N_RAW):
    """Label 1 whenever feature 0 (a smooth random walk) is above 0: learnable per frame. ``width``: N_RAW
    for raw rows, N_FEATURES for network inputs."""
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for _ in range(n_seq):
        x = rng.normal(size=(length, width)) * 0.3
        x[:, 0] = np.cumsum(rng.normal(size=length)) * 0.3
        xs.append(x)
        ys.append((x[:, 0] > 0).astype(int))
    return xs, ys


def test_short_runs_give_one_padded_clip_from_min_length():
    x = np.arange(30 * N_FEATURES, dtype=float).reshape(30, N_FEATURES)
    y = np.arange(30) % 2
    assert make_clips(x, y, 40, 10)[0].shape == (0, 40, N_FEATURES)  # no min_length: dropped
    assert make_clips(x, y, 40, 10, min_length=31)[0].shape == (0, 40, N_FEATURES)
    cx, cy = make_clips(x, y, 40, 10, min_length=20)
    assert cx.shape == (1, 40, N_FEATURES) and cy.shape == (1, 40)
    np.testing.assert_array_equal(cx[0, :30], x)
    np.testing.assert_array_equal(cy[0, :30], y)
    assert np.all(cx[0, 30:] == 0) and np.all(cy[0, 30:] == IGNORE_LABEL)
    cx, cy = make_clips(np.zeros((95, N_FEATURES)), np.zeros(95), 40, 25, min_length=20)
    assert cx.shape[0] == 3 and not np.any(cy == IGNORE_LABEL)  # long runs: full clips only


def test_padded_steps_carry_no_label():
    """Padded steps are left out of the loss (finite on clips that are mostly padding); giving them a label
    instead changes the training. (Their zero features still enter the batch-norm statistics in training.)"""
    xs, ys = _separable(n_seq=12, length=30, width=N_FEATURES)
    clips = [make_clips(a, b, 40, 10, min_length=20) for a, b in zip(xs, ys)]
    x = np.concatenate([c[0] for c in clips])
    y = np.concatenate([c[1] for c in clips])
    cfg = TrainConfig(epochs=2, batch_size=4, seed=0)
    a = train_model(ModelConfig(hidden=8), x, y, x, y, cfg, progress=False)
    assert all(np.isfinite(h["train_loss"]) and np.isfinite(h["val_loss"]) for h in a.history)
    y_labelled = np.where(y == IGNORE_LABEL, 1, y)
    c = train_model(ModelConfig(hidden=8), x, y_labelled, x, y_labelled, cfg, progress=False)
    assert any(not torch.equal(v, c.model.state_dict()[k]) for k, v in a.model.state_dict().items())


def test_training_learns_a_separable_problem():
    xs, ys = _separable()
    std = Standardizer.fit(np.concatenate(xs), BosModel(enabled=False))
    clips = [make_clips(std.transform(x), y, 40, 20) for x, y in zip(xs, ys)]
    x = np.concatenate([c[0] for c in clips])
    y = np.concatenate([c[1] for c in clips])
    res = train_model(ModelConfig(hidden=16), x[:-20], y[:-20], x[-20:], y[-20:],
                      TrainConfig(epochs=12, batch_size=32, seed=1, weight_decay=0.0), progress=False)
    losses = [h["train_loss"] for h in res.history]
    assert losses[-1] < 0.6 * losses[0]
    acc = ((predict_clips(res.model, x[-20:]) > 0.5) == y[-20:]).mean()
    assert acc > 0.85
    # reproducible
    res2 = train_model(ModelConfig(hidden=16), x[:-20], y[:-20], x[-20:], y[-20:],
                       TrainConfig(epochs=12, batch_size=32, seed=1, weight_decay=0.0), progress=False)
    for a, b in zip(res.model.state_dict().values(), res2.model.state_dict().values()):
        torch.testing.assert_close(a, b)


@pytest.mark.parametrize("shift", [-2.0, 0.0, 1.5])
def test_the_validation_offset_recovers_a_known_miscalibration(shift):
    # labels drawn from calibrated probabilities; the model's output is off by -shift log-odds
    rng = np.random.default_rng(3)
    z = rng.normal(-2.5, 1.5, 40000)
    y = (rng.random(z.size) < 1 / (1 + np.exp(-z))).astype(int)
    off = 1 / (1 + np.exp(-(z - shift)))
    assert fit_logit_offset(off, y) == pytest.approx(shift, abs=0.06)
    # NaN frames (outside the valid runs) are ignored, not fitted
    assert fit_logit_offset(np.r_[off, np.nan], np.r_[y, 1]) == pytest.approx(fit_logit_offset(off, y), abs=1e-5)


def test_the_validation_offset_needs_both_classes():
    p = np.full(500, 0.1)
    y = np.zeros(500, int)
    y[:MIN_CALIBRATION_FALL_RISK - 1] = 1
    assert fit_logit_offset(p, y) is None  # too few Fall Risk frames: no fit
    y[:MIN_CALIBRATION_FALL_RISK] = 1
    assert fit_logit_offset(p, y) == pytest.approx(np.log(0.04 / 0.96) - np.log(0.1 / 0.9), abs=1e-4)


def test_the_offset_in_the_bias_shifts_the_published_log_odds():
    torch.manual_seed(0)
    model = build_model(ModelConfig(hidden=8)).eval()
    x = np.random.default_rng(0).normal(size=(2, 30, N_FEATURES)).astype(np.float32)
    p0 = predict_clips(model, x).astype(np.float64)
    apply_logit_offset(model, 1.25)
    p1 = predict_clips(model, x).astype(np.float64)
    np.testing.assert_allclose(np.log(p1 / (1 - p1)) - np.log(p0 / (1 - p0)), 1.25, atol=1e-4)


def _bundle(tmp_path, cfg=ModelConfig(hidden=8), window=20):
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    std = Standardizer(np.zeros(N_FEATURES), np.ones(N_FEATURES))
    save_bundle(tmp_path, "m", model, cfg, std, window, {"note": "test"})
    return tmp_path / "m.json"


def _randomise_batch_norms(model):
    """Trained-looking batch-norm statistics and affine maps, so that folding them is really tested."""
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            c = m.num_features
            m.running_mean.copy_(torch.randn(c, generator=g))
            m.running_var.copy_(torch.rand(c, generator=g) * 2 + 0.1)
            m.weight.data.copy_(torch.rand(c, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(c, generator=g) * 0.3)
    model.head.weight.data *= 3  # outputs spread over (0, 1), not all near 0.5


RING_ARCHS = [ModelConfig(arch="fc_lstm", hidden=8, layers=2), ModelConfig(arch="fc_lstm", hidden=8, layers=1),
              ModelConfig(arch="fc_lstm", hidden=8, layers=3), ModelConfig(arch="lstm", hidden=8, layers=2)]


@pytest.mark.parametrize("cfg", RING_ARCHS, ids=lambda c: f"{c.arch}-{c.layers}")
@pytest.mark.parametrize("predictor", [WindowedPredictor, TorchWindowedPredictor], ids=["ring", "torch"])
def test_windowed_predictors_equal_the_model_on_windows(tmp_path, cfg, predictor):
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    _randomise_batch_norms(model)
    std = Standardizer(np.linspace(-1, 1, N_FEATURES), np.linspace(0.5, 2, N_FEATURES))
    save_bundle(tmp_path, "m", model, cfg, std, 20, {})
    bundle = load_bundle(tmp_path / "m.json")
    rng = np.random.default_rng(0)
    seq = _raw_rows(rng, 75, 4.0)
    wp = predictor(bundle)
    online = np.array([wp.step(r) for r in seq[:50]])
    assert wp.frames == 20
    wp.reset()  # a reset starts a new window: the same as a fresh predictor on the rest
    assert wp.frames == 0
    rest = np.array([wp.step(r) for r in seq[50:]])
    offline = predict_sequence(bundle.model, bundle.standardizer.transform(seq[:50]), bundle.window)
    offline_rest = predict_sequence(bundle.model, bundle.standardizer.transform(seq[50:]), bundle.window)
    assert np.ptp(offline) > 1e-3  # the outputs vary 1000x more than the tolerance: the comparison means something
    np.testing.assert_allclose(online, offline, atol=1e-6)
    np.testing.assert_allclose(rest, offline_rest, atol=1e-6)


def test_streaming_predictor_equals_the_model_until_the_window_is_full(tmp_path):
    bundle = load_bundle(_bundle(tmp_path))
    rng = np.random.default_rng(0)
    seq = _raw_rows(rng, 60)
    offline = predict_sequence(bundle.model, bundle.standardizer.transform(seq), bundle.window)
    sp = StreamingPredictor(bundle)
    stream = np.array([sp.step(r) for r in seq])
    np.testing.assert_allclose(stream[:20], offline[:20], atol=1e-5)  # identical until the window is full


def test_bundle_round_trip_and_corruption(tmp_path):
    card = _bundle(tmp_path)
    b = load_bundle(card)
    assert b.window == 20 and b.meta["note"] == "test"
    weights = tmp_path / "m.pt"
    good = weights.read_bytes()
    weights.write_bytes(good[:-10] + b"0123456789")
    with pytest.raises(ModelFileError, match="checksum"):
        load_bundle(card)
    weights.write_bytes(good)
    doc = json.loads(card.read_text())
    card.write_text(json.dumps({**doc, "format_version": 99}))
    with pytest.raises(ModelFileError, match="format version 99"):
        load_bundle(card)
    card.write_text(json.dumps({**doc, "model": {**doc["model"], "hidden": 16}}))
    with pytest.raises(ModelFileError, match="do not fit"):
        load_bundle(card)
    bad_feat = dict(doc["normalisation"], features=["a"] * N_FEATURES)
    card.write_text(json.dumps({**doc, "normalisation": bad_feat}))
    with pytest.raises(ModelFileError, match="feature layout"):
        load_bundle(card)
    card.write_text("{not json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        load_bundle(card)
    with pytest.raises(ModelFileError, match="not found"):
        load_bundle(tmp_path / "nothing.json")


def test_an_edited_or_unverifiable_card_does_not_load(tmp_path):
    """The normalisation and window live in the card, not in the weights: an edited mean (which turned 550 SAFE
    into 540 FALL_RISK in a fault test) must fail its checksum; a non-finite std and a card without checksums
    must fail too."""
    card = _bundle(tmp_path)
    original = card.read_text()
    doc = json.loads(original)
    mean = list(doc["normalisation"]["mean"])
    mean[0] += 0.3
    card.write_text(json.dumps({**doc, "normalisation": {**doc["normalisation"], "mean": mean}}))
    with pytest.raises(ModelFileError, match="does not match its checksum"):
        load_bundle(card)
    std = list(doc["normalisation"]["std"])
    std[2] = float("inf")
    card.write_text(json.dumps({**doc, "normalisation": {**doc["normalisation"], "std": std}}))
    with pytest.raises(ModelFileError, match="not finite"):
        load_bundle(card)
    card.write_text(original)
    assert load_bundle(card).window == 20
    (tmp_path / "SHA256SUMS").unlink()
    with pytest.raises(ModelFileError, match="cannot be verified"):
        load_bundle(card)
