"""What every walk shares: the event kinds and their schedule, heel strikes, and sampling at sensor stamps.

The walker itself is ``gait_walker`` (real joint-angle gait cycles through a kinematic chain); real motion
capture replayed as a walk (``mocap_walk``) offers the same API. (The project's first walker, a linear
inverted pendulum with free foot placement, lived here until the sessions moved to the walker from real
gait; its bodies could not exist in the events, issue 13.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitstab_ros.types import GaitPhase

DT = 0.01  # [s] sampling step of the walks

EVENT_STUMBLE = 1
EVENT_FREEZE = 2
EVENT_RELEASE = 4
EVENT_LURCH = 8

LEFT, RIGHT = 0, 1


@dataclass
class Strike:
    """One heel strike of the step schedule: which foot, when, and how long the double support lasts [s]."""

    side: int
    t: float
    ds: float


class SampledWalk:
    """What every walk offers its sensors: signals sampled every ``DT`` s on ``t``, evaluated at other times
    (sensor stamps are not on the grid), and the ground-truth gait phase from its ``strikes``.

    A subclass provides ``t``, ``com``, ``com_vel``, ``rollator``, ``rollator_vel``, ``hands_on``, ``events``
    and ``strikes``.
    """

    def _interp(self, arr: np.ndarray, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if arr.ndim == 1:
            return np.interp(t, self.t, arr)
        return np.stack([np.interp(t, self.t, arr[:, j]) for j in range(arr.shape[1])], axis=-1)

    def _nearest(self, arr: np.ndarray, t) -> np.ndarray:
        idx = np.clip(np.searchsorted(self.t, np.atleast_1d(t) - DT / 2), 0, len(self.t) - 1)
        return arr[idx]

    def com_at(self, t) -> np.ndarray:
        return self._interp(self.com, t)

    def com_vel_at(self, t) -> np.ndarray:
        return self._interp(self.com_vel, t)

    def rollator_at(self, t) -> np.ndarray:
        return self._interp(self.rollator, t)

    def rollator_vel_at(self, t) -> np.ndarray:
        return self._interp(self.rollator_vel, t)

    def hands_on_at(self, t) -> np.ndarray:
        return self._nearest(self.hands_on, t)

    def events_at(self, t) -> np.ndarray:
        return self._nearest(self.events, t)

    def phase_at(self, t) -> np.ndarray:
        """Ground-truth ``GaitPhase`` values (uint8) at times ``t`` from the contact schedule.

        A double support is named after the foot whose heel strike began it.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ts = np.array([s.t for s in self.strikes])
        i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1)
        side = np.array([s.side for s in self.strikes])[i]
        ds = (t - ts[i]) < np.array([s.ds for s in self.strikes])[i]
        phase = np.where(side == LEFT,
                         np.where(ds, GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.LEFT_STANCE_RIGHT_SWING),
                         np.where(ds, GaitPhase.RIGHT_DOUBLE_SUPPORT, GaitPhase.RIGHT_STANCE_LEFT_SWING))
        return phase.astype(np.uint8)


@dataclass(frozen=True)
class _Event:
    kind: int
    t0: float
    duration: float
    sign: float = 1.0
    fall: bool = False   # the event ends in a fall


def schedule_events(p, t_start: float, t_end: float, rng: np.random.Generator,
                    lurch_duration: tuple[float, float] = (0.25, 0.4), gap: float = 1.5,
                    fall_share: float | None = None, fall_gap: float | None = None) -> list[_Event]:
    """Non-overlapping events from the profile's Poisson rates, at least ``gap`` s apart.

    With ``fall_share`` each stumble and lurch also draws whether it ends in a fall, and a fall keeps the next
    event ``fall_gap`` s away.
    """
    kinds = [(EVENT_STUMBLE, p.stumble_rate, (0.12, 0.25)), (EVENT_FREEZE, p.freeze_rate, p.freeze_duration),
             (EVENT_RELEASE, p.release_rate, p.release_duration), (EVENT_LURCH, p.lurch_rate, lurch_duration)]
    cand: list[_Event] = []
    for kind, rate, (dmin, dmax) in kinds:
        if rate <= 0:
            continue
        n = rng.poisson(rate * (t_end - t_start) / 60.0)
        for t0 in np.sort(rng.uniform(t_start, t_end, size=n)):
            fall = fall_share is not None and kind in (EVENT_STUMBLE, EVENT_LURCH) and rng.random() < fall_share
            cand.append(_Event(kind, float(t0), float(rng.uniform(dmin, dmax)), float(rng.choice([-1.0, 1.0])),
                               bool(fall)))
    cand.sort(key=lambda e: e.t0)
    out: list[_Event] = []
    busy_until = -math.inf
    for e in cand:
        if e.t0 >= busy_until:
            out.append(e)
            busy_until = e.t0 + e.duration + (fall_gap if e.fall else gap)
    return out
