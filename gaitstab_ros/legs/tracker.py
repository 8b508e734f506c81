"""The leg tracker: detection + IMM-PF/PDA filters + track management, one call per scan.

:meth:`LegTracker.step` takes a :class:`LaserScanData` and returns a :class:`GaitEstimate` stamped with the
scan's stamp. Track management:

- **start**: from the two leg candidates of one scan nearest the middle of the region of interest that are a
  plausible pair (``min_leg_separation``..``max_leg_separation`` apart); left is the one with larger y
  (``base_link``, the user faces +x). Until then the status is LOST.
- **phase**: the most probable gait phase of the chain (a terminal swing counts as its swing); after each
  update the double-support probability is shared between LDS and RDS by which foot leads
  (``leading_foot_scale``); the gait speeds the motion models use are learnt from the tracked legs.
- **reacquisition**: a leg missed for ``reacquire_after`` while the other is detected restarts (its particles
  only) at an unclaimed detection beside the other leg, on its own side: a swing can outrun every mode's gate.
- **loss**: a leg undetected for longer than ``max_coast_time``, a leg whose position std exceeds
  ``max_position_std``, the two tracks merging onto one leg or drifting apart, or both legs missed while a new
  pair is in view: both tracks restart (from the same scan if it holds a pair).
- **time**: a scan older than the previous one, or one after a gap above ``max_time_gap``, restarts the
  tracks; an unusable scan gives a LOST estimate and leaves the tracks as they were.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import Detections, LegDetector
from gaitstab_ros.legs.estimate import GaitEstimate, LegEstimate, TrackStatus
from gaitstab_ros.legs.imm import name_double_support, weigh_double_support_by_separation
from gaitstab_ros.legs.imm_pf import ImmPdaParticleFilter
from gaitstab_ros.legs.motion import GaitSpeedEstimator
from gaitstab_ros.types import GaitPhase, LaserScanData


_MAX_REACQUIRE_SPEED = 3.0  # [m/s] clip of the velocity a reacquired leg restarts with


def pick_leg_pair(positions: np.ndarray, home: np.ndarray, min_sep: float, max_sep: float
                  ) -> tuple[int, int] | None:
    """Indices (left, right) of the plausible pair of candidates nearest ``home``, or None.

    A pair is plausible when its members are ``min_sep``..``max_sep`` [m] apart; it is scored by the distance
    of its members from ``home`` (where the user's legs are expected); left has the larger y.
    """
    m = len(positions)
    if m < 2:
        return None
    i, j = np.triu_indices(m, 1)
    sep = np.hypot(*(positions[i] - positions[j]).T)
    ok = (sep >= min_sep) & (sep <= max_sep)
    if not ok.any():
        return None
    dist = np.hypot(*(positions - home).T)
    cost = np.where(ok, dist[i] + dist[j], np.inf)
    k = int(np.argmin(cost))
    a, b = int(i[k]), int(j[k])
    return (a, b) if positions[a, 1] >= positions[b, 1] else (b, a)


class LegTracker:
    """Scan in, :class:`GaitEstimate` out. Deterministic given the config and ``rng``."""

    def __init__(self, config: LegTrackerConfig, rng: np.random.Generator):
        self.config = config
        self.detector = LegDetector(config)
        self.filter = ImmPdaParticleFilter(config, rng)
        # chain states reported as a double support (for the separation term)
        self._ds_states = np.isin(self.filter.chain.phase,
                                  (GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.RIGHT_DOUBLE_SUPPORT))
        self.speeds = GaitSpeedEstimator(config.speed_tau, config.swing_speed_init, config.swing_speed_min,
                                         config.preswing_speed_share, config.loading_speed_share)
        self.resets: Counter[str] = Counter()  # why tracks restarted, for evaluation and diagnostics
        self.reacquired = 0  # legs restarted on a detection beside the other leg
        self.swaps_repaired = 0  # both legs restarted because one track had taken the other leg
        self.last_detections: Detections | None = None
        self._clear()

    def _clear(self) -> None:
        self.initialised = False
        self.last_stamp: float | None = None
        self.unseen = np.zeros(2)  # [s] since each leg was last detected
        self._dt = 0.0  # [s] the last scan interval
        if hasattr(self, "speeds"):
            self.speeds.reset()

    def reset(self, reason: str = "requested", forget_legs: bool = True) -> None:
        """Forget the tracks (the next scan with a leg pair starts new ones) and, with ``forget_legs``, the
        detector's history of leg widths (kept when a track is lost: it is still the same person)."""
        if self.initialised:
            self.resets[reason] += 1
        if forget_legs:
            self.detector.reset()
        self._clear()

    # -- one scan --------------------------------------------------------------------------------------------
    def step(self, scan: LaserScanData) -> GaitEstimate:
        """Detect and track in one scan; never raises on bad data (gives a LOST estimate)."""
        return self.step_detections(self.detector.detect(scan))

    def step_detections(self, det: Detections) -> GaitEstimate:
        """Track with one scan's detections (see the module docstring)."""
        self.last_detections = det
        stamp = det.stamp
        if not det.valid or not math.isfinite(stamp):
            return GaitEstimate.lost(stamp, self._lost_probabilities())
        if self.initialised:
            dt = stamp - self.last_stamp
            if dt < 0:
                self.reset("time went backwards")
            elif dt > self.config.max_time_gap:
                self.reset("time gap")
        if not self.initialised:
            return self._start(det)

        self._dt = dt
        f = self.filter
        f.ground_velocity = self.speeds.ground_velocity
        f.swing_speed = self.speeds.swing_speed
        f.predict(dt)
        beta = f.update(det.positions, self._detection_std(det))
        visible = (1.0 - beta[:, 0]) > self.config.visible_threshold
        pos = f.position_moments()[0]
        f.set_state_probabilities(name_double_support(f.state_mu, float(pos[0, 0] - pos[1, 0]),
                                                      self.config.leading_foot_scale))
        if visible.all():  # the separation is measured only with both legs detected (else: the prediction's own)
            f.set_state_probabilities(weigh_double_support_by_separation(
                f.state_mu, self._ds_states, float(pos[0, 0] - pos[1, 0]),
                self.config.double_support_min_separation, self.config.double_support_separation_width))
        self.speeds.update(pos, bool(visible.all()), f.mu, dt)
        self.unseen = np.where(visible, 0.0, self.unseen + dt)
        self.last_stamp = stamp
        if not visible.all() and len(det):
            visible = self._reacquire(det, beta, visible)
        reason = self._loss_reason()
        if not reason and (self.unseen >= max(self.config.reacquire_after, 1e-9)).all() and self._pair(det):
            reason = "both legs missed"  # neither track explains what is seen, and a new pair is there
        if reason:
            self.reset(reason, forget_legs=False)
            return self._start(det)
        return self._estimate(stamp, visible)

    # -- internals -------------------------------------------------------------------------------------------
    def _detection_std(self, det: Detections) -> np.ndarray:
        cfg = self.config
        return np.where(det.merged, cfg.merged_measurement_std, cfg.measurement_std)

    def _pair(self, det: Detections) -> tuple[int, int] | None:
        cfg = self.config
        home = np.array([(cfg.roi_x_min + cfg.roi_x_max) / 2, (cfg.roi_y_min + cfg.roi_y_max) / 2])
        return pick_leg_pair(det.positions, home, cfg.min_leg_separation, cfg.max_leg_separation)

    def _start(self, det: Detections) -> GaitEstimate:
        pair = self._pair(det)
        if pair is None:
            return GaitEstimate.lost(det.stamp, self._lost_probabilities())
        self.filter.initialise(det.positions[pair[0]], det.positions[pair[1]])
        self.initialised = True
        self.last_stamp = det.stamp
        self.unseen = np.zeros(2)
        return self._estimate(det.stamp, np.array([True, True]))

    def _reacquire(self, det: Detections, beta: np.ndarray, visible: np.ndarray) -> np.ndarray:
        """A leg missed for ``reacquire_after`` restarts at a detection beside the other, visible, leg.

        Candidates: unclaimed detections (neither leg's association probability for it above 0.1: one the lost
        leg half explains, it will catch up with by itself), within
        ``min_leg_separation``..``max_leg_separation`` of the other leg and not on its far side (the left one
        keeps y >= the right one's y - ``lateral_order_margin``). The one nearest the lost leg's prediction wins.
        With candidates only on the far side, the other track may be on the wrong leg (``_repair_swap``).
        """
        cfg = self.config
        mean, _ = self.filter.position_moments()
        visible = visible.copy()
        for leg in (0, 1):
            other = 1 - leg
            if visible[leg] or self.unseen[leg] < cfg.reacquire_after or not visible[other]:
                continue
            _, near, in_order = self._pair_candidates(det, beta, mean[other], leg)
            ok = near & in_order
            if not ok.any():
                if self._repair_swap(det, beta, leg):
                    visible[:] = True
                continue
            dist = np.where(ok, np.hypot(*(det.positions - mean[leg]).T), np.inf)
            m = int(np.argmin(dist))
            # the leg outran its track: its mean velocity since the track last had it (at least one scan)
            elapsed = max(self.unseen[leg], self._dt)
            v0 = np.clip((det.positions[m] - mean[leg]) / elapsed, -_MAX_REACQUIRE_SPEED, _MAX_REACQUIRE_SPEED)
            self.filter.reseed_leg(leg, det.positions[m], v0)
            self.speeds.forget_positions()
            self.unseen[leg] = 0.0
            self.reacquired += 1
            visible[leg] = True
        return visible

    def _pair_candidates(self, det: Detections, beta: np.ndarray, anchor: np.ndarray, leg: int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where ``leg``'s partner could be beside the other leg at ``anchor`` [m]: each detection's distance
        from it, whether it is unclaimed (neither leg's association probability above 0.1) within a leg
        pair's separation of it, and whether it keeps the lateral order (``leg`` 0, the left one, not more
        than ``lateral_order_margin`` to the right of ``anchor``; ``leg`` 1 mirrored)."""
        cfg = self.config
        side = 1.0 if leg == 0 else -1.0
        sep = np.hypot(*(det.positions - anchor).T)
        near = ((beta[:, 1:].sum(axis=0) <= 0.1) & (sep <= cfg.max_leg_separation)
                & (sep >= cfg.min_leg_separation))
        in_order = side * (det.positions[:, 1] - anchor[1]) >= -cfg.lateral_order_margin
        return sep, near, in_order

    def _repair_swap(self, det: Detections, beta: np.ndarray, leg: int) -> bool:
        """Undo a track that took the other leg's detection; True if both legs restarted.

        Called when the lost ``leg`` has no candidate on its own side: if an unclaimed detection lies on the
        far side of the other, visible, track, within a leg pair's separation of that track's detection, the
        visible track sits on the lost leg (it took its detection while its own leg was hidden, as in a
        cross-over step) and the unclaimed detection is its own leg. Both legs restart on that pair, in
        lateral order, the lost leg with the other track's velocity; the gait-phase probabilities are kept.
        (Before, the lost track coasted for ``max_coast_time`` while the other track followed the wrong leg.)
        """
        other = 1 - leg
        p_taken = det.positions[int(np.argmax(beta[other, 1:]))]  # the visible track's detection
        sep, near, in_order = self._pair_candidates(det, beta, p_taken, leg)
        far = near & ~in_order
        if not far.any():
            return False
        m = int(np.argmin(np.where(far, sep, np.inf)))
        vel = self.filter.moments()[0][other, 2:]
        self.filter.reseed_leg(leg, p_taken, vel)
        self.filter.reseed_leg(other, det.positions[m], np.asarray(self.speeds.ground_velocity, float))
        self.speeds.forget_positions()
        self.unseen[:] = 0.0
        self.swaps_repaired += 1
        return True

    def _loss_reason(self) -> str:
        cfg = self.config
        if (self.unseen > cfg.max_coast_time).any():
            return "leg not seen"
        mean, cov = self.filter.position_moments()
        if (np.sqrt(np.trace(cov, axis1=1, axis2=2) / 2.0) > cfg.max_position_std).any():
            return "leg uncertain"
        sep = float(np.hypot(*(mean[0] - mean[1])))
        if sep < cfg.min_leg_separation:
            return "tracks merged"
        if sep > 1.5 * cfg.max_leg_separation:
            return "tracks apart"
        return ""

    def _lost_probabilities(self) -> np.ndarray:
        return np.asarray(self.config.initial_mode_probabilities, float)

    def _estimate(self, stamp: float, visible: np.ndarray) -> GaitEstimate:
        mean, cov = self.filter.moments()
        legs = [LegEstimate(mean[k, :2].copy(), mean[k, 2:].copy(), cov[k, :2, :2].copy(), bool(visible[k]))
                for k in range(2)]
        mu = self.filter.phase_probabilities.copy()
        status = TrackStatus.TRACKING if bool(visible.all()) else TrackStatus.PARTIAL
        return GaitEstimate(stamp, legs[0], legs[1], GaitPhase(int(np.argmax(mu))), mu, status)
