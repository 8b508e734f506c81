"""IMM particle filters with joint PDA for both legs (Chalvatzaki et al., RA-L 2018), vectorised.

One particle filter per leg, and per leg one particle set per gait-phase mode (IMM-PF in the style of Boers
& Driessen): particles ``x`` (2 legs, 4 modes, N, 4) with state ``[x, y, vx, vy]`` in ``base_link``, weights
``w`` (2, 4, N), mode probabilities ``mu`` (4,) shared by both legs (a gait phase describes both).

The Markov chain behind the modes is a :class:`gaitstab_ros.legs.imm.GaitChain`: its states (``state_mu``,
4 or 6 with terminal swing) are tied to the four motion models, so ``mu`` is the chain's probability summed
per model and :attr:`ImmPdaParticleFilter.phase_probabilities` the same summed per reported gait phase.

One cycle, as filterpy filters: :meth:`predict` then :meth:`update`.

- ``predict(dt)``: IMM interaction (mixing probabilities from the Markov matrix for this ``dt``; each mode's
  particle set is drawn from the mixture of all modes' posteriors), then each set moves with its mode's motion
  model for that leg (stance, swing or pre-swing, :data:`gaitstab_ros.legs.imm.ROLE`).
- ``update(z, z_std)``: per mode, each leg's predictive likelihood of each detection (a Gaussian of the mode's
  particle cloud); a chi-square validation gate per mode and leg; joint PDA over the two legs per mode
  (association probabilities incl. "no detection", and the mode's likelihood); particle weights by the PDA
  mixture of their own likelihoods; mode probabilities by the mode likelihoods.
"""

from __future__ import annotations

import math

import numpy as np

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.imm import N_MODES, ROLE, GaitChain, transition_for_dt, update_mode_probabilities
from gaitstab_ros.legs.motion import PhaseMotionModel
from gaitstab_ros.legs.pda import chi2_gate, joint_association, lateral_order
from gaitstab_ros.legs.resample import systematic_resample_rows

_ROLE_LJ = ROLE.T.copy()  # (leg, mode)


class ImmPdaParticleFilter:
    """Both legs' IMM particle filters with joint PDA. Randomness only from ``rng``."""

    def __init__(self, config: LegTrackerConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        self.motion = PhaseMotionModel(config)
        self.n = config.particles_per_mode
        self.gate = chi2_gate(config.gate_probability)
        self.x = np.zeros((2, N_MODES, self.n, 4))
        self.w = np.full((2, N_MODES, self.n), 1.0 / self.n)
        self.chain = GaitChain(config.transitions, config.terminal_swing, config.terminal_swing_stay)
        self._reset_modes()
        self.ground_velocity = np.zeros(2)  # g [m/s], set by the tracker before predict()
        self.swing_speed = config.swing_speed_init  # s [m/s], likewise
        self.beta = np.ones((2, 1))  # last combined association probabilities per leg (col 0 = none)
        self.mode_likelihood = np.ones(N_MODES)
        self._P_cache: tuple[float, np.ndarray] | None = None
        self._moments: tuple[np.ndarray, np.ndarray] | None = None  # cache of moments() under mu

    # -- set-up ----------------------------------------------------------------------------------------------
    def initialise(self, left: np.ndarray, right: np.ndarray) -> None:
        """Particles around two leg positions (2,) [m] in ``base_link``; modes from the config's prior."""
        cfg = self.config
        centre = np.stack([left, right])[:, None, None, :]  # (2, 1, 1, 2)
        shape = (2, N_MODES, self.n)
        self.x = np.empty(shape + (4,))
        self.x[..., :2] = centre + cfg.init_position_std * self.rng.standard_normal(shape + (2,))
        self.x[..., 2:] = cfg.init_velocity_std * self.rng.standard_normal(shape + (2,))
        self.w = np.full(shape, 1.0 / self.n)
        self._reset_modes()
        self.beta = np.ones((2, 1))

    def _reset_modes(self) -> None:
        """Chain states (S,), motion models (4,) and their predictions from the config's prior."""
        self.set_state_probabilities(self.chain.from_phases(self.config.initial_mode_probabilities))
        self.c = self.mu.copy()  # predicted model probabilities of the last predict()
        self._c_state = self.state_mu.copy()  # predicted state probabilities, likewise

    def reseed_leg(self, leg: int, position: np.ndarray, velocity: np.ndarray,
                   position_std: float | None = None) -> None:
        """Restart one leg's particles (all modes) around ``position`` [m] with mean ``velocity`` [m/s] and
        position std ``position_std`` [m] (default ``init_position_std``)."""
        cfg = self.config
        shape = (N_MODES, self.n)
        std = cfg.init_position_std if position_std is None else position_std
        self.x[leg, ..., :2] = position + std * self.rng.standard_normal(shape + (2,))
        self.x[leg, ..., 2:] = velocity + cfg.init_velocity_std * self.rng.standard_normal(shape + (2,))
        self.w[leg] = 1.0 / self.n
        self._moments = None

    def tether(self, leg: int, anchor: np.ndarray, radius: float) -> None:
        """Pull ``leg``'s particles farther than ``radius`` [m] from ``anchor`` (2,) [m] back onto that circle.

        For a hidden leg while the other is seen: a person's legs are never farther apart than a stride, so the
        prediction of the hidden one stays bounded however long it is unseen, instead of spreading until the
        track is declared uncertain.
        """
        d = self.x[leg, ..., :2] - anchor
        r = np.hypot(d[..., 0], d[..., 1])
        far = r > radius
        if far.any():
            self.x[leg, ..., :2][far] = anchor + d[far] * (radius / r[far])[:, None]
            self._moments = None

    # -- predict ---------------------------------------------------------------------------------------------
    def transition(self, dt: float) -> np.ndarray:
        """Markov matrix for a step of ``dt`` [s] (cached: scan periods repeat)."""
        key = round(float(dt), 6)
        if self._P_cache is None or self._P_cache[0] != key:
            self._P_cache = (key, transition_for_dt(self.chain.P, key, self.config.transition_dt))
        return self._P_cache[1]

    def predict(self, dt: float) -> None:
        """IMM mixing and mode-conditioned propagation over ``dt`` [s] (``dt = 0``: nothing moves)."""
        self._c_state, self.c, mix = self.chain.model_mixing(self.state_mu, self.transition(dt))
        # mix[i, j] = P(model i at k-1 | model j at k)
        n = self.n
        # for each leg and target mode j: weights over all (source mode i, particle) = mix[i, j] * w[l, i, :]
        p = mix.T[None, :, :, None] * self.w[:, None, :, :]  # (2, j, i, N)
        idx = systematic_resample_rows(p.reshape(2 * N_MODES, N_MODES * n), n, self.rng).reshape(2, N_MODES, n)
        flat = self.x.reshape(2, N_MODES * n, 4)
        mixed = np.take_along_axis(flat, idx.reshape(2, N_MODES * n)[..., None], axis=1).reshape(2, N_MODES, n, 4)
        self.x = self.motion.predict(mixed, _ROLE_LJ, dt, self.ground_velocity, self.swing_speed, self.rng)
        self.w = np.full((2, N_MODES, n), 1.0 / n)
        self._moments = None

    # -- update ----------------------------------------------------------------------------------------------
    def update(self, z: np.ndarray, z_std: np.ndarray, blind: np.ndarray | None = None) -> np.ndarray:
        """Weigh particles and modes with detections ``z`` (M, 2) [m] of std ``z_std`` (M,) [m].

        ``blind`` (2,) bool: legs that may take no detection this scan (their gates are closed; a leg held
        hidden while the other is seen, whose wide prediction must not capture the seen leg's detection).
        Returns the association probabilities per leg (2, M+1), mode-averaged (column 0: no detection).
        """
        cfg = self.config
        z = np.asarray(z, float).reshape(-1, 2)
        M = len(z)
        self._moments = None
        if M == 0:
            self.set_state_probabilities(update_mode_probabilities(self._c_state, np.ones(self.chain.n_states)))
            self.mode_likelihood = np.ones(N_MODES)
            self.beta = np.ones((2, 1))
            return self.beta
        var = np.asarray(z_std, float) ** 2  # (M,)
        dx = self.x[..., 0, None] - z[:, 0]  # (2, 4, N, M)
        dy = self.x[..., 1, None] - z[:, 1]
        lik = np.exp((dx * dx + dy * dy) * (-0.5 / var)) * (1.0 / (2.0 * math.pi * var))  # particle likelihoods
        g_lj = (self.w[:, :, None, :] @ lik)[:, :, 0, :]  # (2, 4, M) predictive likelihood per leg/mode/detection
        g = g_lj.transpose(1, 0, 2)  # (4, 2, M), Monte Carlo
        g_gauss, m2 = self._gaussian_predictive(z, var)  # (4, 2, M), moment-matched: no sampling noise
        in_gate = m2 <= self.gate
        if blind is not None and np.any(blind):
            in_gate &= ~np.asarray(blind, bool)[None, :, None]
        beta, lam = joint_association(g_gauss, in_gate, cfg.detection_probability, cfg.gate_probability,
                                      cfg.clutter_density, lateral_order(z, cfg.lateral_order_margin))
        # PDA weights: w_i * (beta_0 + sum_m beta_m * l_im / g_m), each term of mean 1 under the prior weights
        ratio = np.zeros_like(g)
        np.divide(beta[..., 1:], g, out=ratio, where=g > 1e-200)  # (4, 2, M); beta is 0 where g underflows
        factor = beta[:, :, 0].T[..., None] + (lik @ ratio.transpose(1, 0, 2)[..., None])[..., 0]
        w = self.w * factor
        tot = w.sum(axis=2, keepdims=True)
        self.w = np.where(tot > 0, w / np.where(tot > 0, tot, 1.0), 1.0 / self.n)
        self.mode_likelihood = lam
        self.set_state_probabilities(update_mode_probabilities(self._c_state, self.chain.state_likelihood(lam)))
        self.beta = np.einsum("j,jlm->lm", self.mu, beta)
        return self.beta

    def _gaussian_predictive(self, z: np.ndarray, var: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Moment-matched predictive likelihoods (4, 2, M) [1/m^2] and Mahalanobis^2 (4, 2, M) of each detection
        for each mode's prediction of each leg (the particle cloud's mean and covariance plus the detection's).

        They drive the validation gate, the association probabilities and the mode likelihoods: each mode gates
        with its own predicted spread (a gate from the mode mixture would be as narrow as the likeliest mode and
        hide the very detections that show another mode is right), and a Gaussian of the cloud's moments scores
        the modes without the sampling noise of a few dozen particles.
        """
        x = self.x[..., :2]  # (2, 4, N, 2)
        w = self.w[..., None]
        mean = (w * x).sum(axis=2)  # (2, 4, 2)
        d = x - mean[:, :, None, :]
        sxx = (w[..., 0] * d[..., 0] * d[..., 0]).sum(axis=2)
        sxy = (w[..., 0] * d[..., 0] * d[..., 1]).sum(axis=2)
        syy = (w[..., 0] * d[..., 1] * d[..., 1]).sum(axis=2)
        a = sxx[..., None] + var  # (2, 4, M)
        b = sxy[..., None]
        c = syy[..., None] + var
        det = a * c - b * b
        dx = z[:, 0] - mean[..., 0, None]
        dy = z[:, 1] - mean[..., 1, None]
        m2 = (c * dx * dx - 2 * b * dx * dy + a * dy * dy) / det
        g = np.exp(-0.5 * m2) / (2.0 * math.pi * np.sqrt(det))
        return g.transpose(1, 0, 2), m2.transpose(1, 0, 2)

    def set_state_probabilities(self, state_mu: np.ndarray) -> None:
        """Replace the chain's state probabilities (S,) and with them the models' ``mu`` (e.g. after naming the
        double support by the leading foot)."""
        self.state_mu = np.asarray(state_mu, float)
        self.mu = self.chain.models(self.state_mu)
        self._moments = None

    @property
    def phase_probabilities(self) -> np.ndarray:
        """Probabilities (4,) of the gait phases (a terminal swing counts as its swing phase)."""
        return self.chain.phases(self.state_mu)

    # -- estimates -------------------------------------------------------------------------------------------
    def mode_means(self) -> np.ndarray:
        """Weighted mean state per leg and mode (2, 4, 4)."""
        return (self.w[:, :, None, :] @ self.x)[:, :, 0, :]

    def moments(self, mode_weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Mean (2, 4) and covariance (2, 4, 4) of each leg's state, mixed over modes (default: ``mu``)."""
        if mode_weights is None and self._moments is not None:
            return self._moments
        mu = self.mu if mode_weights is None else mode_weights
        pw = (self.w * mu[None, :, None]).reshape(2, 1, -1)  # (2, 1, 4N): sums to 1 per leg
        x = self.x.reshape(2, -1, 4)
        mean = (pw @ x)[:, 0, :]
        d = x - mean[:, None, :]
        cov = (d.transpose(0, 2, 1) * pw) @ d
        if mode_weights is None:
            self._moments = (mean, cov)
        return mean, cov

    def position_moments(self, mode_weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Mean (2, 2) and covariance (2, 2, 2) of each leg's position, mixed over modes."""
        mean, cov = self.moments(mode_weights)
        return mean[:, :2], cov[:, :2, :2]
