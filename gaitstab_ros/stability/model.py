"""The stability networks (Chalvatzaki et al. 2019, Sec. III-C and Table III): configuration, parameter layout,
and the PyTorch modules.

``FcLstm`` (the paper's model): FC1 (4N) → ReLU → BatchNorm → Dropout(0.7) → FC2 (2N) → ReLU → BatchNorm →
LSTM (ℓ layers, N hidden) → BatchNorm → Linear → 2 logits; ``PlainLstm`` (the paper's LSTM baseline): LSTM →
Linear. Both map a clip (batch, T, features) to logits at every step (batch, T, 2) and are causal: the
output at t depends on inputs up to t only (batch norm uses running statistics in eval mode).

Importing this module does not import torch: :class:`ModelConfig` and :func:`parameter_shapes` (the names and
shapes of a network's ``state_dict``, which the shipped array file holds) are what the runtime needs; the torch
modules are defined on first use (``build_model``, or ``model.FcLstm`` / ``model.PlainLstm``), by training
and experiments only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

from gaitstab_ros.stability.features import N_FEATURES

BN_EPS = 1e-5  # the batch norms' epsilon (torch's default), also used by the numpy inference
# FcLstm's encoder, in order (``encoder.<index>`` in the state_dict)
ENCODER_LAYOUT = ("linear:4", "relu", "bn", "dropout", "linear:2", "relu", "bn")


@dataclass(frozen=True)
class ModelConfig:
    arch: str = "fc_lstm"  # fc_lstm | lstm
    hidden: int = 128  # N
    layers: int = 2  # ℓ
    dropout: float = 0.7  # after FC1's batch norm (the paper: 0.7 in FC1)
    n_features: int = N_FEATURES

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "ModelConfig":
        cfg = ModelConfig(**d)
        if cfg.arch not in ("fc_lstm", "lstm") or cfg.hidden < 1 or cfg.layers < 1:
            raise ValueError(f"invalid model configuration {d}")
        return cfg


def _bn_shapes(prefix: str, c: int) -> dict[str, tuple[int, ...]]:
    return {f"{prefix}.weight": (c,), f"{prefix}.bias": (c,), f"{prefix}.running_mean": (c,),
            f"{prefix}.running_var": (c,), f"{prefix}.num_batches_tracked": ()}


def parameter_shapes(cfg: ModelConfig) -> dict[str, tuple[int, ...]]:
    """{name: shape} of every entry of the network's ``state_dict`` (parameters and batch-norm buffers), in
    ``state_dict`` order; all float32 except the batch norms' int64 ``num_batches_tracked``."""
    n, out = cfg.hidden, {}
    width = cfg.n_features
    if cfg.arch == "fc_lstm":
        for i, kind in enumerate(ENCODER_LAYOUT):
            if kind.startswith("linear:"):
                w = int(kind.split(":")[1]) * n
                out |= {f"encoder.{i}.weight": (w, width), f"encoder.{i}.bias": (w,)}
                width = w
            elif kind == "bn":
                out |= _bn_shapes(f"encoder.{i}.bn", width)
    for layer in range(cfg.layers):
        out |= {f"lstm.weight_ih_l{layer}": (4 * n, width if layer == 0 else n), f"lstm.weight_hh_l{layer}": (4 * n, n),
                f"lstm.bias_ih_l{layer}": (4 * n,), f"lstm.bias_hh_l{layer}": (4 * n,)}
    if cfg.arch == "fc_lstm":
        out |= _bn_shapes("post_bn.bn", n)
    out |= {"head.weight": (2, n), "head.bias": (2,)}
    return out


@lru_cache(maxsize=1)
def _networks() -> dict[str, type]:
    """The torch modules (torch is imported here, on first use)."""
    import torch
    from torch import nn

    class _TimeBatchNorm(nn.Module):
        """BatchNorm1d over the feature axis of (batch, T, C)."""

        def __init__(self, channels: int):
            super().__init__()
            self.bn = nn.BatchNorm1d(channels, eps=BN_EPS)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return self.bn(x.transpose(1, 2)).transpose(1, 2)

    class FcLstm(nn.Module):
        def __init__(self, cfg: ModelConfig):
            super().__init__()
            n, width, mods = cfg.hidden, cfg.n_features, []
            for kind in ENCODER_LAYOUT:
                if kind.startswith("linear:"):
                    mods.append(nn.Linear(width, int(kind.split(":")[1]) * n))
                    width = mods[-1].out_features
                elif kind == "relu":
                    mods.append(nn.ReLU())
                elif kind == "bn":
                    mods.append(_TimeBatchNorm(width))
                else:
                    mods.append(nn.Dropout(cfg.dropout))
            self.encoder = nn.Sequential(*mods)
            self.lstm = nn.LSTM(width, n, num_layers=cfg.layers, batch_first=True)
            self.post_bn = _TimeBatchNorm(n)
            self.head = nn.Linear(n, 2)

        def encode(self, x: torch.Tensor) -> torch.Tensor:
            return self.encoder(x)

        def decode(self, h: torch.Tensor) -> torch.Tensor:
            return self.head(self.post_bn(h))

        def forward(self, x: torch.Tensor, state=None):
            h, state = self.lstm(self.encode(x), state)
            return self.decode(h), state

    class PlainLstm(nn.Module):
        def __init__(self, cfg: ModelConfig):
            super().__init__()
            self.lstm = nn.LSTM(cfg.n_features, cfg.hidden, num_layers=cfg.layers, batch_first=True)
            self.head = nn.Linear(cfg.hidden, 2)

        def encode(self, x: torch.Tensor) -> torch.Tensor:
            return x

        def decode(self, h: torch.Tensor) -> torch.Tensor:
            return self.head(h)

        def forward(self, x: torch.Tensor, state=None):
            h, state = self.lstm(x, state)
            return self.decode(h), state

    classes = {"_TimeBatchNorm": _TimeBatchNorm, "FcLstm": FcLstm, "PlainLstm": PlainLstm}
    for name, cls in classes.items():  # picklable by name through the module's __getattr__
        cls.__module__, cls.__qualname__ = __name__, name
    return classes


def __getattr__(name: str):
    if name in ("FcLstm", "PlainLstm", "_TimeBatchNorm"):
        return _networks()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def build_model(cfg: ModelConfig):
    """A fresh torch module for ``cfg`` (imports torch)."""
    nets = _networks()
    return nets["FcLstm"](cfg) if cfg.arch == "fc_lstm" else nets["PlainLstm"](cfg)


def fall_risk_probability(logits):
    """P(Fall Risk) from (…, 2) logits (a torch tensor): the paper's softmax, class 1."""
    import torch

    return torch.softmax(logits, dim=-1)[..., 1]
