"""Per-frame inference for the node: the windowed model, and a streaming variant that carries LSTM state.

``WindowedPredictor`` (the node's default) reproduces the trained model exactly: the output at every frame
is the network on the last ``window`` standardised feature rows, the LSTM started from zero at the window's
first row. It runs all open windows side by side (``ring_lstm.RingWindows``), one batched step per frame.
``TorchWindowedPredictor`` computes the same thing the direct way (the LSTM re-run over the window every
frame, FC encoder outputs cached); it is the reference the tests and the benchmark compare against.
``StreamingPredictor`` runs one LSTM step per frame and carries the state across frames; it sees more than
``window`` frames of history, so it differs from the windowed model (``scripts/bench_stability.py`` measures
by how much).

Only ``WindowedPredictor`` is on the node's default path, and it needs numpy alone; the two torch predictors
import torch when they are made (``inference: windowed_torch | streaming`` in the node's parameters, the tests
and the benchmark).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from threadpoolctl import threadpool_limits

from gaitstab_ros.stability.artifact import ModelBundle
from gaitstab_ros.stability.ring_lstm import RingWindowNet, RingWindows


def _p_fall_risk(logits: np.ndarray) -> float:
    """Softmax class 1 of two logits."""
    return float(1.0 / (1.0 + np.exp(float(logits[0]) - float(logits[1]))))


class WindowedPredictor:
    """The windowed model, exactly, in numpy. ``threads`` caps the BLAS threads of this process (the node runs
    on a shared onboard PC: one core by default)."""

    def __init__(self, bundle: ModelBundle, threads: int = 1):
        self._blas_limit = threadpool_limits(limits=threads, user_api="blas")  # held for the process
        self.bundle = bundle
        self.window = bundle.window
        self._ring = RingWindows(RingWindowNet.from_arrays(bundle.arrays, bundle.config.arch), bundle.window)

    def reset(self) -> None:
        self._ring.reset()

    @property
    def frames(self) -> int:
        return self._ring.frames

    def step(self, raw_features: np.ndarray) -> float:
        """Add one raw feature row (unstandardised) and return P(Fall Risk) for it."""
        return _p_fall_risk(self._ring.step(self.bundle.standardizer.transform(raw_features)))


class TorchWindowedPredictor:
    def __init__(self, bundle: ModelBundle, threads: int = 1):
        import torch

        torch.set_num_threads(threads)
        self._torch = torch
        self.bundle = bundle
        self.window = bundle.window
        self._encoded = deque(maxlen=bundle.window)  # encoder outputs (torch tensors) of the window's frames

    def reset(self) -> None:
        self._encoded.clear()

    @property
    def frames(self) -> int:
        return len(self._encoded)

    def step(self, raw_features: np.ndarray) -> float:
        """Add one raw feature row (unstandardised) and return P(Fall Risk) for it."""
        torch = self._torch
        x = torch.from_numpy(self.bundle.standardizer.transform(raw_features)[None, None, :])
        m = self.bundle.model
        with torch.inference_mode():
            self._encoded.append(m.encode(x)[0, 0])
            seq = torch.stack(tuple(self._encoded))[None]
            h, _ = m.lstm(seq)
            logits = m.decode(h[:, -1:])
        return float(torch.softmax(logits[0, 0], -1)[1])


class StreamingPredictor:
    def __init__(self, bundle: ModelBundle, threads: int = 1):
        import torch

        torch.set_num_threads(threads)
        self._torch = torch
        self.bundle = bundle
        self.window = bundle.window
        self._state = None
        self._n = 0

    def reset(self) -> None:
        self._state, self._n = None, 0

    @property
    def frames(self) -> int:
        return min(self._n, self.window)

    def step(self, raw_features: np.ndarray) -> float:
        torch = self._torch
        x = torch.from_numpy(self.bundle.standardizer.transform(raw_features)[None, None, :])
        m = self.bundle.model
        with torch.inference_mode():
            h, self._state = m.lstm(m.encode(x), self._state)
            logits = m.decode(h)
        self._n += 1
        return float(torch.softmax(logits[0, 0], -1)[1])


def make_predictor(bundle: ModelBundle, mode: str, threads: int = 1):
    if mode == "windowed":
        return WindowedPredictor(bundle, threads)
    if mode == "windowed_torch":
        return TorchWindowedPredictor(bundle, threads)
    if mode == "streaming":
        return StreamingPredictor(bundle, threads)
    raise ValueError(f"unknown inference mode {mode!r}")
