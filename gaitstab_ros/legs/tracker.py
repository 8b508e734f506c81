"""The leg tracker: detection + IMM-PF/PDA filters + track management, one call per scan.

:meth:`LegTracker.step` takes a :class:`LaserScanData` and returns a :class:`GaitEstimate` stamped with the
scan's stamp. Track management:

- **user lock**: tracks start only on legs within ``user_start_radius`` of the point where the user's legs
  are expected (``user_x``, ``user_y`` in ``base_link``: behind the rollator, between the handles), on the
  plausible pair (``min_leg_separation``..``max_leg_separation`` apart) nearest it; left is the one with
  larger y (the user faces +x). A track whose legs' midpoint moves more than ``user_max_offset`` from that
  point has followed someone else and is dropped. Passers-by and furniture outside the start region never
  start a track, and a new pair in view restarts a lost-looking track only if it is in the start region.
- **one leg**: with ``one_leg_start``, a single candidate in the start region (no pair seen) starts a track,
  status PARTIAL: the hidden leg is placed beside it, on the other side of the user's centre line, with a
  wide spread, and taken over by the first unclaimed detection beside the visible leg (reacquisition).
  While one leg is seen and the other not, the hidden leg is predicted by the phase model and kept within
  ``max_leg_separation`` of the visible one; the track is lost only when it stays hidden longer than
  ``max_one_leg_time``, or both legs are unseen longer than ``max_coast_time``.
- **phase**: the most probable gait phase of the chain (a terminal swing counts as its swing); after each
  update the double-support probability is shared between LDS and RDS by which foot leads
  (``leading_foot_scale``); the gait speeds the motion models use are learnt from the tracked legs.
- **reacquisition**: a leg missed for ``reacquire_after`` while the other is detected restarts (its particles
  only) at an unclaimed detection beside the other leg, on its own side: a swing can outrun every mode's gate.
- **loss**: the timeouts above, a coasting leg (the other unseen too) whose position std exceeds
  ``max_position_std``, the two tracks merging onto one leg or drifting apart, the user lock, or both legs
  missed while a new pair is in view: both tracks restart (from the same scan if it holds a start).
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
from gaitstab_ros.legs.static_map import StaticMap
from gaitstab_ros.types import GaitPhase, LaserScanData


_MAX_REACQUIRE_SPEED = 3.0  # [m/s] clip of the velocity a reacquired leg restarts with
_HIDDEN_LEG_OFFSET = 0.2  # [m] a hidden leg at a one-leg start: this far beside the visible one (a step width)
_REST_RADIUS = 0.15  # [m] a track whose centre stays within this is at rest (for the furniture check)
_HIDDEN_LEG_STD = 0.15  # [m] and this spread: its first detection is taken over by reacquisition anyway


def pick_leg_pair(positions: np.ndarray, home: np.ndarray, min_sep: float, max_sep: float,
                  max_lateral: float = math.inf) -> tuple[int, int] | None:
    """Indices (left, right) of the plausible pair of candidates nearest ``home``, or None.

    A pair is plausible when its members are ``min_sep``..``max_sep`` [m] apart and at most ``max_lateral``
    [m] apart in y; it is scored by the distance of its members from ``home`` (where the user's legs are
    expected); left has the larger y.
    """
    m = len(positions)
    if m < 2:
        return None
    i, j = np.triu_indices(m, 1)
    sep = np.hypot(*(positions[i] - positions[j]).T)
    ok = (sep >= min_sep) & (sep <= max_sep) & (np.abs(positions[i, 1] - positions[j, 1]) <= max_lateral)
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
        self.track_starts = 0  # tracks started (each start is a new track identity)
        self.one_leg_starts = 0  # of which from a single leg
        self.last_detections: Detections | None = None
        self.static = StaticMap(config.static_after)  # where furniture stands (tracks do not start there)
        self._scan_stamp = -math.inf  # [s] the last usable scan's stamp
        # [s] stamp since which the user has shown one leg at most (None: a pair seen, or nobody there);
        # kept across restarts, so one-leg starts cannot extend a hold past max_one_leg_time
        self._one_leg_since: float | None = None
        self._clear()

    def _clear(self) -> None:
        self.initialised = False
        self.last_stamp: float | None = None
        self.unseen = np.zeros(2)  # [s] since each leg was last detected
        self._held = np.zeros(2, bool)  # hidden legs placed by a one-leg start, until first reacquired
        self._rest: tuple[float, np.ndarray] | None = None  # (since [s], where) the track's centre is at rest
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
        if stamp < self._scan_stamp:  # another recording, or the clock jumped: the furniture map is void
            self.static.reset()
        self._scan_stamp = stamp
        self.static.update(det.positions, stamp)
        if self.initialised:
            dt = stamp - self.last_stamp
            if dt < 0:
                self.reset("time went backwards")
                self._one_leg_since = None
            elif dt > self.config.max_time_gap:
                self.reset("time gap")
                self._one_leg_since = None
        if not self.initialised:
            return self._start(det)

        self._dt = dt
        f = self.filter
        f.ground_velocity = self.speeds.ground_velocity
        f.swing_speed = self.speeds.swing_speed
        f.predict(dt)
        # a leg hidden beyond max_coast_time (held on the other) takes no detection: only reacquisition, beside
        # the seen leg on its own side, brings it back, so its wide prediction cannot capture the seen leg
        beta = f.update(det.positions, self._detection_std(det),
                        blind=self._held | (self.unseen > self.config.max_coast_time))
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
        self._held &= ~visible
        if visible.all():
            self._one_leg_since = None
        elif self._one_leg_since is None:
            self._one_leg_since = stamp - float(self.unseen.max())
        self.last_stamp = stamp
        if not visible.any() and len(det):
            visible = self._catch_up(det, beta, visible)
        if not visible.all() and len(det):
            visible = self._reacquire(det, beta, visible)
            self._held &= ~visible
        if visible.sum() == 1:  # the hidden leg stays within a stride of the seen one
            seen = int(np.flatnonzero(visible)[0])
            f.tether(1 - seen, f.position_moments()[0][seen], self.config.max_leg_separation)
        reason = self._loss_reason(visible)
        if not reason and (self.unseen >= max(self.config.reacquire_after, 1e-9)).all() and self._pair_near_track(det):
            reason = "both legs missed"  # neither track explains what is seen, and a new pair is there
        if reason:
            self.reset(reason, forget_legs=False)
            return self._start(det)
        return self._estimate(stamp, visible)

    # -- internals -------------------------------------------------------------------------------------------
    def _detection_std(self, det: Detections) -> np.ndarray:
        cfg = self.config
        return np.where(det.merged, cfg.merged_measurement_std, cfg.measurement_std)

    @property
    def home(self) -> np.ndarray:
        """Where the user's legs are expected, (2,) [m] in base_link."""
        return np.array([self.config.user_x, self.config.user_y])

    def _in_start_region(self, det: Detections) -> np.ndarray:
        """(M,) bool: candidates a track may start on — near the user's place and not on furniture."""
        near = np.hypot(*(det.positions - self.home).T) <= self.config.user_start_radius
        return near & ~self.static.is_static(det.positions, det.stamp)

    def _pair(self, det: Detections) -> tuple[int, int] | None:
        """The pair to start a track on: plausible, both legs in the start region, nearest the user's place."""
        cfg = self.config
        idx = np.flatnonzero(self._in_start_region(det))
        pair = pick_leg_pair(det.positions[idx], self.home, cfg.min_leg_separation, cfg.max_leg_separation,
                             cfg.max_lateral_separation)
        return None if pair is None else (int(idx[pair[0]]), int(idx[pair[1]]))

    def _pair_near_track(self, det: Detections) -> bool:
        """A start pair within a stride (``max_leg_separation``) of the track's legs' midpoint: the user's
        legs outran both tracks. A pair elsewhere — another person — restarts nothing: the track coasts."""
        pair = self._pair(det)
        if pair is None:
            return False
        centre = self.filter.position_moments()[0].mean(axis=0)
        mid = det.positions[list(pair)].mean(axis=0)
        return float(np.hypot(*(mid - centre))) <= self.config.max_leg_separation

    def _start(self, det: Detections) -> GaitEstimate:
        cfg = self.config
        pair = self._pair(det)
        unseen = np.zeros(2)
        if pair is not None:
            self.filter.initialise(det.positions[pair[0]], det.positions[pair[1]])
            visible = np.array([True, True])
            self._one_leg_since = None
        else:
            inside = self._in_start_region(det)
            if not inside.any():
                self._one_leg_since = None  # nobody at the user's place
            since = det.stamp if self._one_leg_since is None else self._one_leg_since
            if not (cfg.one_leg_start and inside.any()) or det.stamp - since > cfg.max_one_leg_time:
                return GaitEstimate.lost(det.stamp, self._lost_probabilities())
            self._one_leg_since = since
            dist = np.where(inside, np.hypot(*(det.positions - self.home).T), np.inf)
            seen_pos = det.positions[int(np.argmin(dist))]
            # the seen leg's side of the user's centre line names it; the hidden one goes to the other side
            seen = 0 if seen_pos[1] >= cfg.user_y else 1
            hidden_pos = seen_pos + np.array([0.0, -_HIDDEN_LEG_OFFSET if seen == 0 else _HIDDEN_LEG_OFFSET])
            legs = (seen_pos, hidden_pos) if seen == 0 else (hidden_pos, seen_pos)
            self.filter.initialise(*legs)
            self.filter.reseed_leg(1 - seen, hidden_pos, np.zeros(2), _HIDDEN_LEG_STD)
            visible = np.arange(2) == seen
            unseen[1 - seen] = det.stamp - since  # the hold is timed from when the pair was last seen
            self.one_leg_starts += 1
        self.initialised = True
        self.track_starts += 1
        self.last_stamp = det.stamp
        self.unseen = unseen
        self._held = ~visible
        return self._estimate(det.stamp, visible)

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
            self._reseed_at(leg, det.positions[int(np.argmin(dist))], mean[leg])
            visible[leg] = True
        return visible

    def _reseed_at(self, leg: int, position: np.ndarray, predicted: np.ndarray) -> None:
        """Restart ``leg`` at a detection ``position`` [m]: the leg outran its track (prediction ``predicted``),
        so it starts with its mean velocity since the track last had it (over at least one scan)."""
        elapsed = max(self.unseen[leg], self._dt)
        v0 = np.clip((position - predicted) / elapsed, -_MAX_REACQUIRE_SPEED, _MAX_REACQUIRE_SPEED)
        self.filter.reseed_leg(leg, position, v0)
        self.speeds.forget_positions()
        self.unseen[leg] = 0.0
        self.reacquired += 1

    def _catch_up(self, det: Detections, beta: np.ndarray, visible: np.ndarray) -> np.ndarray:
        """On one leg (the other held hidden), the seen leg's track lost its leg — a swing outran it: it
        restarts at the nearest unclaimed detection within a stride (``max_leg_separation``) of its
        prediction, so the hold goes on with the same track. Returns the updated ``visible``."""
        cfg = self.config
        held = self._held | (self.unseen > cfg.max_coast_time)
        if held.sum() != 1:
            return visible
        leg = int(np.flatnonzero(~held)[0])
        mean, _ = self.filter.position_moments()
        dist = np.hypot(*(det.positions - mean[leg]).T)
        ok = (beta[:, 1:].sum(axis=0) <= 0.1) & (dist <= cfg.max_leg_separation)
        if not ok.any():
            return visible
        self._reseed_at(leg, det.positions[int(np.argmin(np.where(ok, dist, np.inf)))], mean[leg])
        visible = visible.copy()
        visible[leg] = True
        return visible

    def _pair_candidates(self, det: Detections, beta: np.ndarray, anchor: np.ndarray, leg: int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where ``leg``'s partner could be beside the other leg at ``anchor`` [m]: each detection's distance
        from it, whether it is unclaimed (neither leg's association probability above 0.1) within a leg
        pair's separation of it (and ``max_lateral_separation`` across), and whether it keeps the lateral
        order (``leg`` 0, the left one, not more than ``lateral_order_margin`` to the right of ``anchor``;
        ``leg`` 1 mirrored)."""
        cfg = self.config
        side = 1.0 if leg == 0 else -1.0
        sep = np.hypot(*(det.positions - anchor).T)
        near = ((beta[:, 1:].sum(axis=0) <= 0.1) & (sep <= cfg.max_leg_separation)
                & (sep >= cfg.min_leg_separation)
                & (np.abs(det.positions[:, 1] - anchor[1]) <= cfg.max_lateral_separation))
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

    def _loss_reason(self, visible: np.ndarray) -> str:
        cfg = self.config
        if (self.unseen > cfg.max_coast_time).all():
            return "legs not seen"
        if (self.unseen > cfg.max_one_leg_time).any():
            return "leg not seen"
        mean, cov = self.filter.position_moments()
        held = ~visible & visible[::-1]  # hidden while the other is seen: tethered, its spread is bounded
        if (~held & (np.sqrt(np.trace(cov, axis1=1, axis2=2) / 2.0) > cfg.max_position_std)).any():
            return "leg uncertain"
        sep = float(np.hypot(*(mean[0] - mean[1])))
        if sep < cfg.min_leg_separation and not held.any():
            return "tracks merged"
        if sep > 1.5 * cfg.max_leg_separation:
            return "tracks apart"
        if visible.all() and abs(float(mean[0, 1] - mean[1, 1])) > cfg.max_lateral_separation:
            return "legs too wide apart"  # one track is on someone else's leg beside the user
        centre = mean[visible].mean(axis=0) if visible.any() else mean.mean(axis=0)
        if float(np.hypot(*(centre - self.home))) > cfg.user_max_offset:
            return "left the user's place"
        if self.static.enabled and visible.any():
            # at rest on things that stood there static_after before the track came to rest: furniture
            if self._rest is None or float(np.hypot(*(centre - self._rest[1]))) > _REST_RADIUS:
                self._rest = (self._scan_stamp, centre)
            elif np.all(self.static.held_since(mean[visible], self._scan_stamp)
                        <= self._rest[0] - cfg.static_after):
                return "on furniture"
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
