"""The fall-risk monitor behind the stability node: pairs inputs, keeps the window, decides the state.

It is pure logic over stamps in integer nanoseconds (the node passes message stamps and its own clock;
integers, so an output's stamp equals its input's exactly), so tests can drive it frame by frame. Rules, in
order of precedence (never SAFE on stale, missing or untimely input):

1. A frame is one ``gait_state`` and the ``com_state`` with the same stamp. A gait frame whose CoM has
   not arrived within ``pair_timeout`` (of data time, i.e. when a newer gait frame comes) is decided
   UNKNOWN | COM_STALE and clears the window (the CoM estimator is not answering).
2. A stamp ahead of the node clock by more than ``max_clock_skew`` is UNKNOWN | CLOCK_AHEAD and clears the
   window: ages are checked both ways, so a sender with a wrong clock is never "fresh". Such stamps do not
   count as input for the heartbeat.
3. A new ``session_id`` on gait_state or com_state (the leg tracker or CoM estimator restarted) clears the
   window: a window must not reach back across a restart.
4. Gait status LOST, gait older than ``max_input_age`` on the node clock, or legs not seen by the laser
   (neither ``visible``) for longer than ``max_input_age`` (the tracker coasting through a blind sensor):
   UNKNOWN | LEGS_STALE, window cleared. A CoM not yet initialised (NaN): UNKNOWN | COM_STALE, cleared.
5. A CoM *beyond the prediction horizon* (status STALE, or ``time_since_measurement`` > ``max_com_age``)
   keeps the window — the network sees the CoM's age as a feature and was trained through camera gaps — but
   is decided UNKNOWN | COM_STALE; with ``alarm_beyond_horizon`` an alarm from the window is still
   published as FALL_RISK (never SAFE). A CoM gap within the horizon is an ordinary frame.
6. Until ``warmup_frames`` frames are in the window: UNKNOWN | WARMING_UP (the probability is published).
7. Inference failure: UNKNOWN | MODEL_ERROR, window cleared.
8. Otherwise the hysteresis: FALL_RISK once p ≥ ``on_threshold`` for ``min_on_frames`` consecutive frames, or
   once the evidence (a CUSUM of the log-odds over ``evidence_level``) reaches ``evidence_threshold`` (> 0);
   back to SAFE only after ``min_off_frames`` consecutive frames with p < ``off_threshold``.
9. Time going backwards (a stamp older than the last frame by more than ``pair_timeout``) resets all.

The age rule (4) is checked twice: when the frame is decided (``now`` is the node clock the callback passed in,
before the inference) and again by :meth:`FallRiskMonitor.at_publish` with the node clock at the moment of
publishing: a SAFE whose frame has grown older than ``max_input_age`` meanwhile (slow inference, a backlog of
frames decided in one callback, a node that lost the CPU) is published UNKNOWN | LEGS_STALE instead. The window is
kept (its frames are in order; only the vouching is late); a FALL_RISK stays FALL_RISK (never less safe).

``heartbeat(now)`` gives an UNKNOWN decision whenever nothing was decided for ``heartbeat_period`` on the
node clock (the node calls it several times per period), so a controller hears within its deadline that
the inputs stopped or are late, not only silence. It clears the window once the inputs are older than
``max_input_age``.

The rules' parameters are a :class:`~gaitstab_ros.stability.config.MonitorConfig` (generated from the node's
parameter specs, validated and cross-checked when it is made: ``off_threshold <= on_threshold`` and the like are
checked there, not here). :meth:`FallRiskMonitor.reconfigure` takes a new threshold and hysteresis while it runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

# the rules' parameters (validated, cross-checked) and those of them that may change while the node runs
from gaitstab_ros.stability.config import RUNTIME_PARAMS, MonitorConfig
from gaitstab_ros.stability.features import feature_vector

SAFE, FALL_RISK, UNKNOWN = 0, 1, 2
REASON_WARMING_UP, REASON_LEGS_STALE, REASON_COM_STALE, REASON_MODEL_ERROR = 1, 2, 4, 8
REASON_CLOCK_AHEAD = 16
GAIT_LOST = 2  # GaitState.LOST
COM_STALE_STATUS = 1  # CenterOfMass.STALE


@dataclass(frozen=True)
class GaitSample:
    stamp: int  # [ns]
    left_xy: tuple[float, float]  # base_link [m]
    right_xy: tuple[float, float]
    phase: int  # GaitPhase
    status: int  # GaitState TRACKING / PARTIAL / LOST
    observed: bool = True  # at least one leg was detected in this scan (LegState.visible)
    session: int = 0  # GaitState.session_id: changes when the leg tracker restarts


@dataclass(frozen=True)
class ComSample:
    stamp: int  # [ns], the gait_state stamp it was predicted for
    xy: tuple[float, float]  # base_link [m]
    status: int  # CenterOfMass OK / STALE
    age: float = 0.0  # [s] CenterOfMass.time_since_measurement (inf before the first detection)
    session: int = 0  # CenterOfMass.session_id: changes when the CoM estimator restarts


@dataclass(frozen=True)
class Decision:
    stamp: int  # [ns] newest input used
    probability: float  # P(Fall Risk), NaN when not computed
    state: int
    reasons: int
    frames_in_window: int


def logit(p: float) -> float:
    """log(p / (1 - p)) of a probability, clipped to [1e-6, 1 - 1e-6]."""
    p = min(max(p, 1e-6), 1.0 - 1e-6)
    return math.log(p / (1.0 - p))


class Hysteresis:
    """The alarm's on/off rule: on after ``min_on_frames`` frames in a row at p ≥ on_threshold (a debounce:
    one-frame spikes on real healthy walking turned an alarm on that the off-rule then held); off after
    ``min_off_frames`` frames below ``off_threshold`` in a row. With ``evidence_threshold`` > 0 also on once the
    evidence reaches it: a CUSUM of the log-odds over ``evidence_level``, E = max(0, E + logit(p) -
    logit(evidence_level)), gathered while the alarm is off and cleared when it turns on (an on-rule only: the
    off-rule is the same, so a long Fall Risk stretch does not hold the alarm longer). A freeze or a stumbling bout gives a Fall Risk
    episode at each of several steps with moderate probabilities: they add up where no single frame reaches
    on_threshold, while one moderate peak does not (issue 14; docs/results.md, "Issue 14, 18 Dec (last)"). Shared by the node's
    monitor and the offline event metrics."""

    def __init__(self, on_threshold: float, off_threshold: float, min_off_frames: int, min_on_frames: int = 1,
                 evidence_level: float = 0.5, evidence_threshold: float = 0.0):
        self._set(on_threshold, off_threshold, min_off_frames, min_on_frames, evidence_level, evidence_threshold)
        self.reset()

    @classmethod
    def from_config(cls, cfg: MonitorConfig) -> "Hysteresis":
        return cls(cfg.on_threshold, cfg.off_threshold, cfg.min_off_frames, cfg.min_on_frames, cfg.evidence_level,
                   cfg.evidence_threshold)

    def configure(self, cfg: MonitorConfig) -> None:
        """The rule's parameters of ``cfg`` from the next step on; the state (on or off, counts, evidence) kept."""
        self._set(cfg.on_threshold, cfg.off_threshold, cfg.min_off_frames, cfg.min_on_frames, cfg.evidence_level,
                  cfg.evidence_threshold)

    def _set(self, on, off, min_off, min_on, evidence_level, evidence_threshold) -> None:
        self.on, self.off, self.min_off, self.min_on = on, off, min_off, min_on
        self.evidence_level, self.evidence_threshold = evidence_level, evidence_threshold
        self._ref = logit(evidence_level)

    def reset(self) -> None:
        self.alarm = False
        self._below = 0
        self._above = 0
        self.evidence = 0.0

    def step(self, p: float) -> bool:
        self._above = self._above + 1 if p >= self.on else 0
        evidence_on = False
        if not self.alarm and self.evidence_threshold > 0.0:  # an on-rule only: it gathers while the alarm is off
            self.evidence = max(0.0, self.evidence + logit(p) - self._ref)
            evidence_on = self.evidence >= self.evidence_threshold
        if self._above >= self.min_on or evidence_on:
            self.alarm, self._below, self.evidence = True, 0, 0.0
        elif self.alarm and p >= self.on:
            self._below = 0
        elif self.alarm:
            self._below = self._below + 1 if p < self.off else 0
            if self._below >= self.min_off:
                self.alarm, self._below = False, 0
        return self.alarm


class Predictor(Protocol):
    frames: int

    def reset(self) -> None: ...

    def step(self, raw_features: np.ndarray) -> float: ...


_NEVER = -(2**62)  # [ns] "no input yet"


class FallRiskMonitor:
    """Feed it ``on_gait``/``on_com`` with the node clock ``now`` [ns]; each returns the decisions made."""

    def __init__(self, predictor: Predictor, cfg: MonitorConfig = MonitorConfig()):
        # a MonitorConfig is validated (ranges, off_threshold <= on_threshold, ...) when it is made
        assert isinstance(cfg, MonitorConfig), f"FallRiskMonitor needs a MonitorConfig, got {type(cfg).__name__}"
        self.predictor = predictor
        self.cfg = cfg
        self._max_age = int(round(cfg.max_input_age * 1e9))
        self._pair = int(round(cfg.pair_timeout * 1e9))
        self._skew = int(round(cfg.max_clock_skew * 1e9))
        self._hb = int(round(cfg.heartbeat_period * 1e9))
        self._gait_session: int | None = None
        self._com_session: int | None = None
        self._pending: dict[int, GaitSample] = {}
        self._coms: dict[int, ComSample] = {}
        self._last_stamp = _NEVER
        self._last_decided_clock = None
        self._watch_start = None
        self._hyst = Hysteresis.from_config(cfg)
        self.counters = {"frames": 0, "unpaired": 0, "resets": 0, "model_errors": 0, "restarts_seen": 0,
                         "clock_ahead": 0, "heartbeats": 0, "stale_at_publish": 0}
        self.last_gait_stamp = _NEVER
        self.last_com_stamp = _NEVER
        self._last_observed = _NEVER

    # -- inputs -----------------------------------------------------------------------------------------
    def on_gait(self, g: GaitSample, now: int) -> list[Decision]:
        if self._watch_start is None:
            self._watch_start = now
        out = self._check_time(g.stamp)
        if g.stamp - now <= self._skew:  # a stamp from the future is no sign of life
            self.last_gait_stamp = max(self.last_gait_stamp, g.stamp)
        if self._gait_session is not None and g.session != self._gait_session:
            self._restart()
        self._gait_session = g.session
        if g.observed:
            self._last_observed = max(self._last_observed, g.stamp)
        self._pending[g.stamp] = g
        if g.stamp in self._coms:
            out.append(self._decide(g, self._coms.pop(g.stamp), now))
        out += self._expire(g.stamp, now)
        return out

    def on_com(self, c: ComSample, now: int) -> list[Decision]:
        if self._watch_start is None:
            self._watch_start = now
        if c.stamp - now <= self._skew:
            self.last_com_stamp = max(self.last_com_stamp, c.stamp)
        if self._com_session is not None and c.session != self._com_session:
            self._restart()
        self._com_session = c.session
        g = self._pending.get(c.stamp)
        if g is None:
            if c.stamp > self._last_stamp:  # CoM came first: keep it for its gait frame
                self._coms[c.stamp] = c
                for s in [s for s in self._coms if s < c.stamp - 10 * self._pair]:
                    del self._coms[s]
            return []
        return [self._decide(g, c, now)]

    def heartbeat(self, now: int) -> Decision | None:
        """UNKNOWN when nothing was decided for ``heartbeat_period`` on the node clock; call it often
        (the node: four times per period), so the silence a controller sees stays near the period."""
        if self._watch_start is None or now < self._watch_start:  # first call, or the clock jumped back
            self._watch_start = now
            self._last_decided_clock = None
        if self._last_decided_clock is not None and self._last_decided_clock > now:
            self._last_decided_clock = now
        last = self._watch_start if self._last_decided_clock is None else self._last_decided_clock
        if now - last < self._hb:
            return None
        gait_age = now - max(self.last_gait_stamp, self._watch_start)
        com_age = now - max(self.last_com_stamp, self._watch_start)
        reasons = 0
        if gait_age >= self._hb:
            reasons |= REASON_LEGS_STALE
        if com_age >= self._hb or not reasons:  # gait frames came but none could be paired with a CoM
            reasons |= REASON_COM_STALE
        if gait_age > self._max_age or com_age > self._max_age:
            self._clear()  # the inputs stopped: the window must not bridge the gap
        self._last_decided_clock = now
        self.counters["heartbeats"] += 1
        stamp = max(self.last_gait_stamp, self.last_com_stamp)
        return Decision(stamp if stamp != _NEVER else now, math.nan, UNKNOWN, reasons, self.predictor.frames)

    def at_publish(self, d: Decision, now: int) -> Decision:
        """``d`` as it may be published at node time ``now`` [ns] (call it just before publishing): a SAFE whose
        stamp is older than ``max_input_age`` by now becomes UNKNOWN | LEGS_STALE; anything else is unchanged."""
        if d.state != SAFE or now - d.stamp <= self._max_age:
            return d
        self.counters["stale_at_publish"] += 1
        return Decision(d.stamp, d.probability, UNKNOWN, REASON_LEGS_STALE, d.frames_in_window)

    def reconfigure(self, cfg: MonitorConfig) -> None:
        """Take the alarm's threshold and hysteresis of ``cfg`` (on_threshold, off_threshold, min_off_frames,
        min_on_frames, evidence_level, evidence_threshold: ``RUNTIME_PARAMS``, the node's parameters that may change
        at run time) from the next frame on, all at once. The alarm's state (on or off, the frames counted towards
        a change, the evidence) is kept; the window is not touched.
        ``cfg`` differing in any other rule is a ValueError (those are fixed at start)."""
        assert isinstance(cfg, MonitorConfig), f"reconfigure needs a MonitorConfig, got {type(cfg).__name__}"
        fixed = sorted(n for n in self.cfg.changes(cfg) if n not in RUNTIME_PARAMS)
        if fixed:
            raise ValueError(f"only the alarm's parameters ({', '.join(RUNTIME_PARAMS)}) change at run time, "
                             f"not {', '.join(fixed)}")
        self._hyst.configure(cfg)
        self.cfg = cfg

    # -- internals --------------------------------------------------------------------------------------
    def _check_time(self, stamp: int) -> list[Decision]:
        if stamp < self._last_stamp - self._pair:
            self.counters["resets"] += 1
            self._pending.clear()
            self._coms.clear()
            self._clear()
            self._last_stamp = _NEVER
            self.last_gait_stamp = self.last_com_stamp = self._last_observed = _NEVER
        return []

    def _expire(self, newest: int, now: int) -> list[Decision]:
        out = []
        for s in sorted(s for s in self._pending if s < newest - self._pair):
            self._pending.pop(s)
            self.counters["unpaired"] += 1
            self._clear()
            out.append(self._emit(s, math.nan, UNKNOWN, REASON_COM_STALE, now))
        return out

    def _clear(self) -> None:
        self.predictor.reset()
        self._hyst.reset()

    def _restart(self) -> None:
        """An input node restarted (new session id): nothing before it may be used."""
        self.counters["restarts_seen"] += 1
        self._clear()

    def _emit(self, stamp, p, state, reasons, now) -> Decision:
        self._last_stamp = max(self._last_stamp, stamp)
        self._last_decided_clock = now
        self.counters["frames"] += 1
        return Decision(stamp, p, state, reasons, self.predictor.frames)

    def _decide(self, g: GaitSample, c: ComSample, now: int) -> Decision:
        self._pending.pop(g.stamp, None)
        for s in [s for s in self._pending if s < g.stamp]:  # older frames can no longer pair in order
            self._pending.pop(s)
            self.counters["unpaired"] += 1
        reasons = 0
        if g.stamp - now > self._skew or c.stamp - now > self._skew:
            self.counters["clock_ahead"] += 1
            reasons |= REASON_CLOCK_AHEAD
        if g.status == GAIT_LOST or now - g.stamp > self._max_age or g.stamp - self._last_observed > self._max_age:
            reasons |= REASON_LEGS_STALE
        x = feature_vector(c.xy, g.left_xy, g.right_xy, g.phase, c.age)
        if not np.all(np.isfinite(x[:2])):  # no CoM estimate at all (before the first detection)
            reasons |= REASON_COM_STALE
        if reasons or not np.all(np.isfinite(x)):
            self._clear()
            return self._emit(g.stamp, math.nan, UNKNOWN, reasons or REASON_LEGS_STALE, now)
        try:
            p = float(self.predictor.step(x))
            if not math.isfinite(p):
                raise FloatingPointError("non-finite probability")
        except Exception:  # any inference failure means we cannot vouch for the user
            self.counters["model_errors"] += 1
            self._clear()
            return self._emit(g.stamp, math.nan, UNKNOWN, REASON_MODEL_ERROR, now)
        beyond = c.status == COM_STALE_STATUS or not c.age <= self.cfg.max_com_age
        if self.predictor.frames < self.cfg.warmup_frames:
            return self._emit(g.stamp, p, UNKNOWN, REASON_WARMING_UP | (REASON_COM_STALE if beyond else 0), now)
        alarm = self._hyst.step(p)
        if beyond:
            if alarm and self.cfg.alarm_beyond_horizon:
                return self._emit(g.stamp, p, FALL_RISK, 0, now)
            return self._emit(g.stamp, p, UNKNOWN, REASON_COM_STALE, now)
        return self._emit(g.stamp, p, FALL_RISK if alarm else SAFE, 0, now)
