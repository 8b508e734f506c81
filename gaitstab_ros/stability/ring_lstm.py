"""Exact sliding-window inference of the stability network, one frame at a time, in numpy.

The trained model decides frame t from the window of the last ``T`` frames, with the LSTM started from a
zero state at the window's first frame. Re-running the LSTM over the window every frame costs ``T`` serial
steps. Here the windows are run side by side instead: a ring of ``T`` LSTM states, one per window still
open; every frame starts a new window (its state zeroed), advances all of them by that frame in one batched
matrix product, and reads the output of the window that has just reached ``T`` frames. The result is the
windowed model's, not an approximation (same equations; only float rounding differs), at the cost of a few
(T × N) @ (N × 4N) products per frame instead of T small serial ones.

The network's pieces are taken from its parameter arrays once (``RingWindowNet.from_arrays``: the shipped
array file, names and shapes of ``model.parameter_shapes``; ``from_model`` takes them from a torch module's
``state_dict``): batch norms (eval mode: fixed affine maps) are folded into the linear layer that follows them;
the encoder runs once per frame and its LSTM input projection is shared by all windows (they all see the same
frame). Nothing here imports torch.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from gaitstab_ros.stability.model import BN_EPS, ENCODER_LAYOUT

_DTYPE = np.float32


def _affine_of_bn(p: Mapping[str, np.ndarray], prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """Eval-mode batch norm ``prefix`` (its weight, bias, running mean and variance in ``p``) as y = a * x + c."""
    var, mean = p[f"{prefix}.running_var"], p[f"{prefix}.running_mean"]
    a = p[f"{prefix}.weight"] / np.sqrt(var + BN_EPS)
    return a, p[f"{prefix}.bias"] - mean * a


def _linear(p: Mapping[str, np.ndarray], prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """(W^T, b) of the linear layer ``prefix``, W^T of shape (in, out)."""
    return p[f"{prefix}.weight"].T, p[f"{prefix}.bias"]


def _fold_bn_into(a: np.ndarray, c: np.ndarray, w: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear(BN(x)) with BN = a*x + c, as one linear map x @ w' + b'."""
    return w * a[:, None], c @ w + b


def _sigmoid_(x: np.ndarray) -> None:
    """In-place logistic function, via tanh (no overflow for large |x|)."""
    x *= 0.5
    np.tanh(x, out=x)
    x *= 0.5
    x += 0.5


class RingWindowNet:
    """Numpy copy of a trained ``FcLstm`` / ``PlainLstm`` for ring-of-windows inference.

    ``encoder``: list of (W^T, b, relu) applied to one standardised frame (empty for the plain LSTM);
    ``w_in``, ``b_in``: the first LSTM layer's input projection (with the preceding batch norm folded in);
    ``w_rec[l]``: the recurrent weights of layer l (layer 0: (N, 4N) on h0; layer l >= 1: (2N, 4N) on
    [h_{l-1}, h_l]); ``b_rec[l]`` their biases (layer 0's biases are in ``b_in``); ``w_out``, ``b_out``: the
    head (with the post-LSTM batch norm folded in), N → 2 logits. Gate order i, f, g, o (torch's).
    """

    def __init__(self, encoder, w_in, b_in, w_rec, b_rec, w_out, b_out, hidden: int):
        cast = lambda v: np.ascontiguousarray(v, dtype=_DTYPE)  # noqa: E731
        self.encoder = [(cast(w), cast(b), relu) for w, b, relu in encoder]
        self.w_in, self.b_in = cast(w_in), cast(b_in)
        self.w_rec = [cast(w) for w in w_rec]
        self.b_rec = [cast(b) for b in b_rec]
        self.w_out, self.b_out = cast(w_out), cast(b_out)
        self.hidden = hidden

    @property
    def layers(self) -> int:
        return len(self.w_rec)

    @staticmethod
    def from_arrays(arrays: Mapping[str, np.ndarray], arch: str) -> "RingWindowNet":
        """From a network's ``state_dict`` as numpy arrays (names and shapes as ``model.parameter_shapes``;
        the bundle loader has checked them), ``arch`` "fc_lstm" or "lstm". Folding is done in float64."""
        p = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}
        n = p["lstm.weight_hh_l0"].shape[1]
        layers = sum(1 for k in p if k.startswith("lstm.weight_hh_l"))
        w_in, b_in = p["lstm.weight_ih_l0"].T, p["lstm.bias_ih_l0"] + p["lstm.bias_hh_l0"]
        encoder = []
        post = None
        if arch == "fc_lstm":  # Linear, ReLU, BN, Dropout, Linear, ReLU, BN
            pending = None  # batch norm waiting to be folded into the next linear map
            for i, kind in enumerate(ENCODER_LAYOUT):
                if kind.startswith("linear:"):
                    w, b = _linear(p, f"encoder.{i}")
                    if pending is not None:
                        w, b = _fold_bn_into(*pending, w, b)
                        pending = None
                    encoder.append([w, b, False])
                elif kind == "relu":
                    encoder[-1][2] = True
                elif kind == "bn":
                    pending = _affine_of_bn(p, f"encoder.{i}.bn")
                elif kind != "dropout":  # dropout: the identity in eval mode
                    raise ValueError(f"ring inference does not know encoder layer {kind!r}")
            if pending is not None:
                w_in, b_in = _fold_bn_into(*pending, w_in, b_in)
            post = _affine_of_bn(p, "post_bn.bn")
        elif arch != "lstm":
            raise ValueError(f"ring inference does not know architecture {arch!r}")
        w_out, b_out = _linear(p, "head")
        if post is not None:
            w_out, b_out = _fold_bn_into(*post, w_out, b_out)
        w_rec, b_rec = [p["lstm.weight_hh_l0"].T], [np.zeros(4 * n)]
        for layer in range(1, layers):
            w_rec.append(np.concatenate([p[f"lstm.weight_ih_l{layer}"].T, p[f"lstm.weight_hh_l{layer}"].T], axis=0))
            b_rec.append(p[f"lstm.bias_ih_l{layer}"] + p[f"lstm.bias_hh_l{layer}"])
        return RingWindowNet([tuple(e) for e in encoder], w_in, b_in, w_rec, b_rec, w_out, b_out, n)

    @staticmethod
    def from_model(model) -> "RingWindowNet":
        """From a torch ``FcLstm`` / ``PlainLstm`` (its ``state_dict``)."""
        lstm = model.lstm
        if lstm.bidirectional or lstm.proj_size or not lstm.batch_first or not lstm.bias:
            raise ValueError("ring inference supports the project's unidirectional, biased LSTMs only")
        arrays = {k: v.detach().cpu().numpy() for k, v in model.state_dict().items()}
        return RingWindowNet.from_arrays(arrays, "fc_lstm" if hasattr(model, "encoder") else "lstm")

    def encode(self, x: np.ndarray) -> np.ndarray:
        """One standardised frame (features,) → the first LSTM layer's input gates (4N,)."""
        h = np.asarray(x, dtype=_DTYPE)
        for w, b, relu in self.encoder:
            h = h @ w + b
            if relu:
                np.maximum(h, 0.0, out=h)
        return h @ self.w_in + self.b_in

    def logits(self, h: np.ndarray) -> np.ndarray:
        return h @ self.w_out + self.b_out


class RingWindows:
    """``window`` LSTM states advanced together; ``step`` returns the logits of the oldest window.

    Until ``window`` frames have been seen, the oldest window is the one started at the first frame, so the
    output is the model on all frames so far (as the torch model on a shorter clip).
    """

    def __init__(self, net: RingWindowNet, window: int):
        if window < 1:
            raise ValueError("window must be positive")
        self.net, self.window = net, window
        n, k = net.hidden, window
        # x[l] holds [h_{l-1}, h_l] for layer l >= 1 (so one product gives both input and recurrent gates);
        # layer 0's h lives in x[1][:, :n] when there are two or more layers.
        self._h0 = np.zeros((k, n), _DTYPE)
        self._x = [None] + [np.zeros((k, 2 * n), _DTYPE) for _ in range(1, net.layers)]
        self._c = [np.zeros((k, n), _DTYPE) for _ in range(net.layers)]
        self._gates = np.zeros((k, 4 * n), _DTYPE)
        self._t = 0

    def reset(self) -> None:
        self._h0[:] = 0
        for a in self._x[1:] + self._c:
            a[:] = 0
        self._t = 0

    @property
    def frames(self) -> int:
        return min(self._t, self.window)

    def _cell(self, c: np.ndarray, h_out: np.ndarray) -> None:
        g, n = self._gates, self.net.hidden
        _sigmoid_(g[:, : 2 * n])  # i, f
        np.tanh(g[:, 2 * n: 3 * n], out=g[:, 2 * n: 3 * n])  # g
        _sigmoid_(g[:, 3 * n:])  # o
        c *= g[:, n: 2 * n]
        c += g[:, :n] * g[:, 2 * n: 3 * n]
        np.tanh(c, out=h_out)
        h_out *= g[:, 3 * n:]

    def step(self, x_std: np.ndarray) -> np.ndarray:
        """Advance every window by one standardised frame; logits (2,) of the window ending here."""
        net, n, t, k = self.net, self.net.hidden, self._t, self.window
        new = t % k  # the slot whose window (started k frames ago) was read out last frame
        self._h0[new] = 0
        for a in self._x[1:] + self._c:
            a[new] = 0
        gin = net.encode(x_std)
        np.matmul(self._h0, net.w_rec[0], out=self._gates)
        self._gates += gin
        self._cell(self._c[0], self._h0)
        h = self._h0
        for layer in range(1, net.layers):
            x = self._x[layer]
            x[:, :n] = h
            np.matmul(x, net.w_rec[layer], out=self._gates)
            self._gates += net.b_rec[layer]
            self._cell(self._c[layer], x[:, n:])
            h = x[:, n:]
        oldest = max(0, t - k + 1) % k
        self._t += 1
        return net.logits(h[oldest])
