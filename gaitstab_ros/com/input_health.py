"""Health of the CoM estimator's inputs, for the node's ``/diagnostics``: dropped, late and missing inputs.

Plain Python (no rclpy): the node calls :meth:`ComInputHealth.update` once per input message with its stamp and
the node clock when the callback started, and :meth:`ComInputHealth.report` once per diagnostics period; the
counting is :class:`gaitstab_ros.diagnostics.InputTiming`, one per stream (the leg tracker's scans are counted
the same way):

* ``gait_state`` (the laser's clock, one com_state is owed per message: a dropped one is a com_state never sent),
* ``depth images`` and ``body_keypoints`` (the camera's: a dropped one is a CoM detection lost).

``camera_info`` is not counted: it carries no time-critical data (some drivers latch it once).

A report is WARN, with a message that says what to check, when more than ``warn_rate`` inputs of a stream per
second (and more than one) were dropped (gaps in the stamps) or late (older than ``max_input_delay`` on the node clock) in the last
period, or when a stream has sent nothing yet or nothing for ``stale_after`` seconds. ERROR is never used.
"""

from __future__ import annotations

from typing import Mapping

from gaitstab_ros.diagnostics import HealthReport, InputTiming, Level

STREAMS = ("gait_state", "depth images", "body_keypoints")

_FIX = {"gait_state": "is the leg_tracker running, and gait_state remapped to its output?",
        "depth images": "is the camera driver running, and camera/depth/image_raw remapped to its aligned depth?",
        "body_keypoints": "is the pose detector running, and body_keypoints remapped to its output?"}


class ComInputHealth:
    """Per-stream timing of the CoM estimator's inputs (see the module docstring); times in seconds.

    ``max_input_delay`` [s]: an input whose stamp is older than this on the node clock when its callback starts is
    late. ``stale_after`` [s]: a stream silent this long is a WARN; gaps longer than this are pauses, not drops.
    ``warn_rate`` [1/s]: more dropped or late inputs per second of one stream than this in a period: WARN.
    """

    def __init__(self, max_input_delay: float = 0.1, stale_after: float = 1.0, warn_rate: float = 1.0):
        if not stale_after > 0 or not warn_rate >= 0:
            raise ValueError("stale_after must be > 0, warn_rate >= 0")
        self.stale_after = float(stale_after)
        self.warn_rate = float(warn_rate)
        self.timing = {s: InputTiming(max_input_delay, max_gap=stale_after) for s in STREAMS}
        self._last: dict[str, float] = {}  # node time of each stream's last input

    def update(self, stream: str, stamp: float, now: float) -> None:
        """One input of ``stream`` (one of :data:`STREAMS`) stamped ``stamp`` reached its callback at node time ``now``."""
        self.timing[stream].update(stamp, now)
        self._last[stream] = now

    def report(self, now: float, counters: Mapping[str, object] | None = None) -> HealthReport:
        """The status at node time ``now`` (closes a reporting period); ``counters``: the pipeline's counters, appended
        as key-values."""
        problems: list[str] = []
        values: list[tuple[str, str]] = []
        for stream, t in self.timing.items():
            period = t.take_period(now)
            last = self._last.get(stream)
            age = None if last is None else max(now - last, 0.0)
            if age is None:
                problems.append(f"no {stream} received yet: {_FIX[stream]}")
            elif age > self.stale_after:
                problems.append(f"no {stream} for {age:.1f} s: {_FIX[stream]}")
            bad = t.problem(stream, period, self.warn_rate)
            if bad:
                problems.append(bad)
            values += [(f"{stream} received", str(t.received)),
                       (f"{stream} rate [Hz]", f"{period.rate(period.received):.1f}"),
                       (f"{stream} last age [s]", "never" if age is None else f"{age:.3f}")]
            values += t.key_values(stream, period)
        values.append(("max_input_delay [s]", f"{next(iter(self.timing.values())).max_delay:g}"))
        values += [(k, str(v)) for k, v in (counters or {}).items()]
        level = Level.WARN if problems else Level.OK
        return HealthReport(level, "; ".join(problems) if problems else "ok", values)
