"""Health of the leg tracker's input, for the node's ``/diagnostics``: counts, time windows, level and message.

Plain Python (no rclpy): the node calls :meth:`ScanHealth.update` once per scan and :meth:`ScanHealth.report`
once per diagnostics period, and turns the :class:`HealthReport` into a ``diagnostic_msgs/DiagnosticStatus``.
Times are the node's clock in seconds (simulated time under replay), never the scans' stamps: those come from
the laser's clock.

A report is WARN, with a message that says what to fix, when

* **the region of interest is empty but legs are seen outside it**: leg candidates outside the ROI and none
  inside for ``roi_warn_after`` seconds (the ROI or the laser pose is wrong, or the user is not where the
  config expects them). Counting candidates outside the ROI costs a segmentation, so :meth:`wants_outside_count`
  asks for it only on scans without candidates inside, and on at most one in ``outside_every`` of those;
* **scans come in another frame** than ``laser_frame`` (empty: not checked), since the last report;
* **scans are invalid** (:func:`scan_problem`), since the last report;
* **no scan** has arrived yet, or none for ``stale_after`` seconds;
* **scans are dropped or late** (:class:`InputTiming`): more than ``warn_rate`` per second (and more than one)
  in the last period never reached the node (gaps in the scans' stamps), or reached it more than ``max_input_delay`` after their
  stamp (a backlog, or a laser clock that is not the node's).

ERROR is never used: all of these are the setup's or the sensor's, and the node keeps running.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Mapping

import numpy as np

from gaitstab_ros.diagnostics import HealthReport, InputTiming, Level
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.types import LaserScanData


# why a scan is invalid -> what to do about it (the order is the order of the checks and of the key-values)
INVALID_REASONS: dict[str, str] = {
    "bad angles": "angle_min, angle_max, angle_increment must be finite, with angle_increment > 0 and "
                  "angle_max >= angle_min: check the laser driver",
    "wrong length": "the number of ranges does not match angle_min..angle_max in steps of angle_increment: "
                    "check the laser driver's settings (or a filter that crops ranges but not the angles)",
    "bad header": "range_max or the stamp is not a number: check the laser driver",
    "no finite returns": "no return within range_min..range_max (NaN-only or all out of range): the laser is "
                         "blocked or faulty, or its range limits are wrong",
    "error while tracking": "the tracker failed on the scan (see the node's log): please report it with the scan",
}


def scan_problem(scan: LaserScanData) -> str | None:
    """Why ``scan`` cannot be used (a key of :data:`INVALID_REASONS`), or None if it can."""
    try:
        a0, a1, inc = float(scan.angle_min), float(scan.angle_max), float(scan.angle_increment)
        if not (math.isfinite(a0) and math.isfinite(a1) and math.isfinite(inc)) or inc <= 0 or a1 < a0:
            return "bad angles"
        r = np.asarray(scan.ranges)
        if r.ndim != 1 or r.size == 0 or r.dtype.kind not in "fiu" or r.size != scan.expected_beams:
            return "wrong length"
        hi = float(scan.range_max)
        if math.isnan(hi) or not math.isfinite(float(scan.stamp)):
            return "bad header"
        lo = float(scan.range_min)
        lo = max(lo, 0.0) if math.isfinite(lo) else 0.0
        with np.errstate(invalid="ignore"):
            if not np.any((r > lo) & (r < hi)):  # NaN compares False: NaN-only scans land here
                return "no finite returns"
    except (TypeError, ValueError, AttributeError):
        return "wrong length"
    return None


class ScanHealth:
    """Counts and time windows over the scans a leg tracker receives; see the module docstring.

    ``laser_frame``: the frame scans must carry ("" = any). ``roi_warn_after`` [s]: how long candidates seen only
    outside the ROI take to become a WARN. ``stale_after`` [s]: no scan for this long is a WARN.
    ``outside_every``: count candidates outside the ROI on at most one in this many scans without candidates
    inside. ``max_input_delay`` [s]: a scan whose stamp is older than this when it reaches the node is late;
    ``warn_rate`` [1/s]: more dropped or late scans per second than this in a period are a WARN (:class:`InputTiming`).
    """

    def __init__(self, laser_frame: str = "laser", roi_warn_after: float = 3.0, stale_after: float = 1.0,
                 outside_every: int = 4, max_input_delay: float = 0.1, warn_rate: float = 1.0):
        if not roi_warn_after > 0 or not stale_after > 0 or outside_every < 1 or not warn_rate >= 0:
            raise ValueError("roi_warn_after and stale_after must be > 0, outside_every >= 1, warn_rate >= 0")
        self.laser_frame = laser_frame
        self.roi_warn_after = float(roi_warn_after)
        self.stale_after = float(stale_after)
        self.outside_every = int(outside_every)
        self.warn_rate = float(warn_rate)
        self.timing = InputTiming(max_input_delay, max_gap=self.stale_after)
        self.scans = 0
        self.invalid: Counter[str] = Counter({k: 0 for k in INVALID_REASONS})
        self.frame_mismatches = 0
        self.outside_checks = 0  # scans on which candidates outside the ROI were counted
        self.outside_only_scans = 0  # ... and some were found (none inside)
        self.status_counts: Counter[str] = Counter({s.name: 0 for s in TrackStatus})
        self.status: str = "none"
        self.restarts: Mapping[str, int] = {}
        self.last_frame_id = ""
        self.last_bad_frame_id = ""
        self.candidates_inside = 0
        self.candidates_outside: int | None = None  # at the last count
        self._last_scan: float | None = None  # [s] node time of the last scan
        self._skip = 0  # scans without candidates inside to pass before the next outside count
        self._outside_since: float | None = None  # start of the current run of outside-only sightings
        self._outside_last: float | None = None  # last outside-only sighting
        # totals at the previous report, and its time: "since the last report"
        self._reported = (0, 0, Counter(self.invalid))
        self._report_time: float | None = None

    # -- per scan ----------------------------------------------------------------------------------------
    def wants_outside_count(self, candidates_inside: int) -> bool:
        """Whether to count candidates outside the ROI on this scan (call once per valid scan, before update)."""
        if candidates_inside > 0:
            self._skip = 0
            return False
        if self._skip > 0:
            self._skip -= 1
            return False
        self._skip = self.outside_every - 1
        return True

    def update(self, now: float, frame_id: str, problem: str | None = None, candidates_inside: int = 0,
               candidates_outside: int | None = None, status: TrackStatus | int | None = None,
               restarts: Mapping[str, int] | None = None, stamp: float | None = None,
               arrived: float | None = None, period: float | None = None) -> None:
        """One scan received at node time ``now`` [s] in frame ``frame_id``.

        ``problem``: why it is invalid (:func:`scan_problem`, or "error while tracking"), None if it is valid.
        ``candidates_inside``: leg candidates the detector found in the ROI; ``candidates_outside``: leg-like
        segments outside it if counted on this scan (None if not). ``status``: the tracker's status after the
        scan; ``restarts``: its track restarts by reason (kept by reference, read at report time).
        ``stamp`` [s]: the scan's stamp (None: not timed), ``arrived`` [s]: the node clock when its callback
        started (default ``now``), ``period`` [s]: the period it states (``scan_time``), for dropped and late scans.
        """
        if stamp is not None:
            self.timing.update(stamp, now if arrived is None else arrived, period)
        if self._last_scan is not None and now < self._last_scan:  # the clock went back (a replay restarted)
            self._outside_since = self._outside_last = None
        self._last_scan = now
        self.scans += 1
        self.last_frame_id = frame_id
        if self.laser_frame and frame_id != self.laser_frame:
            self.frame_mismatches += 1
            self.last_bad_frame_id = frame_id
        if status is not None:
            self.status = TrackStatus(int(status)).name
            self.status_counts[self.status] += 1
        if restarts is not None:
            self.restarts = restarts
        if problem is not None:
            self.invalid[problem] += 1
            return
        self.candidates_inside = int(candidates_inside)
        if candidates_inside > 0:
            self._outside_since = self._outside_last = None
            return
        if candidates_outside is None:
            return
        self.outside_checks += 1
        self.candidates_outside = int(candidates_outside)
        if candidates_outside > 0:
            self.outside_only_scans += 1
            if self._outside_since is None:
                self._outside_since = now
            self._outside_last = now
        elif self._outside_last is not None and now - self._outside_last > self.roi_warn_after:
            self._outside_since = self._outside_last = None  # nobody seen outside for a while either

    # -- per diagnostics period ----------------------------------------------------------------------------
    def outside_only_for(self, now: float) -> float:
        """How long [s] candidates have been seen outside the ROI and none inside (0 if not the case now)."""
        if self._outside_since is None or self._outside_last is None:
            return 0.0
        if now - self._outside_last > self.roi_warn_after:  # the last sighting is old: not "now"
            return 0.0
        return max(now - self._outside_since, 0.0)

    def report(self, now: float) -> HealthReport:
        """The status at node time ``now`` [s]; closes a reporting period ("since the last report")."""
        prev_scans, prev_frames, prev_invalid = self._reported
        new_invalid = {k: self.invalid[k] - prev_invalid[k] for k in INVALID_REASONS}
        new_frames = self.frame_mismatches - prev_frames
        period = now - self._report_time if self._report_time is not None else None
        self._reported = (self.scans, self.frame_mismatches, Counter(self.invalid))
        self._report_time = now
        since = f"in the last {period:.1f} s" if period is not None and period > 0 else "since start"

        problems: list[str] = []
        age = None if self._last_scan is None else max(now - self._last_scan, 0.0)
        if age is None:
            problems.append("no scan received yet: is the laser driver running, and its topic remapped to scan?")
        elif age > self.stale_after:
            problems.append(f"no scan for {age:.1f} s: check the laser driver and the scan topic")
        n_bad = sum(new_invalid.values())
        if n_bad:
            parts = ", ".join(f"{n} {k}" for k, n in new_invalid.items() if n)
            hints = "; ".join(INVALID_REASONS[k] for k, n in new_invalid.items() if n)
            problems.append(f"{n_bad} invalid scan(s) {since} ({parts}): {hints}")
        if new_frames:
            problems.append(f"{new_frames} scan(s) {since} in frame '{self.last_bad_frame_id}', but laser_frame is "
                            f"'{self.laser_frame}': set laser_frame to the laser publishing on scan and laser_x, "
                            f"laser_y, laser_yaw to its pose in base_link (or remap scan to the right laser)")
        timing = self.timing.take_period(now)
        late_or_dropped = self.timing.problem("scans", timing, self.warn_rate)
        if late_or_dropped:
            problems.append(late_or_dropped)
        dur = self.outside_only_for(now)
        if dur >= self.roi_warn_after:
            problems.append(f"leg candidates outside the region of interest and none inside for {dur:.1f} s: set "
                            f"roi_x_min/roi_x_max/roi_y_min/roi_y_max (base_link) around where the user stands, and "
                            f"check the laser pose laser_x, laser_y, laser_yaw (see docs/legs.md)")
        level = Level.WARN if problems else Level.OK
        message = "; ".join(problems) if problems else f"ok: track {self.status}"

        rate = (self.scans - prev_scans) / period if period else 0.0
        values = [("scans received", str(self.scans)),
                  ("scan rate [Hz]", f"{rate:.1f}"),
                  ("last scan age [s]", "never" if age is None else f"{age:.3f}")]
        values += self.timing.key_values("scans", timing)
        values += [("max_input_delay [s]", f"{self.timing.max_delay:g}"),
                   ("invalid scans", str(sum(self.invalid.values())))]
        values += [(f"invalid scans: {k}", str(self.invalid[k])) for k in INVALID_REASONS]
        values += [("laser_frame", self.laser_frame or "(not checked)"),
                   ("last frame_id", self.last_frame_id),
                   ("frame_id mismatches", str(self.frame_mismatches)),
                   ("leg candidates in ROI (last scan)", str(self.candidates_inside)),
                   ("outside-ROI checks", str(self.outside_checks)),
                   ("leg candidates outside ROI (last check)",
                    "none yet" if self.candidates_outside is None else str(self.candidates_outside)),
                   ("checked scans with candidates only outside the ROI", str(self.outside_only_scans)),
                   ("candidates only outside the ROI for [s]", f"{dur:.1f}"),
                   ("track status", self.status)]
        values += [(f"scans {s.name}", str(self.status_counts[s.name])) for s in TrackStatus]
        restarts = dict(self.restarts)
        values.append(("track restarts", str(sum(restarts.values()))))
        values += [(f"track restarts: {k}", str(v)) for k, v in sorted(restarts.items())]
        return HealthReport(level, message, values)
