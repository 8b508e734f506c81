"""Baseline leg tracker for comparison: a nearest-neighbour Kalman filter per leg, gait phase by rule.

Same detector, start and loss rules as :class:`gaitstab_ros.legs.tracker.LegTracker`, but each leg is a
constant-velocity Kalman filter (filterpy) that takes the nearest detection within ``gate_radius`` of its
prediction (the two legs never take the same one: the pair of choices with the smallest total distance wins),
and the phase comes
from the legs' estimated velocities:

- ``vx_left - vx_right > swing_speed``: the left leg swings -> RIGHT_STANCE_LEFT_SWING;
- ``vx_right - vx_left > swing_speed``: LEFT_STANCE_RIGHT_SWING;
- otherwise double support, named after the leading (larger x, nearer the rollator) foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import Detections, LegDetector
from gaitstab_ros.legs.estimate import GaitEstimate, LegEstimate, TrackStatus
from gaitstab_ros.legs.tracker import pick_leg_pair
from gaitstab_ros.types import GaitPhase, LaserScanData


@dataclass(frozen=True)
class BaselineConfig:
    """``accel_std`` [m/s^2]: CV white-acceleration noise; ``gate_radius`` [m]: farthest detection a leg takes;
    ``swing_speed`` [m/s]: relative-speed threshold of the phase rule. Defaults tuned (grid search) on the
    simulated tuning seeds 101-102, like the tracker's."""

    accel_std: float = 25.0
    gate_radius: float = 0.4
    swing_speed: float = 0.4


def rule_phase(left: LegEstimate, right: LegEstimate, swing_speed: float) -> GaitPhase:
    """Gait phase from the legs' velocities and positions (module docstring)."""
    dv = float(left.velocity[0] - right.velocity[0])
    if dv > swing_speed:
        return GaitPhase.RIGHT_STANCE_LEFT_SWING
    if dv < -swing_speed:
        return GaitPhase.LEFT_STANCE_RIGHT_SWING
    return GaitPhase.LEFT_DOUBLE_SUPPORT if left.position[0] >= right.position[0] else GaitPhase.RIGHT_DOUBLE_SUPPORT


class NearestNeighbourKFTracker:
    """Scan in, :class:`GaitEstimate` out (``phase_probabilities`` is one-hot). No randomness."""

    def __init__(self, config: LegTrackerConfig, baseline: BaselineConfig | None = None):
        self.config = config
        self.baseline = baseline or BaselineConfig()
        self.detector = LegDetector(config)
        self.kfs: list[KalmanFilter] = []
        self.initialised = False
        self.last_stamp: float | None = None
        self.unseen = np.zeros(2)
        self.resets = 0

    def _new_kf(self, pos: np.ndarray) -> KalmanFilter:
        cfg = self.config
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([pos[0], pos[1], 0.0, 0.0])
        kf.P = np.diag([cfg.init_position_std ** 2] * 2 + [cfg.init_velocity_std ** 2] * 2)
        kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
        kf.R = np.eye(2) * cfg.measurement_std ** 2
        return kf

    def _predict(self, kf: KalmanFilter, dt: float) -> None:
        q = self.baseline.accel_std ** 2
        kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        g = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        kf.Q = g @ g.T * q
        kf.predict()

    def step(self, scan: LaserScanData) -> GaitEstimate:
        return self.step_detections(self.detector.detect(scan))

    def step_detections(self, det: Detections) -> GaitEstimate:
        cfg = self.config
        stamp = det.stamp
        if not det.valid or not math.isfinite(stamp):
            return GaitEstimate.lost(stamp)
        if self.initialised:
            dt = stamp - self.last_stamp
            if dt < 0 or dt > cfg.max_time_gap:
                self._reset()
        if not self.initialised:
            return self._start(det)
        for kf in self.kfs:
            self._predict(kf, dt)
        choice = self._associate(det)
        std = np.where(det.merged, cfg.merged_measurement_std, cfg.measurement_std)
        visible = np.zeros(2, bool)
        for k, m in enumerate(choice):
            if m >= 0:
                self.kfs[k].update(det.positions[m], R=np.eye(2) * std[m] ** 2)
                visible[k] = True
        self.unseen = np.where(visible, 0.0, self.unseen + dt)
        self.last_stamp = stamp
        sep = float(np.hypot(*(self.kfs[0].x[:2] - self.kfs[1].x[:2])))
        pstd = [math.sqrt(np.trace(kf.P[:2, :2]) / 2) for kf in self.kfs]
        if ((self.unseen > cfg.max_coast_time).any() or max(pstd) > cfg.max_position_std
                or sep < cfg.min_leg_separation or sep > 1.5 * cfg.max_leg_separation):
            self._reset()
            return self._start(det)
        return self._estimate(stamp, visible)

    def _associate(self, det: Detections) -> tuple[int, int]:
        """Per leg the detection index it takes (-1: none), exclusive, by the smallest total distance."""
        M = len(det)
        if M == 0:
            return (-1, -1)
        d2 = np.full((2, M + 1), np.inf)
        for k, kf in enumerate(self.kfs):
            r = det.positions - kf.x[:2]
            dist = np.hypot(r[:, 0], r[:, 1])
            d2[k, 1:] = np.where(dist <= self.baseline.gate_radius, dist, np.inf)
        miss = 10.0  # cost of leaving a leg without a detection [m]: any gated one is preferred
        best, pick = np.inf, (-1, -1)
        for a in range(M + 1):
            for b in range(M + 1):
                if a and a == b:
                    continue
                c = (d2[0, a] if a else miss) + (d2[1, b] if b else miss)
                if c < best:
                    best, pick = c, (a - 1, b - 1)
        return pick

    def _reset(self) -> None:
        if self.initialised:
            self.resets += 1
        self.initialised = False
        self.kfs = []

    def _start(self, det: Detections) -> GaitEstimate:
        cfg = self.config
        home = np.array([(cfg.roi_x_min + cfg.roi_x_max) / 2, (cfg.roi_y_min + cfg.roi_y_max) / 2])
        pair = pick_leg_pair(det.positions, home, cfg.min_leg_separation, cfg.max_leg_separation)
        if pair is None:
            return GaitEstimate.lost(det.stamp)
        self.kfs = [self._new_kf(det.positions[pair[0]]), self._new_kf(det.positions[pair[1]])]
        self.initialised = True
        self.last_stamp = det.stamp
        self.unseen = np.zeros(2)
        return self._estimate(det.stamp, np.array([True, True]))

    def _estimate(self, stamp: float, visible: np.ndarray) -> GaitEstimate:
        legs = [LegEstimate(kf.x[:2].copy(), kf.x[2:].copy(), kf.P[:2, :2].copy(), bool(visible[k]))
                for k, kf in enumerate(self.kfs)]
        phase = rule_phase(legs[0], legs[1], self.baseline.swing_speed)
        p = np.zeros(4)
        p[phase] = 1.0
        status = TrackStatus.TRACKING if bool(visible.all()) else TrackStatus.PARTIAL
        return GaitEstimate(stamp, legs[0], legs[1], phase, p, status)
