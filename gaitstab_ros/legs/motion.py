"""Phase-specific motion models of one leg at laser height, in ``base_link``, and the gait speeds they use.

State per particle: ``[x, y, vx, vy]`` [m, m, m/s, m/s]. A leg's velocity is an Ornstein-Uhlenbeck process
relaxing towards a target set by its role in the current gait phase:

- **stance**: the foot stands on the ground, so at laser height the leg moves (almost) with the ground, whose
  velocity in ``base_link`` is ``g`` (the rollator's motion reversed, plus the shank's slow lean over the
  ankle): target ``g``, strong damping, small spread ``stance_velocity_std``;
- **swing**: the leg moves forward relative to the stance leg: target ``g + (s, 0)`` with ``s`` the mean swing
  speed relative to stance, weaker damping, spread ``swing_velocity_spread * s`` (at least the stance spread);
- **pre-swing** (the trailing leg of a double support): the foot is still down but the knee flexes, so at laser
  height the shank already moves forward: target ``g + (a s, 0)`` with ``a = preswing_speed_share``, the swing
  damping, and a spread between the stance and the swing spread in the same share
  (``stance_std + a (swing_std - stance_std)``). ``a = 0`` is the stance role (a leg standing still until toe-off,
  the old model; real gait at 0.35 m has the trailing shank at about half the swing speed over the ground).

The lateral velocity relaxes to ``g_y`` in both roles. Each is discretised exactly: over ``dt`` the velocity
keeps ``rho = exp(-damping dt)`` of its offset from the target and gains noise of std ``std sqrt(1 - rho^2)``,
so the ``*_std`` values are stationary spreads. Position moves with the new velocity (with strong damping a
mode's velocity, not the one the particle brought from another mode, sets its displacement).

``g`` and ``s`` depend on the person and the rollator's speed; :class:`GaitSpeedEstimator` learns them online
from the tracked legs.
"""

from __future__ import annotations

import math

import numpy as np

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.imm import LOADING, N_ROLES, PRESWING, ROLE, STANCE, SWING, SWING_ROLE


def role_speed_shares(preswing_speed_share: float, loading_speed_share: float = 0.0) -> np.ndarray:
    """Each role's mean forward speed over the ground as a share of the swing speed (N_ROLES,)."""
    shares = np.zeros(N_ROLES)
    shares[STANCE], shares[SWING_ROLE] = 0.0, 1.0
    shares[PRESWING], shares[LOADING] = preswing_speed_share, loading_speed_share
    return shares


class PhaseMotionModel:
    """Propagates particles (..., N, 4) given a per-set motion role (...,), ``g`` (2,) and ``s`` [m/s]."""

    def __init__(self, config: LegTrackerConfig):
        self.config = config
        self.shares = role_speed_shares(config.preswing_speed_share, config.loading_speed_share)
        self.damping = np.zeros(N_ROLES)
        self.damping[STANCE] = self.damping[LOADING] = config.stance_damping
        self.damping[SWING_ROLE] = self.damping[PRESWING] = config.swing_damping

    def role_velocity(self, role: np.ndarray, ground_velocity_x: float, swing_speed: float
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Stationary mean and spread of the forward velocity [m/s] of a leg in ``role`` (role ints)."""
        cfg = self.config
        role = np.asarray(role, int)
        stance_sd = cfg.stance_velocity_std
        swing_sd = max(cfg.swing_velocity_spread * swing_speed, stance_sd)
        share = self.shares[role]
        return ground_velocity_x + share * swing_speed, stance_sd + share * (swing_sd - stance_sd)

    def predict(self, x: np.ndarray, role: np.ndarray, dt: float, ground_velocity: np.ndarray,
                swing_speed: float, rng: np.random.Generator) -> np.ndarray:
        """Particles ``x`` (..., N, 4) after ``dt`` [s]; ``role`` (...) picks the model per particle set
        (role ints of :mod:`gaitstab_ros.legs.imm`, or booleans: True swing, False stance)."""
        if dt <= 0:
            return x.copy()
        cfg = self.config
        role = np.asarray(role)
        if role.dtype == bool:
            role = np.where(role, SWING_ROLE, STANCE)
        role = role.astype(int)[..., None]  # broadcast over particles
        rho_x = np.exp(-self.damping[role] * dt)
        target_x, sd = self.role_velocity(role, float(ground_velocity[0]), swing_speed)
        sd_x = sd * np.sqrt(1.0 - rho_x ** 2)
        rho_y = math.exp(-cfg.lateral_damping * dt)
        sd_y = cfg.lateral_velocity_std * math.sqrt(1.0 - rho_y ** 2)
        noise = rng.standard_normal(x.shape[:-1] + (2,))
        out = np.empty_like(x)
        vx = target_x + (x[..., 2] - target_x) * rho_x + sd_x * noise[..., 0]
        vy = ground_velocity[1] + (x[..., 3] - ground_velocity[1]) * rho_y + sd_y * noise[..., 1]
        out[..., 0] = x[..., 0] + vx * dt
        out[..., 1] = x[..., 1] + vy * dt
        out[..., 2] = vx
        out[..., 3] = vy
        return out


_MAX_SPEED = 3.0  # [m/s] clip of one finite-difference leg velocity


class GaitSpeedEstimator:
    """Online estimates of the stance legs' velocity ``g`` (2,) and the swing speed ``s`` over it [m/s].

    Two consecutive scans with both legs detected give one observation: each leg's velocity from its
    displacement (finite differences of the tracked positions, so free of the motion model's own pull).
    ``g`` averages the legs weighted by the probability that each has its foot down (stance or pre-swing), a
    pre-swing leg's velocity less its expected lead ``preswing_speed_share * s``; ``s`` averages
    ``vx - g_x`` of a leg that swings with probability above 1/2. Both are running means at first and then
    low-pass filters with time constant ``tau`` [s] (the person's speed changes slowly), fed with velocities
    clipped to +-3 m/s and only from the second scan after a (re)start of a leg; ``s`` starts at
    ``swing_speed_init`` and never drops below ``swing_speed_min``.
    """

    def __init__(self, tau: float, swing_speed_init: float, swing_speed_min: float,
                 preswing_speed_share: float = 0.0, loading_speed_share: float = 0.0):
        self.tau = tau
        self.swing_speed_init = swing_speed_init
        self.swing_speed_min = swing_speed_min
        down = (~SWING).astype(float)  # (mode, leg): the foot is on the ground (stance or pre-swing)
        self._stance_share = down / down.sum(axis=1, keepdims=True)
        # (mode, leg): expected lead over the ground, in units of s, of a foot-down leg
        self._lead_share = role_speed_shares(preswing_speed_share, loading_speed_share)[ROLE] * down
        self._swing = SWING.astype(float)
        self.reset()

    def forget_positions(self) -> None:
        """A leg was restarted: its displacement to the next scan is no motion."""
        self._last = None

    def reset(self) -> None:
        self.ground_velocity = np.zeros(2)
        self._swing_speed = self.swing_speed_init
        self._last: np.ndarray | None = None  # both legs' positions at the previous scan
        self._n_g = 0
        self._n_s = 0

    @property
    def swing_speed(self) -> float:
        return max(self._swing_speed, self.swing_speed_min)

    def update(self, positions: np.ndarray, both_visible: bool, mode_probabilities: np.ndarray, dt: float) -> None:
        """Positions (2 legs, 2) after this scan's update; ``dt`` [s] since the previous scan."""
        if not both_visible or dt <= 0:
            self._last = None if not both_visible else np.array(positions, float)
            return
        if self._last is not None:
            # clipped: one bad association (a jump of decimetres) must not throw the estimate far off
            velocity = np.clip((positions - self._last) / dt, -_MAX_SPEED, _MAX_SPEED)  # (2 legs, 2)
            self._n_g += 1
            a = max(min(1.0, dt / self.tau), 1.0 / self._n_g)
            w = mode_probabilities @ self._stance_share  # (2 legs,): weight of each leg in g
            lead = (mode_probabilities @ (self._stance_share * self._lead_share)) * self.swing_speed  # (2 legs,)
            observed = w @ velocity - np.array([lead.sum(), 0.0])
            self.ground_velocity = self.ground_velocity + a * (observed - self.ground_velocity)
            p_swing = mode_probabilities @ self._swing  # (2 legs,)
            leg = int(np.argmax(p_swing))
            if p_swing[leg] > 0.5:
                self._n_s += 1
                b = max(min(1.0, dt / self.tau), 1.0 / (self._n_s + 1))  # the initial guess counts once
                self._swing_speed += b * (velocity[leg, 0] - self.ground_velocity[0] - self._swing_speed)
        self._last = np.array(positions, float)
