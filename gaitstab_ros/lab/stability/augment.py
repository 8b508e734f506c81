"""Data augmentation of the paper (Sec. V-A), on training subjects only.

The paper adds zero-mean noise to the ground-truth CoM of Safe frames, the same noise to the estimated
CoM, and recomputes the labels from the noisy ground truth, which roughly doubles the data and raises the
Fall Risk share from 27% to 46%. Here the noise is *temporally smooth* (a first-order autoregressive
process with correlation time ``tau``) rather than white: a CoM that jumps by centimetres between
frames 25 ms apart is physically impossible and would teach the network to ignore the CoM's dynamics.
Its stationary standard deviations ``sigma`` [m] (x, y) are documented in docs/results.md.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gaitstab_ros.gait.margins import (LabelThresholds, base_of_support_batch, extrapolated_com, label_frames,
                                            signed_distance_batch)
from gaitstab_ros.lab.stability.session_data import SessionData


@dataclass(frozen=True)
class AugmentConfig:
    sigma: tuple[float, float] = (0.15, 0.20)  # [m] stationary std of the CoM offset, x and y (the paper's)
    tau: float = 0.5  # [s] correlation time of the offset
    copies: int = 1  # augmented copies per training session


def smooth_noise(n: int, dt: float, sigma, tau: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) AR(1) noise with stationary std ``sigma`` and correlation time ``tau``."""
    a = float(np.exp(-dt / tau)) if tau > 0 else 0.0
    s = np.asarray(sigma, float)
    e = np.empty((n, 2))
    e[0] = rng.normal(0.0, s)
    innov = rng.normal(0.0, s * np.sqrt(1 - a * a), size=(n, 2))
    for i in range(1, n):
        e[i] = a * e[i - 1] + innov[i]
    return e


def relabel(s: SessionData, com: np.ndarray, thresholds: LabelThresholds) -> tuple[np.ndarray, np.ndarray]:
    """Margins and labels of ground-truth CoM positions ``com`` against the session's true BoS."""
    polys = base_of_support_batch(s.gt_phase, s.gt_feet[:, :2], s.gt_feet[:, 2:], s.foot_length, s.foot_width,
                                  s.gt_heading[:, 0], s.gt_heading[:, 1])
    margin = signed_distance_batch(com, polys)
    xmargin = signed_distance_batch(extrapolated_com(com, s.gt_com_vel, s.com_height), polys)
    return margin, label_frames(margin, s.gt_phase, thresholds, xcom_margin=xmargin).astype(np.int64)


def augment_session(s: SessionData, cfg: AugmentConfig, thresholds: LabelThresholds,
                    rng: np.random.Generator) -> SessionData:
    """One augmented copy: smooth noise on the CoM (true and estimated) of Safe frames, labels recomputed."""
    e = smooth_noise(s.n, max(s.dt, 1e-3), cfg.sigma, cfg.tau, rng)
    e[s.labels != 0] = 0.0
    gt_com = s.gt_com + e
    margin, labels = relabel(s, gt_com, thresholds)
    feats = s.features.copy()
    feats[:, :2] += e
    return replace(s, features=feats, labels=labels, gt_com=gt_com, gt_margin=margin,
                   meta={**s.meta, "augmented": True})
