"""Unscented Kalman filter of the planar CoM in ``base_link`` (the equations of filterpy's
``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints``, in :class:`MerweUkf`), with two motion models.

``paper`` (Chalvatzaki et al. 2019, Eq. 1), state (qx [m], qy [m], v [m/s], omega [rad/s])::

    qx' = qx + v cos(omega dt) dt        qy' = qy + v sin(omega dt) dt
    v'  = v + eta_v                      omega' = omega + eta_omega

``ctrv``: the standard constant turn rate and velocity model with a heading state,
state (qx [m], qy [m], theta [rad], v [m/s], omega [rad/s]); positions follow the arc of radius v/omega.

Process noise: the paper gives sigma_v = 0.98 m/s and sigma_omega = 1.88 rad/s. They are read here as the
spread a random walk of v and omega accumulates in one second (white accelerations of intensity
sigma^2 [m^2/s^3], [rad^2/s^3]), so the filter does not depend on how often it predicts: over dt the
velocity variance grows by sigma_v^2 dt, and the position along the direction of motion by the exact
integral sigma_v^2 dt^3 / 3 (correlated with v by sigma_v^2 dt^2 / 2). An optional isotropic position
noise ``position_noise`` [m/sqrt(s)] adds sigma_p^2 dt to both positions (0 in the paper's model), and an
optional ``velocity_damping`` lambda [1/s] lets the speed decay, v' = exp(-lambda dt) v + eta_v (0 in the
paper): the CoM relative to the rollator has no lasting speed, and without damping a camera gap is
bridged by flying off at the last speed.
Predictions longer than ``max_predict_step`` [s] are split into equal sub-steps (the paper's model changes
with dt, since its direction of motion is omega * dt). The estimator predicts to every gait_state stamp, so
in operation each prediction is one LRF period.

Observation: the detected CoM (qx, qy), linear, noise SD ``obs_sigma`` = (0.15, 0.20) m in the paper.
Sigma points: alpha = 1, beta = 2, kappa = 0, so every weight is non-negative and the unscented
transform cannot produce an indefinite covariance.

Implementation: :class:`MerweUkf` is a lean numpy version of filterpy's filter (precomputed weights,
LAPACK ``dpotrf`` directly, all sigma points at once, the linear update in closed form with an explicit
2 x 2 inverse); filterpy's per-call overhead was most of the step's time. ``tests/unit/test_com_ukf.py``
keeps filterpy as the reference: with both models the state and covariance equal filterpy's to 1e-10
after a step from the same state, and to 1e-9 along 400-step random trajectories.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dpotrf as _dpotrf

MODELS = ("paper", "ctrv")
# Caps on the SDs a prediction may reach (a CoM uncertain by more is unknown anyway): without them a
# camera gap of minutes grows P without bound, and a heading SD whose sigma points (at +-sqrt(5) SD)
# pass +-pi breaks the wrapped unscented transform (the update then loses positive definiteness).
MAX_SD_POSITION = 5.0             # [m]
MAX_SD_SPEED = 3.0                # [m/s]
MAX_SD_TURN_RATE = 6.0            # [rad/s]
MAX_SD_HEADING = 0.9 * math.pi / math.sqrt(5.0)  # [rad]
MAX_SUBSTEPS = 100
GATE_CHI2_2DOF_999 = 13.815510557964274  # chi-square 2 dof, 0.999 quantile


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class UkfConfig:
    """Noise and initialisation of the CoM filter (see module docstring for the meaning).

    ``motion_model`` (one of ``MODELS``), ``sigma_v`` [m/s per sqrt(s)], ``sigma_omega`` [rad/s per sqrt(s)],
    ``position_noise`` [m/sqrt(s)], ``velocity_damping`` [1/s] (0: none, the paper), ``obs_sigma`` (x, y) [m],
    ``init_sigma_v`` [m/s] and ``init_sigma_omega`` [rad/s] are the initial SDs of the unobserved velocities,
    ``init_sigma_theta`` [rad] the CTRV heading's, ``max_predict_step`` [s]. The fields are named as the
    com_estimator parameters that set them (``gaitstab_ros.com.config``; ``init_sigma_theta`` has none).
    """

    motion_model: str = "paper"
    sigma_v: float = 0.98
    sigma_omega: float = 1.88
    position_noise: float = 0.0          # the paper's model; the project default (config.py) is 0.3
    velocity_damping: float = 0.0        # the paper's model; the project default (config.py) is 0.5
    obs_sigma: tuple[float, float] = (0.15, 0.20)  # the paper's; the project default (config.py) is 0.03
    init_sigma_v: float = 0.5
    init_sigma_omega: float = 1.0
    init_sigma_theta: float = MAX_SD_HEADING
    max_predict_step: float = 0.05

    def __post_init__(self) -> None:
        if self.motion_model not in MODELS:
            raise ValueError(f"unknown CoM motion model {self.motion_model!r}; choose one of {MODELS}")
        if min(self.obs_sigma) <= 0 or self.max_predict_step <= 0:
            raise ValueError("obs_sigma and max_predict_step must be positive")


# ----------------------------------------------------------------------------------------------------------
# Motion models
# ----------------------------------------------------------------------------------------------------------
class PaperModel:
    """The paper's Eq. 1 on (qx, qy, v, omega)."""

    name = "paper"
    dim_x = 4
    # largest meaningful SD per state [m, m, m/s, rad/s]; see ComUkf.predict
    max_sd = np.array([MAX_SD_POSITION, MAX_SD_POSITION, MAX_SD_SPEED, MAX_SD_TURN_RATE])

    def __init__(self, cfg: UkfConfig):
        self.cfg = cfg

    def fx_batch(self, X: np.ndarray, dt: float) -> np.ndarray:
        """Eq. 1 applied to each row of ``X`` (m, 4) (with the optional speed damping)."""
        out = X.copy()
        a = X[:, 3] * dt
        out[:, 0] += X[:, 2] * np.cos(a) * dt
        out[:, 1] += X[:, 2] * np.sin(a) * dt
        if self.cfg.velocity_damping > 0.0:
            out[:, 2] *= math.exp(-self.cfg.velocity_damping * dt)
        return out

    def fx(self, x: np.ndarray, dt: float) -> np.ndarray:
        return self.fx_batch(np.asarray(x, dtype=float)[None, :], dt)[0]

    def Q(self, x: np.ndarray, dt: float) -> np.ndarray:
        c = self.cfg
        a = float(x[3]) * dt
        dx, dy = math.cos(a), math.sin(a)
        qv = c.sigma_v ** 2
        p3, p2, pp = qv * dt ** 3 / 3.0, qv * dt ** 2 / 2.0, c.position_noise ** 2 * dt
        return np.array([[dx * dx * p3 + pp, dx * dy * p3, dx * p2, 0.0],
                         [dx * dy * p3, dy * dy * p3 + pp, dy * p2, 0.0],
                         [dx * p2, dy * p2, qv * dt, 0.0],
                         [0.0, 0.0, 0.0, c.sigma_omega ** 2 * dt]])

    def initial(self, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.cfg
        x = np.array([z[0], z[1], 0.0, 0.0])
        P = np.zeros((4, 4))
        P[:2, :2] = R
        P[2, 2] = c.init_sigma_v ** 2
        P[3, 3] = c.init_sigma_omega ** 2
        return x, P

    @staticmethod
    def marginal(x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x.copy(), P.copy()

    residual_x = staticmethod(np.subtract)
    x_mean = None


class CtrvModel:
    """Constant turn rate and velocity on (qx, qy, theta, v, omega)."""

    name = "ctrv"
    dim_x = 5
    max_sd = np.array([MAX_SD_POSITION, MAX_SD_POSITION, MAX_SD_HEADING, MAX_SD_SPEED, MAX_SD_TURN_RATE])
    _MARGINAL = [0, 1, 3, 4]

    def __init__(self, cfg: UkfConfig):
        self.cfg = cfg

    def fx_batch(self, X: np.ndarray, dt: float) -> np.ndarray:
        """CTRV applied to each row of ``X`` (m, 5); straight-line limit for |omega| < 1e-6 rad/s."""
        out = X.copy()
        th, v, w = X[:, 2], X[:, 3], X[:, 4]
        th2 = th + w * dt
        turning = np.abs(w) > 1e-6
        w_safe = np.where(turning, w, 1.0)
        dx = np.where(turning, v / w_safe * (np.sin(th2) - np.sin(th)), v * np.cos(th) * dt)
        dy = np.where(turning, v / w_safe * (np.cos(th) - np.cos(th2)), v * np.sin(th) * dt)
        out[:, 0] += dx
        out[:, 1] += dy
        out[:, 2] = _wrap(th2)
        if self.cfg.velocity_damping > 0.0:
            out[:, 3] *= math.exp(-self.cfg.velocity_damping * dt)
        return out

    def fx(self, x: np.ndarray, dt: float) -> np.ndarray:
        return self.fx_batch(np.asarray(x, dtype=float)[None, :], dt)[0]

    def Q(self, x: np.ndarray, dt: float) -> np.ndarray:
        c = self.cfg
        th = x[2]
        d = np.array([math.cos(th), math.sin(th)])
        qv, qw = c.sigma_v ** 2, c.sigma_omega ** 2
        Q = np.zeros((5, 5))
        Q[:2, :2] = np.outer(d, d) * qv * dt ** 3 / 3.0 + np.eye(2) * c.position_noise ** 2 * dt
        Q[:2, 3] = Q[3, :2] = d * qv * dt ** 2 / 2.0
        Q[3, 3] = qv * dt
        Q[2, 2] = qw * dt ** 3 / 3.0
        Q[2, 4] = Q[4, 2] = qw * dt ** 2 / 2.0
        Q[4, 4] = qw * dt
        return Q

    def initial(self, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.cfg
        x = np.array([z[0], z[1], 0.0, 0.0, 0.0])
        P = np.diag([R[0, 0], R[1, 1], c.init_sigma_theta ** 2, c.init_sigma_v ** 2, c.init_sigma_omega ** 2])
        P[:2, :2] = R
        return x, P

    @classmethod
    def marginal(cls, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = cls._MARGINAL
        return x[i].copy(), P[np.ix_(i, i)].copy()

    @staticmethod
    def residual_x(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """a - b with the heading difference wrapped; rows of 2D ``a`` are states."""
        d = np.subtract(a, b)
        d[..., 2] = _wrap(d[..., 2])
        return d

    @staticmethod
    def x_mean(sigmas: np.ndarray, Wm: np.ndarray) -> np.ndarray:
        x = np.dot(Wm, sigmas)
        x[2] = math.atan2(np.dot(Wm, np.sin(sigmas[:, 2])), np.dot(Wm, np.cos(sigmas[:, 2])))
        return x


def make_model(cfg: UkfConfig):
    return PaperModel(cfg) if cfg.motion_model == "paper" else CtrvModel(cfg)


# ----------------------------------------------------------------------------------------------------------
# Unscented Kalman filter core
# ----------------------------------------------------------------------------------------------------------
class MerweUkf:
    """The unscented Kalman filter equations of filterpy's ``UnscentedKalmanFilter`` with
    ``MerweScaledSigmaPoints``, without its per-call overhead, for a state whose first two entries are
    observed directly (the CoM position (qx, qy) [m] in base_link).

    ``x`` (n,) and ``P`` (n, n) are the state and covariance in the model's units. Sigma points: the rows of
    the upper Cholesky factor U of (n + lambda) P (P = U^T U / (n + lambda), LAPACK ``dpotrf``), added to
    and subtracted from x with the model's ``residual_x`` (which wraps angles), ordered x, x + U_k, x - U_k
    as filterpy's; weights Wm, Wc as filterpy's for (``alpha``, ``beta``, ``kappa``).

    ``predict`` is filterpy's: the sigma points through ``fx_batch``, their weighted mean (the model's
    ``x_mean``, e.g. a circular mean of an angle) and covariance (residuals by ``residual_x``) plus Q.
    ``update`` is the Kalman update in closed form, which is what filterpy's unscented update computes for
    a linear observation from sigma points drawn at (x, P): their images are x[:2] +- U_k[:2], so
    S = P[:2, :2] + R and Pxz = P[:, :2] exactly (an angle's offsets must stay within +-pi for the wrapped
    residuals to agree, which the heading cap of :class:`ComUkf` and the default ``init_sigma_theta``
    guarantee). The unit tests check both steps against filterpy (1e-10 per step, 1e-9 over 400 steps).
    """

    def __init__(self, model, alpha: float = 1.0, beta: float = 2.0, kappa: float = 0.0):
        n = model.dim_x
        lam = alpha ** 2 * (n + kappa) - n
        self.n = n
        self.scale = lam + n                          # sigma points: U^T U = scale * P
        self.Wm = np.full(2 * n + 1, 0.5 / (n + lam))
        self.Wc = self.Wm.copy()
        self.Wm[0] = lam / (n + lam)
        self.Wc[0] = lam / (n + lam) + (1.0 - alpha ** 2 + beta)
        self._fx_batch = model.fx_batch
        self._residual = model.residual_x
        self._mean = model.x_mean
        self._vector_residual = model.residual_x is np.subtract
        self.x = np.zeros(n)
        self.P = np.eye(n)

    def sigma_points(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The 2n + 1 sigma points (rows) of N(x, P); raises ``np.linalg.LinAlgError`` when P is not
        positive definite."""
        U, info = _dpotrf(self.scale * P, lower=0, clean=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"covariance is not positive definite (dpotrf info {info})")
        n = self.n
        sigmas = np.empty((2 * n + 1, n))
        sigmas[0] = x
        if self._vector_residual:
            np.add(x, U, out=sigmas[1:n + 1])
            np.subtract(x, U, out=sigmas[n + 1:])
        else:  # x - (-U_k) and x - U_k through the model's (angle-wrapping) subtraction, as filterpy
            offsets = np.empty((2 * n, n))
            np.negative(U, out=offsets[:n])
            offsets[n:] = U
            sigmas[1:] = self._residual(x, offsets)
        return sigmas

    def predict(self, dt: float, Q: np.ndarray) -> None:
        """One unscented prediction over ``dt`` [s] with process noise ``Q`` (n, n)."""
        sigmas = self._fx_batch(self.sigma_points(self.x, self.P), dt)
        x = self.Wm @ sigmas if self._mean is None else self._mean(sigmas, self.Wm)
        d = sigmas - x if self._vector_residual else self._residual(sigmas, x)
        self.P = (d.T * self.Wc) @ d + Q
        self.x = x

    def update(self, z: np.ndarray, R: np.ndarray) -> None:
        """Fuse an observation ``z`` (2,) of x[:2] with noise covariance ``R`` (2, 2) (same units as x[:2]).
        Raises ``np.linalg.LinAlgError`` when the innovation covariance is singular."""
        P = self.P
        S = P[:2, :2] + R
        (a, b), (c, d) = S.tolist()
        det = a * d - b * c
        if not det > 0.0:
            raise np.linalg.LinAlgError(f"innovation covariance is not positive definite (det {det})")
        S_inv = np.array([[d, -b], [-c, a]]) / det
        K = P[:, :2] @ S_inv                          # Pxz S^-1
        self.x = self.x + K @ (z - self.x[:2])
        self.P = P - K @ S @ K.T


# ----------------------------------------------------------------------------------------------------------
# Filter
# ----------------------------------------------------------------------------------------------------------
class ComUkf:
    """The CoM filter: ``initialise`` at a first measurement, then ``predict(dt)`` / ``update(z)``.

    Keeps the covariance symmetric after every step; ``state()`` / ``restore()`` snapshot and roll back
    (the estimator uses them for measurements that arrive late). ``mahalanobis2(z)`` is the squared
    Mahalanobis distance of a measurement from the current prediction (for gating).
    """

    def __init__(self, cfg: UkfConfig = UkfConfig()):
        self.cfg = cfg
        self.model = make_model(cfg)
        self.kf = MerweUkf(self.model, alpha=1.0, beta=2.0, kappa=0.0)  # kf.x, kf.P: the state
        self.repairs = 0  # times P had to be made positive definite again after an update
        self._max_var_list = (self.model.max_sd ** 2).tolist()
        self._wrap_heading = self.model.name == "ctrv"
        self.R = np.diag(np.square(cfg.obs_sigma))
        self.initialised = False

    # -- state ------------------------------------------------------------------------------------------
    def initialise(self, z: np.ndarray) -> None:
        """Start at the detection ``z`` = (x, y) [m] in base_link (the model's initial covariance)."""
        self.kf.x, self.kf.P = self.model.initial(np.asarray(z, dtype=float), self.R)
        self.initialised = True

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the state x (n,) and covariance P (n, n)."""
        return self.kf.x.copy(), self.kf.P.copy()

    def restore(self, x: np.ndarray, P: np.ndarray) -> None:
        """Continue from a state of :meth:`state` (copied)."""
        self.kf.x, self.kf.P = x.copy(), P.copy()
        self.initialised = True

    def marginal(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y, v, omega) and their 4x4 covariance."""
        return self.model.marginal(self.kf.x, self.kf.P)

    @property
    def position(self) -> np.ndarray:
        return self.kf.x[:2].copy()

    # -- steps ------------------------------------------------------------------------------------------
    def predict(self, dt: float) -> None:
        """Propagate by ``dt`` [s] (>= 0), in sub-steps of at most ``max_predict_step`` (at most
        ``MAX_SUBSTEPS`` of them: a gap of minutes costs no more than 5 s; by then the covariance caps hold
        anyway)."""
        if dt <= 0.0:
            return
        n = min(MAX_SUBSTEPS, max(1, math.ceil(dt / self.cfg.max_predict_step - 1e-9)))
        h = dt / n
        for _ in range(n):
            self.kf.predict(h, self.model.Q(self.kf.x, h))
            self._limit_covariance()
        P = self.kf.P
        self.kf.P = 0.5 * (P + P.T)

    def _repair(self) -> None:
        """Make P positive definite again by lifting its eigenvalues to a floor (counted)."""
        w, V = np.linalg.eigh(self.kf.P)
        floor = 1e-9 * max(float(w.max()), 1e-12)
        self.kf.P = (V * np.maximum(w, floor)) @ V.T
        self.kf.P = 0.5 * (self.kf.P + self.kf.P.T)
        self.repairs += 1

    def _limit_covariance(self) -> bool:
        """Scale rows/columns of P whose SD exceeds the model's cap (P -> D P D with D diagonal and
        positive, so P stays positive definite and the correlations are kept). True if P changed."""
        var = self.kf.P.diagonal()
        if not any(map(operator.gt, var.tolist(), self._max_var_list)):  # (cheaper than numpy's any at n = 5)
            return False
        d = np.minimum(1.0, self.model.max_sd / np.sqrt(np.maximum(var, 1e-300)))
        self.kf.P = self.kf.P * d[:, None] * d[None, :]
        return True

    def innovation(self, z: np.ndarray, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Residual z - H x and its covariance S = H P H^T + R (the observation is linear)."""
        y = np.asarray(z, dtype=float) - self.kf.x[:2]
        S = self.kf.P[:2, :2] + (self.R if R is None else R)
        return y, S

    def mahalanobis2(self, z: np.ndarray, R: np.ndarray | None = None) -> float:
        """y^T S^-1 y for the 2x2 innovation covariance S (closed form)."""
        y, S = self.innovation(z, R)
        (a, b), (c, d) = S.tolist()
        y0, y1 = y.tolist()
        det = a * d - b * c
        if not det > 0.0:
            return math.inf
        return (d * y0 * y0 - (b + c) * y0 * y1 + a * y1 * y1) / det

    def update(self, z: np.ndarray, R: np.ndarray | None = None) -> None:
        """Fuse a CoM detection ``z`` = (x, y) [m] in base_link with noise covariance ``R`` (2, 2) [m^2]
        (default: the configured ``obs_sigma``)."""
        self.kf.update(np.asarray(z, dtype=float), self.R if R is None else np.asarray(R, dtype=float))
        P = self.kf.P
        self.kf.P = 0.5 * (P + P.T)
        if _dpotrf(self.kf.P, lower=0, clean=0)[1] != 0:
            self._repair()
        if self._wrap_heading:
            self.kf.x[2] = float(_wrap(self.kf.x[2]))
