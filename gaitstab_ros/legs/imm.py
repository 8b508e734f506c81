"""Interacting-multiple-model bookkeeping over the four gait phases: Markov chain, mixing, mode update.

Modes are :class:`gaitstab_ros.types.GaitPhase` values (index = phase number). Each mode fixes each leg's
motion role (:data:`ROLE`: stance, swing, or pre-swing, the trailing leg of a double support) and with it which
leg swings (:data:`SWING`); the particle filters use the role to pick a leg's motion model.
"""

from __future__ import annotations

import numpy as np

from gaitstab_ros.types import GaitPhase

N_MODES = 4

# Motion roles of a leg (see gaitstab_ros.legs.motion): the foot is down and the shank moves with the ground
# (STANCE), the leg swings forward (SWING_ROLE), the foot is still down but the knee already flexes and the
# shank moves forward at laser height (PRESWING: the trailing leg of a double support; on real gait it moves at
# about 1.3 m/s over the ground at 0.35 m height, roughly half the mean swing speed), or the foot has just
# struck and the shank still rolls forward over the heel (LOADING: the leading leg of a double support).
STANCE, SWING_ROLE, PRESWING, LOADING = 0, 1, 2, 3
N_ROLES = 4

# ROLE[mode, leg]: the role of that leg in that phase (leg 0 = left, 1 = right). A double support is named after
# the leading foot (the one whose heel struck), so the other leg trails: LDS -> left loading, right pre-swing.
ROLE = np.full((N_MODES, 2), STANCE, dtype=int)
ROLE[GaitPhase.LEFT_STANCE_RIGHT_SWING, 1] = SWING_ROLE
ROLE[GaitPhase.RIGHT_STANCE_LEFT_SWING, 0] = SWING_ROLE
ROLE[GaitPhase.LEFT_DOUBLE_SUPPORT, 1] = PRESWING
ROLE[GaitPhase.RIGHT_DOUBLE_SUPPORT, 0] = PRESWING
ROLE[GaitPhase.LEFT_DOUBLE_SUPPORT, 0] = LOADING
ROLE[GaitPhase.RIGHT_DOUBLE_SUPPORT, 1] = LOADING

# SWING[mode, leg]: True where that leg swings in that phase (pre-swing is not swing: the foot is down).
SWING = ROLE == SWING_ROLE

_FLOOR = 1e-9  # mode probabilities never reach exactly zero, so every mode can come back


def transition_for_dt(transitions: np.ndarray, dt: float, nominal_dt: float) -> np.ndarray:
    """The transition matrix for a step of ``dt`` [s], given the one written for ``nominal_dt`` [s].

    The probability of staying becomes ``p_ii ** (dt / nominal_dt)`` (a mode's dwell time is kept in seconds)
    and the leaving mass is shared as in the nominal row. ``dt = 0`` gives the identity.
    """
    P = np.asarray(transitions, float)
    stay = np.clip(np.diag(P), 0.0, 1.0)
    new_stay = stay ** (max(dt, 0.0) / nominal_dt)
    leave = 1.0 - stay
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(leave > 0, (1.0 - new_stay) / leave, 0.0)
    out = P * scale[:, None]
    np.fill_diagonal(out, new_stay)
    return out / out.sum(axis=1, keepdims=True)


def mixing(mu: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """IMM interaction step.

    Returns (c, M): predicted mode probabilities ``c_j = sum_i P_ij mu_i`` and mixing probabilities
    ``M[i, j] = P(mode i at k-1 | mode j at k) = P_ij mu_i / c_j`` (columns sum to 1).
    """
    return _condition(P * mu[:, None])


def _condition(joint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From ``joint[i, j] = P(i at k-1, j at k)``: the distribution of ``j`` (normalised, floored) and the
    conditional ``P(i at k-1 | j at k)`` (columns sum to 1)."""
    c = np.maximum(joint.sum(axis=0), _FLOOR)
    return c / c.sum(), joint / c[None, :]


def update_mode_probabilities(c: np.ndarray, likelihood: np.ndarray) -> np.ndarray:
    """Posterior mode probabilities ``mu_j ~ c_j * Lambda_j``; likelihoods may be on any common scale."""
    lik = np.asarray(likelihood, float)
    top = lik.max()
    if not np.isfinite(top) or top <= 0:
        mu = c.copy()
    else:
        mu = c * (lik / top)
    mu = np.maximum(mu, _FLOOR)
    return mu / mu.sum()


def name_double_support(mu: np.ndarray, lead: float, scale: float) -> np.ndarray:
    """Share the double-support probability between LDS and RDS by which foot leads.

    A double support is named after the leading foot (``GaitPhase``): with the left leg ``lead`` [m] ahead of
    the right (x in base_link), LDS is favoured by ``sigmoid(lead / scale)`` against RDS. The total double
    support probability and the single-support modes are unchanged. ``scale <= 0`` leaves ``mu`` as it is.
    """
    if scale <= 0:
        return mu
    lds, rds = GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.RIGHT_DOUBLE_SUPPORT
    total = mu[lds] + mu[rds]
    p_left = 1.0 / (1.0 + np.exp(-np.clip(lead / scale, -50.0, 50.0)))
    a, b = mu[lds] * p_left, mu[rds] * (1.0 - p_left)
    if a + b <= 0:
        return mu
    out = mu.copy()
    out[lds], out[rds] = total * a / (a + b), total * b / (a + b)
    out = np.maximum(out, _FLOOR)
    return out / out.sum()


def weigh_double_support_by_separation(mu: np.ndarray, is_double_support: np.ndarray, separation: float,
                                       min_separation: float, width: float) -> np.ndarray:
    """Likelihood term of the legs' fore-aft separation: a double support has one foot about a step ahead.

    ``separation`` [m] is ``x_left - x_right`` in base_link. The double-support states (``is_double_support``,
    bool (S,)) are weighed with ``sigmoid((|separation| - min_separation) / width)``, the single-support ones
    with 1, then ``mu`` is renormalised: with the legs side by side (the swing leg passing the stance leg, or a
    freezing shuffle) a double support is unlikely, whatever the velocities say. ``min_separation <= 0`` or
    ``width <= 0`` leaves ``mu`` as it is.
    """
    if min_separation <= 0 or width <= 0:
        return mu
    z = np.clip((abs(separation) - min_separation) / width, -50.0, 50.0)
    factor = np.where(is_double_support, 1.0 / (1.0 + np.exp(-z)), 1.0)
    out = np.maximum(np.asarray(mu, float) * factor, _FLOOR)
    return out / out.sum()


# The two terminal-swing states of the chain (see :class:`GaitChain`): (swing phase, the double support it ends in).
_TERMINAL = ((GaitPhase.LEFT_STANCE_RIGHT_SWING, GaitPhase.RIGHT_DOUBLE_SUPPORT),
             (GaitPhase.RIGHT_STANCE_LEFT_SWING, GaitPhase.LEFT_DOUBLE_SUPPORT))


class GaitChain:
    """The IMM's Markov chain: S states, each tied to one of the four motion models and reported as a phase.

    Without terminal swing the chain is the four gait phases themselves (S = 4, state = model = phase). With
    it, each single support gets a second state at its end (S = 6, states 4 and 5): the swinging leg has
    stopped before its heel strikes, so at laser height it moves as in the double support that follows. That
    state shares that double support's particle sets and likelihood (``model``), but counts as the swing phase
    (``phase``). Without it a leg that stops one scan before contact is called a double support one scan
    early, the largest systematic phase error on simulated walks (tuned on seeds 101-102 only).

    ``P`` (S, S) is the nominal matrix for ``transition_dt``: the four phase rows as configured, except that a
    single support's move to the double support goes through its terminal state, which stays with
    ``terminal_stay`` and otherwise enters that double support.
    """

    def __init__(self, transitions: np.ndarray, terminal_swing: bool, terminal_stay: float):
        P4 = np.asarray(transitions, float).reshape(N_MODES, N_MODES)
        terminal = _TERMINAL if terminal_swing else ()
        self.n_states = S = N_MODES + len(terminal)
        self.model = np.r_[np.arange(N_MODES), [ds for _, ds in terminal]].astype(int)
        self.phase = np.r_[np.arange(N_MODES), [sw for sw, _ in terminal]].astype(int)
        P = np.zeros((S, S))
        P[:N_MODES, :N_MODES] = P4
        for t, (swing, ds) in enumerate(terminal, start=N_MODES):
            P[swing, t], P[swing, ds] = P4[swing, ds], 0.0
            P[t, t], P[t, ds] = terminal_stay, 1.0 - terminal_stay
        self.P = P
        self._to_model = np.eye(N_MODES)[self.model]  # (S, 4) indicator
        self._to_phase = np.eye(N_MODES)[self.phase]

    def from_phases(self, p: np.ndarray) -> np.ndarray:
        """State probabilities (S,) with the four phases' probabilities on their own states (terminal: 0)."""
        out = np.full(self.n_states, _FLOOR)
        out[:N_MODES] = np.asarray(p, float)
        return out / out.sum()

    def models(self, mu: np.ndarray) -> np.ndarray:
        """Probabilities (4,) of the motion models (particle sets) given state probabilities ``mu`` (S,)."""
        return mu @ self._to_model

    def phases(self, mu: np.ndarray) -> np.ndarray:
        """Probabilities (4,) of the gait phases given state probabilities ``mu`` (S,)."""
        return mu @ self._to_phase

    def model_mixing(self, mu: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """IMM interaction over the chain, aggregated to the motion models.

        Returns (c, c_models, M): predicted state probabilities (S,), predicted model probabilities (4,) and
        ``M[i, j] = P(model i at k-1 | model j at k)`` (4, 4; columns sum to 1), for the particle mixing.
        """
        joint = P * mu[:, None]  # (S, S): P(state r at k-1, state s at k)
        c = _condition(joint)[0]
        c_models, M = _condition(self._to_model.T @ joint @ self._to_model)
        return c, c_models, M

    def state_likelihood(self, model_likelihood: np.ndarray) -> np.ndarray:
        """Each state's likelihood (S,) is its model's (4,)."""
        return np.asarray(model_likelihood, float)[self.model]
