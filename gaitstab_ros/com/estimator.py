"""The CoM tracker's per-stamp logic around the UKF: one estimate per ``gait_state`` stamp, an update per
accepted camera detection.

* ``estimate(t)`` for each gait_state stamp: the UKF predicted to ``t`` (the paper's CoM at the LRF rate).
* ``add_measurement(m)``: the first detection initialises the filter; later ones are predicted to their
  stamp and pass a Mahalanobis gate (chi-square, 2 dof) before the update. ``max_consecutive_rejections``
  gated detections in a row restart the filter at the newest one (the track was lost, not the camera).
  The first detection after the track went STALE restarts it too: after a long gap the velocities are
  meaningless and the gate would only get in the way.
* Late data: a detection older than the filter's newest event (the detector runs 20-30 ms behind the
  laser) is fused where it belongs: the filter is rolled back to its state just before it, updated, and
  every later event is re-run. History older than ``max_measurement_delay`` is dropped; a detection older
  than that is rejected as too late. A gait_state stamp older than the filter's newest event is answered
  from the history without changing the filter.
* Time going backwards by more than ``time_jump_tolerance`` (a bag restarted, a simulator reset) resets
  everything: the next detection starts a new track. A detection older than ``max_measurement_delay`` but
  within ``time_jump_tolerance`` of the newest data is just too late (so the tolerance must be larger).

``measured`` is true when a detection with a stamp after the previous estimate's and up to this one was
fused; ``time_since_measurement`` counts from the newest accepted detection at or before the stamp;
status is STALE when that exceeds ``prediction_horizon`` (or before the first detection).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.com.types import NS_PER_S, ComCounters, ComEstimate, ComMeasurement, ComStatus
from gaitstab_ros.com.ukf import GATE_CHI2_2DOF_999, ComUkf, UkfConfig


@dataclass(frozen=True)
class TrackerConfig:
    """``gate_chi2``: squared Mahalanobis distance above which a detection is rejected (chi-square 2 dof;
    13.8 = 0.999 quantile); ``max_consecutive_rejections``: gated detections in a row before a restart;
    ``prediction_horizon`` [s]; ``max_measurement_delay`` [s]; ``time_jump_tolerance`` [s]."""

    gate_chi2: float = GATE_CHI2_2DOF_999
    max_consecutive_rejections: int = 10
    prediction_horizon: float = 1.0
    max_measurement_delay: float = 0.5
    time_jump_tolerance: float = 1.0


@dataclass
class _Event:
    t: int                      # stamp [ns]
    z: np.ndarray | None        # accepted detection (x, y), None for a gait_state prediction / rejected one
    x: np.ndarray               # filter state after the event
    P: np.ndarray


class Outcome:
    ACCEPTED = "accepted"
    INITIALISED = "initialised"
    REINITIALISED = "reinitialised"
    GATED = "gated"
    TOO_LATE = "too_late"
    FAILED = "failed"           # numerical failure: the filter was restarted at the detection


NAN4 = np.full(4, np.nan)


class ComTracker:
    """UKF plus time logic; see the module docstring."""

    def __init__(self, ukf: UkfConfig = UkfConfig(), cfg: TrackerConfig = TrackerConfig(),
                 counters: ComCounters | None = None):
        if cfg.time_jump_tolerance <= cfg.max_measurement_delay:
            raise ValueError("time_jump_tolerance must be larger than max_measurement_delay")
        self.ukf_cfg = ukf
        self.cfg = cfg
        self.counters = counters if counters is not None else ComCounters()
        self._max_delay_ns = int(cfg.max_measurement_delay * NS_PER_S)
        self._jump_ns = int(cfg.time_jump_tolerance * NS_PER_S)
        self._stale_ns = int(cfg.prediction_horizon * NS_PER_S)
        self._reset_state()

    # -- state ----------------------------------------------------------------------------------------
    def _reset_state(self) -> None:
        self.filter = ComUkf(self.ukf_cfg)
        self._events: list[_Event] = []      # time-ordered; the last one is the filter's current state
        self._accepted: list[int] = []       # stamps of accepted detections (recent ones)
        self._newest_seen: int | None = None
        self._last_estimate_t: int | None = None
        self._consecutive_rejections = 0

    def reset(self) -> None:
        """Forget the track (counted as a reset)."""
        self._reset_state()
        self.counters.resets += 1

    @property
    def initialised(self) -> bool:
        return bool(self._events)

    @property
    def time_ns(self) -> int | None:
        """Stamp of the filter's newest event."""
        return self._events[-1].t if self._events else None

    def _check_time(self, t: int) -> None:
        if self._newest_seen is not None and t < self._newest_seen - self._jump_ns:
            self.reset()
        self._newest_seen = t if self._newest_seen is None else max(self._newest_seen, t)

    def _prune(self) -> None:
        """Drop history older than ``max_measurement_delay`` before the newest event, keeping the newest
        event at or before that cutoff as the anchor for roll-backs."""
        events = self._events
        if len(events) > 1:
            cutoff = events[-1].t - self._max_delay_ns
            if events[1].t <= cutoff:  # else nothing to drop (most calls): skip the search
                del events[:bisect.bisect_right([e.t for e in events], cutoff) - 1]
        if len(self._accepted) > 64:
            del self._accepted[:-64]

    def _start(self, t: int, z: np.ndarray) -> None:
        self.filter = ComUkf(self.ukf_cfg)
        self.filter.initialise(z)
        x, P = self.filter.state()
        self._events = [_Event(t, z.copy(), x, P)]
        self._consecutive_rejections = 0
        self._mark_accepted(t)

    def _mark_accepted(self, t: int) -> None:
        bisect.insort(self._accepted, t)
        self.counters.accepted += 1

    def _last_accepted_at_or_before(self, t: int) -> int | None:
        k = bisect.bisect_right(self._accepted, t)
        return self._accepted[k - 1] if k else None

    # -- measurements ---------------------------------------------------------------------------------
    def add_measurement(self, m: ComMeasurement) -> str:
        """Fuse (or reject) one CoM detection; returns an :class:`Outcome` value."""
        t = int(m.stamp_ns)
        z = np.asarray(m.xy, dtype=float)
        if not np.isfinite(z).all():
            self.counters.rejected_bad_input += 1
            return Outcome.FAILED
        if self._events and t < self._events[-1].t - self._jump_ns:  # time went backwards (bag restarted)
            self.reset()
        if not self._events:
            self._start(t, z)
            return Outcome.INITIALISED
        last_acc = self._last_accepted_at_or_before(t)
        if last_acc is None or t - last_acc > self._stale_ns:
            if t >= self._events[-1].t:  # the track is stale at this detection: start again from it
                self._start(t, z)
                self.counters.reinitialisations += 1
                return Outcome.REINITIALISED
        if t >= self._events[-1].t:
            return self._fuse_in_order(t, z)
        return self._fuse_late(t, z)

    def _gate(self, z: np.ndarray) -> bool:
        return self.filter.mahalanobis2(z) <= self.cfg.gate_chi2

    def _rejected(self, t: int, z: np.ndarray) -> str:
        self.counters.rejected_gate += 1
        self._consecutive_rejections += 1
        if self._consecutive_rejections >= self.cfg.max_consecutive_rejections:
            self._start(t, z)  # (from a late detection too: the track is lost, nothing newer is kept)
            self.counters.reinitialisations += 1
            return Outcome.REINITIALISED
        return Outcome.GATED

    def _fuse_in_order(self, t: int, z: np.ndarray) -> str:
        try:
            self.filter.predict((t - self._events[-1].t) / NS_PER_S)
            if not self._gate(z):
                x, P = self.filter.state()
                self._events.append(_Event(t, None, x, P))
                self._prune()
                return self._rejected(t, z)
            self.filter.update(z)
        except np.linalg.LinAlgError:
            self._start(t, z)
            self.counters.reinitialisations += 1
            return Outcome.FAILED
        x, P = self.filter.state()
        self._events.append(_Event(t, z.copy(), x, P))
        self._consecutive_rejections = 0
        self._mark_accepted(t)
        self._prune()
        return Outcome.ACCEPTED

    def _fuse_late(self, t: int, z: np.ndarray) -> str:
        times = [e.t for e in self._events]
        k = bisect.bisect_right(times, t) - 1
        if k < 0 or self._events[-1].t - t > self._max_delay_ns:
            self.counters.rejected_too_late += 1
            return Outcome.TOO_LATE
        head = self.filter.state()
        base = self._events[k]
        try:
            self.filter.restore(base.x, base.P)
            self.filter.predict((t - base.t) / NS_PER_S)
            if not self._gate(z):
                self.filter.restore(*head)
                return self._rejected(t, z)
            self.filter.update(z)
            x, P = self.filter.state()
            new = _Event(t, z.copy(), x, P)
            later = self._events[k + 1:]
            prev_t = t
            for e in later:  # re-run everything after the late detection
                self.filter.predict((e.t - prev_t) / NS_PER_S)
                if e.z is not None:
                    self.filter.update(e.z)
                e.x, e.P = self.filter.state()
                prev_t = e.t
        except np.linalg.LinAlgError:
            self.filter.restore(*head)
            self.counters.rejected_bad_input += 1
            return Outcome.FAILED
        self._events.insert(k + 1, new)
        self._consecutive_rejections = 0
        self._mark_accepted(t)
        self._prune()
        return Outcome.ACCEPTED

    # -- estimates ------------------------------------------------------------------------------------
    def estimate(self, stamp_ns: int) -> ComEstimate:
        """The CoM at ``stamp_ns`` (a gait_state stamp); advances the filter when the stamp is its newest."""
        t = int(stamp_ns)
        self._check_time(t)
        self.counters.estimates += 1
        prev = self._last_estimate_t
        self._last_estimate_t = t if prev is None else max(prev, t)
        if not self._events or t < self._events[0].t:
            return ComEstimate(t, *NAN4, np.full((4, 4), np.nan), False, float("inf"), ComStatus.STALE)
        try:
            if t >= self._events[-1].t:
                self.filter.predict((t - self._events[-1].t) / NS_PER_S)
                x, P = self.filter.state()
                if t > self._events[-1].t:
                    self._events.append(_Event(t, None, x, P))
                    self._prune()
            else:  # a stamp older than newer camera data: from the history, leaving the filter alone
                k = bisect.bisect_right([e.t for e in self._events], t) - 1
                e = self._events[k]
                scratch = ComUkf(self.ukf_cfg)
                scratch.restore(e.x, e.P)
                scratch.predict((t - e.t) / NS_PER_S)
                x, P = scratch.state()
        except np.linalg.LinAlgError:  # cannot happen with a positive definite P; never crash on it
            self._reset_state()
            self.counters.resets += 1
            return ComEstimate(t, *NAN4, np.full((4, 4), np.nan), False, float("inf"), ComStatus.STALE)
        xm, Pm = self.filter.model.marginal(x, P)
        last = self._last_accepted_at_or_before(t)
        since = float("inf") if last is None else (t - last) / NS_PER_S
        measured = last is not None and (prev is None or last > prev) and last <= t
        status = ComStatus.OK if last is not None and (t - last) <= self._stale_ns else ComStatus.STALE
        return ComEstimate(t, float(xm[0]), float(xm[1]), float(xm[2]), float(xm[3]), Pm, bool(measured),
                           since, status)
