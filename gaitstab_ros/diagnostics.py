"""Diagnostics primitives shared by the node cores: levels, reports, and the timing of an input stream.

Plain Python (no rclpy). :class:`InputTiming` counts, per input stream, the inputs that never reached a node
(gaps in their stamps) and those that reached it late (node clock minus stamp); the leg tracker's
:class:`~gaitstab_ros.legs.scan_health.ScanHealth` and the CoM estimator's
:class:`~gaitstab_ros.com.input_health.ComInputHealth` report them on ``/diagnostics`` as :class:`HealthReport`.
Times: the node's clock [s] and the inputs' stamps [s].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

class Level(IntEnum):
    """As diagnostic_msgs/DiagnosticStatus levels (ERROR is never reported here)."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class HealthReport:
    """One diagnostics status: level, a message (what is wrong and what to fix, or "ok ..."), key-values."""

    level: Level
    message: str
    values: list[tuple[str, str]]

    def value(self, key: str) -> str:
        """The value of one key (KeyError if absent)."""
        for k, v in self.values:
            if k == key:
                return v
        raise KeyError(key)


@dataclass(frozen=True)
class TimingPeriod:
    """What one input stream did in one reporting period (node time ``seconds`` long; 0 before the first)."""

    received: int
    dropped: int
    late: int
    seconds: float
    max_delay: float | None  # [s] the largest delay of an input in the period, None if none came

    def rate(self, n: int) -> float:
        """``n`` per second of the period (0 for the first report, which has no period)."""
        return n / self.seconds if self.seconds > 0 else 0.0


class InputTiming:
    """Dropped and late inputs of one stream (topic), counted from the messages' stamps and the node clock.

    * **dropped**: inputs that never reached the callback (a full sensor-data queue of depth 5 under load, a lost
      datagram, a driver that skipped). DDS does not report the samples a keep-last reader overwrites (Fast DDS's
      message-lost event stays silent for them: docs/performance.md, "Overload (issue 16)"), so they are
      inferred from the stamps: a gap between consecutive stamps longer than ``gap_factor`` times the stream's
      period counts ``round(gap / period) - 1`` missing inputs. The period is the one the message states when it
      states one (``LaserScan.scan_time``, "time between scans"), else the median of the last ``window`` gaps. Without
      a stated period, inputs dropped regularly from the very start (every k-th) look like a slower sensor; the
      median adapts to a sensor that really slows down (a camera lowering its frame rate in the dark).
      Gaps longer than ``max_gap`` are a sensor pause (reported as staleness), not drops; a stamp that goes back
      starts a new chain (a replay restarted).
    * **late**: inputs whose stamp is more than ``max_delay`` older than the node clock when the callback runs:
      a backlog in front of the node, or a sensor clock that is not the node's.

    Times in seconds; ``now`` is the node clock (simulated time under replay), stamps the messages'.
    """

    def __init__(self, max_delay: float = 0.1, gap_factor: float = 1.5, window: int = 50, max_gap: float = 1.0):
        if not max_delay > 0 or not gap_factor > 1 or window < 3 or not max_gap > 0:
            raise ValueError("need max_delay > 0, gap_factor > 1, window >= 3, max_gap > 0")
        self.max_delay = float(max_delay)
        self.gap_factor = float(gap_factor)
        self.max_gap = float(max_gap)
        self.received = 0
        self.dropped = 0
        self.late = 0
        self.last_delay: float | None = None  # [s] node clock minus stamp, at the last input
        self._gaps: deque[float] = deque(maxlen=int(window))
        self._stated: float | None = None  # [s] the period the last message stated
        self._last_stamp: float | None = None
        self._period_max_delay: float | None = None
        self._reported = (0, 0, 0)
        self._report_time: float | None = None

    @property
    def period(self) -> float | None:
        """[s] the period gaps are measured against: the stated one, else the median gap (None: not known yet)."""
        if self._stated is not None:
            return self._stated
        if len(self._gaps) < 3:
            return None
        return float(np.median(self._gaps))

    def update(self, stamp: float, now: float, period: float | None = None) -> None:
        """One input with ``stamp`` [s] reached the callback at node time ``now`` [s]; ``period`` [s]: the one the
        message states (``scan_time``; None, 0 or not finite: none)."""
        self.received += 1
        if not math.isfinite(stamp):
            return
        delay = now - stamp
        self.last_delay = delay
        if self._period_max_delay is None or delay > self._period_max_delay:
            self._period_max_delay = delay
        if delay > self.max_delay:
            self.late += 1
        self._stated = float(period) if period is not None and math.isfinite(period) and period > 0 else None
        last, self._last_stamp = self._last_stamp, stamp
        if last is None or stamp < last:  # the first one, or time went back: a new chain
            return
        gap = stamp - last
        if gap <= 0:  # a repeated stamp
            return
        p = self.period
        if p is not None and gap > self.gap_factor * p and gap <= self.max_gap:
            self.dropped += max(int(round(gap / p)) - 1, 1)
        if gap <= self.max_gap:
            self._gaps.append(gap)

    def take_period(self, now: float) -> TimingPeriod:
        """The counts since the last call (a reporting period ending at node time ``now``)."""
        r, d, l = self._reported
        seconds = now - self._report_time if self._report_time is not None else 0.0
        out = TimingPeriod(self.received - r, self.dropped - d, self.late - l, max(seconds, 0.0),
                           self._period_max_delay)
        self._reported = (self.received, self.dropped, self.late)
        self._report_time = now
        self._period_max_delay = None
        return out

    def problem(self, label: str, p: TimingPeriod, warn_rate: float) -> str | None:
        """The WARN text when more than ``warn_rate`` of ``label`` per second, and more than one, were dropped or
        late in ``p`` (a single camera frame missing now and then is no overload)."""
        parts = []
        if p.dropped > 1 and p.rate(p.dropped) > warn_rate:
            parts.append(f"{p.dropped} {label} dropped in the last {p.seconds:.1f} s ({p.rate(p.dropped):.1f}/s: gaps "
                         f"in their stamps, period {self.period or 0.0:.4f} s): the node does not keep up (CPU load, "
                         f"a slower machine) or the sensor or network loses them")
        if p.late > 1 and p.rate(p.late) > warn_rate:
            parts.append(f"{p.late} {label} late in the last {p.seconds:.1f} s ({p.rate(p.late):.1f}/s: more than "
                         f"max_input_delay = {self.max_delay:g} s behind the node clock, up to {p.max_delay or 0.0:.3f} s): "
                         f"a backlog (CPU load), or the sensor's clock is not this computer's (synchronise them)")
        return "; ".join(parts) or None

    def key_values(self, label: str, p: TimingPeriod) -> list[tuple[str, str]]:
        """Counts since the start, rates over the period ``p``, delays and the period, for diagnostics."""
        period = self.period
        return [(f"{label} dropped", str(self.dropped)),
                (f"{label} dropped [1/s]", f"{p.rate(p.dropped):.1f}"),
                (f"{label} late", str(self.late)),
                (f"{label} late [1/s]", f"{p.rate(p.late):.1f}"),
                (f"{label} delay (last) [s]", "never" if self.last_delay is None else f"{self.last_delay:.3f}"),
                (f"{label} delay (max in period) [s]", "none" if p.max_delay is None else f"{p.max_delay:.3f}"),
                (f"{label} period [s]", "unknown" if period is None else f"{period:.4f}")]
