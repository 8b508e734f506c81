"""The leg tracker's input health (gaitstab_ros.legs.scan_health) and the detector's outside-ROI count:
invalid scans by reason, frame checks, the ROI time window, staleness, dropped and late scans (InputTiming),
levels and messages, with node times."""

import math

import numpy as np
import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import LegDetector
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.diagnostics import InputTiming, Level
from gaitstab_ros.legs.scan_health import INVALID_REASONS, ScanHealth, scan_problem
from gaitstab_ros.lab.legs.synthetic import raycast_circles
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.types import LaserScanData

CFG = LegTrackerConfig.default()  # laser at x -0.25 facing backwards; ROI x -1.4..-0.1, y -0.5..0.5
LEGS_IN = np.array([[-0.6, 0.1], [-0.65, -0.1]])  # in the ROI
LEGS_OUT = np.array([[-2.2, 0.1], [-2.25, -0.12]])  # 2 m from the laser, behind the ROI


def _scan(centres=LEGS_IN, **kw) -> LaserScanData:
    return raycast_circles(centres, 0.05, laser_xy=(CFG.laser_x, CFG.laser_y), laser_yaw=CFG.laser_yaw, **kw)


def _with(scan: LaserScanData, **changes) -> LaserScanData:
    fields = {k: getattr(scan, k) for k in ("stamp", "angle_min", "angle_max", "angle_increment", "range_min",
                                            "range_max", "ranges", "frame_id")}
    fields.update(changes)
    return LaserScanData(**fields)


# ----------------------------------------------------------------------------------------- scan_problem
def test_scan_problem_names_each_reason():
    good = _scan()
    assert scan_problem(good) is None
    n = len(good.ranges)
    assert scan_problem(_with(good, ranges=good.ranges[:-7])) == "wrong length"
    assert scan_problem(_with(good, ranges=np.zeros(0, np.float32))) == "wrong length"
    assert scan_problem(_with(good, ranges=np.full(n, np.nan, np.float32))) == "no finite returns"
    assert scan_problem(_with(good, ranges=np.full(n, np.inf, np.float32))) == "no finite returns"
    assert scan_problem(_with(good, ranges=np.full(n, 20.0, np.float32))) == "no finite returns"  # >= range_max
    one = np.full(n, np.nan, np.float32)
    one[100] = 1.5
    assert scan_problem(_with(good, ranges=one)) is None  # one return is a scan
    assert scan_problem(_with(good, angle_min=float("nan"))) == "bad angles"
    assert scan_problem(_with(good, angle_increment=float("inf"))) == "bad angles"
    assert scan_problem(_with(good, angle_increment=0.0)) == "bad angles"
    assert scan_problem(_with(good, range_max=float("nan"))) == "bad header"
    assert set(INVALID_REASONS) >= {"wrong length", "no finite returns", "bad angles", "bad header"}


# ----------------------------------------------------------------------------------------- counts, levels
def _feed(h: ScanHealth, t0: float, t1: float, rate: float, **kw) -> float:
    """Scans at ``rate`` Hz over [t0, t1); returns the time after the last one."""
    t = t0
    for k in range(int(round((t1 - t0) * rate))):
        t = t0 + k / rate
        h.update(t, kw.get("frame_id", "laser"), kw.get("problem"), kw.get("inside", 2), kw.get("outside"),
                 kw.get("status", TrackStatus.TRACKING), kw.get("restarts"))
    return t


def test_no_scan_yet_and_stale_scans_warn_without_error():
    h = ScanHealth(stale_after=1.0)
    r = h.report(0.5)
    assert r.level == Level.WARN and "no scan received yet" in r.message and r.value("last scan age [s]") == "never"
    t = _feed(h, 1.0, 2.0, 40.0)
    r = h.report(t + 0.01)
    assert r.level == Level.OK and r.message == "ok: track TRACKING"
    assert r.value("scans received") == "40" and r.value("scans TRACKING") == "40"
    r = h.report(t + 1.5)
    assert r.level == Level.WARN and "no scan for 1.5 s" in r.message
    assert r.value("last scan age [s]") == "1.500"


def test_invalid_scans_are_counted_by_reason_and_warn_in_their_period_only():
    h = ScanHealth()
    _feed(h, 0.0, 1.0, 10.0)
    h.report(1.0)
    h.update(1.1, "laser", "wrong length", status=TrackStatus.LOST)
    h.update(1.2, "laser", "no finite returns", status=TrackStatus.LOST)
    h.update(1.3, "laser", "no finite returns", status=TrackStatus.LOST)
    _feed(h, 1.4, 2.0, 10.0)
    r = h.report(2.0)
    assert r.level == Level.WARN
    assert "3 invalid scan(s) in the last 1.0 s (1 wrong length, 2 no finite returns)" in r.message
    assert "NaN-only" in r.message and "angle_increment" in r.message  # says what to check
    assert r.value("invalid scans") == "3" and r.value("invalid scans: no finite returns") == "2"
    assert r.value("invalid scans: wrong length") == "1" and r.value("invalid scans: bad angles") == "0"
    assert r.value("scans LOST") == "3" and r.value("scans received") == "19"
    _feed(h, 2.0, 3.0, 10.0)
    r = h.report(3.0)
    assert r.level == Level.OK and r.value("invalid scans") == "3"  # totals stay, the WARN does not


def test_frame_mismatch_counts_and_warns_and_an_empty_laser_frame_checks_nothing():
    h = ScanHealth(laser_frame="laser")
    _feed(h, 0.0, 0.5, 10.0, frame_id="right_laser")
    r = h.report(0.5)
    assert r.level == Level.WARN and r.value("frame_id mismatches") == "5"
    assert "5 scan(s) since start in frame 'right_laser', but laser_frame is 'laser'" in r.message
    assert "laser_yaw" in r.message
    assert r.value("last frame_id") == "right_laser"
    _feed(h, 0.5, 1.5, 10.0)
    r = h.report(1.5)
    assert r.level == Level.OK and r.value("frame_id mismatches") == "5" and r.value("last frame_id") == "laser"
    any_frame = ScanHealth(laser_frame="")
    _feed(any_frame, 0.0, 1.0, 10.0, frame_id="whatever")
    r = any_frame.report(1.0)
    assert r.level == Level.OK and r.value("frame_id mismatches") == "0" and r.value("laser_frame") == "(not checked)"


def test_candidates_only_outside_the_roi_warn_after_the_window():
    h = ScanHealth(roi_warn_after=3.0, stale_after=1.0)
    _feed(h, 0.0, 1.0, 10.0, inside=2)  # tracking in the ROI
    _feed(h, 1.0, 3.9, 10.0, inside=0, outside=2)  # the user walks out of it: only outside from t = 1.0
    r = h.report(3.9)
    assert r.level == Level.OK, r.message  # 2.9 s < 3 s
    assert r.value("candidates only outside the ROI for [s]") == "2.9"
    _feed(h, 3.9, 4.2, 10.0, inside=0, outside=2)
    r = h.report(4.12)
    assert r.level == Level.WARN and "outside the region of interest and none inside for 3.1 s" in r.message
    assert "roi_x_min" in r.message and "laser_x" in r.message
    assert r.value("checked scans with candidates only outside the ROI") == "32"
    assert r.value("outside-ROI checks") == "32" and r.value("leg candidates outside ROI (last check)") == "2"
    h.update(4.2, "laser", None, candidates_inside=1)  # a candidate in the ROI again: the window closes
    r = h.report(4.3)
    assert r.level == Level.OK and r.value("candidates only outside the ROI for [s]") == "0.0"
    assert r.value("checked scans with candidates only outside the ROI") == "32"  # the count stays


def test_an_old_outside_sighting_expires_and_nobody_anywhere_is_ok():
    h = ScanHealth(roi_warn_after=3.0, stale_after=10.0)
    h.update(0.0, "laser", None, 0, 1)
    for k in range(1, 80):  # nobody anywhere for 8 s, checked every scan
        h.update(0.1 * k, "laser", None, 0, 0)
    r = h.report(8.0)
    assert r.level == Level.OK and h.outside_only_for(8.0) == 0.0
    h.update(8.1, "laser", None, 0, 1)  # a new sighting starts a new window, not one from t = 0
    assert h.outside_only_for(9.0) == pytest.approx(0.9)


def test_outside_sightings_between_unchecked_scans_keep_the_window():
    h = ScanHealth(roi_warn_after=1.0, stale_after=10.0)
    for k in range(40):  # 10 Hz, an outside count on every 4th scan only
        h.update(0.1 * k, "laser", None, 0, 2 if k % 4 == 0 else None)
    assert h.outside_only_for(3.9) == pytest.approx(3.9) and h.report(3.9).level == Level.WARN


def test_clock_going_back_restarts_the_roi_window():
    h = ScanHealth(roi_warn_after=1.0)
    _feed(h, 10.0, 12.0, 10.0, inside=0, outside=1)
    assert h.outside_only_for(11.9) == pytest.approx(1.9)
    h.update(0.0, "laser", None, 0, 1)  # a replay started again at t = 0
    assert h.outside_only_for(0.5) == pytest.approx(0.5)


def test_outside_count_is_wanted_on_one_in_n_scans_without_candidates_inside():
    h = ScanHealth(outside_every=4)
    pattern = [h.wants_outside_count(0) for _ in range(9)]
    assert pattern == [True, False, False, False, True, False, False, False, True]
    assert h.wants_outside_count(3) is False
    assert h.wants_outside_count(0) is True  # the first empty scan after candidates is checked at once
    with pytest.raises(ValueError):
        ScanHealth(outside_every=0)


def test_track_restarts_are_read_at_report_time_and_statuses_counted():
    restarts = {}
    h = ScanHealth()
    h.update(0.0, "laser", None, 2, None, TrackStatus.TRACKING, restarts)
    h.update(0.1, "laser", None, 1, None, TrackStatus.PARTIAL, restarts)
    h.update(0.2, "laser", None, 0, 0, TrackStatus.LOST, restarts)
    restarts["leg not seen"] = 2  # the tracker's Counter, changed after the scans
    restarts["time gap"] = 1
    r = h.report(0.25)
    assert [r.value(f"scans {s}") for s in ("TRACKING", "PARTIAL", "LOST")] == ["1", "1", "1"]
    assert r.value("track status") == "LOST" and r.value("track restarts") == "3"
    assert r.value("track restarts: leg not seen") == "2" and r.value("track restarts: time gap") == "1"
    assert r.message == "ok: track LOST"  # a lost track is normal running (nobody there), not a setup fault


def test_random_sequences_never_report_error():
    rng = np.random.default_rng(4)
    h = ScanHealth(roi_warn_after=0.5, stale_after=0.3)
    reasons = [None, None, None, *INVALID_REASONS]
    t = 0.0
    for k in range(2000):
        t += float(rng.exponential(0.05))
        h.update(t, rng.choice(["laser", "laser", "base_link"]), reasons[rng.integers(len(reasons))],
                 int(rng.integers(0, 3)), None if rng.random() < 0.5 else int(rng.integers(0, 3)),
                 TrackStatus(int(rng.integers(0, 3))))
        if k % 20 == 0:
            r = h.report(t + float(rng.uniform(0, 0.5)))
            assert r.level in (Level.OK, Level.WARN) and r.message
    total = sum(int(h.report(t).value(f"invalid scans: {k}")) for k in INVALID_REASONS)
    assert total == int(h.report(t).value("invalid scans"))


# ------------------------------------------------------------------------------------ outside-ROI count
def test_count_outside_roi_finds_legs_behind_the_roi_and_not_inside_it():
    det = LegDetector(CFG)
    out = _scan(LEGS_OUT, background=None)
    assert len(det.detect(out)) == 0  # nothing in the ROI ...
    assert det.count_outside_roi(out) == 2  # ... two legs behind it
    inside = _scan(LEGS_IN)
    assert len(det.detect(inside)) == 2 and det.count_outside_roi(inside) == 0
    assert det.count_outside_roi(_scan(LEGS_OUT), max_range=1.5) == 0  # beyond max_range
    # a round room at 3 m (a wall all around) and a pillar are not legs
    assert det.count_outside_roi(_scan(np.zeros((0, 2)), background=3.0)) == 0
    pillar = raycast_circles(np.array([[-2.2, 0.0]]), 0.3, laser_xy=(CFG.laser_x, CFG.laser_y),
                             laser_yaw=CFG.laser_yaw)
    assert det.count_outside_roi(pillar) == 0
    bad = _with(out, ranges=out.ranges[:-3])
    assert det.count_outside_roi(bad) == 0 and det.count_outside_roi(_with(out, angle_min=math.nan)) == 0


def test_count_outside_roi_leaves_detection_unchanged():
    a, b = LegDetector(CFG), LegDetector(CFG)
    rng = np.random.default_rng(1)
    for k in range(30):
        s = _scan(np.vstack([LEGS_IN + rng.normal(0, 0.01, (2, 2)), LEGS_OUT]), stamp=0.04 * k, noise_std=0.005,
                  rng=rng)
        b.count_outside_roi(s)
        da, db = a.detect(s), b.detect(s)
        np.testing.assert_array_equal(da.positions, db.positions)
        assert a.centroid_depth == b.centroid_depth


def test_tracker_detector_and_health_together_warn_when_the_user_is_behind_the_roi():
    """What the node does per scan, without DDS: legs 2 m behind the laser (the ROI ends 1.15 m from it)."""
    tracker, h = LegTracker(CFG, np.random.default_rng(0)), ScanHealth(roi_warn_after=3.0)
    rng = np.random.default_rng(2)
    counted = 0
    for k in range(160):  # 4 s at 40 Hz
        s = _scan(LEGS_OUT + rng.normal(0, 0.005, (2, 2)), stamp=0.025 * k, noise_std=0.005, rng=rng)
        est = tracker.step(s)
        inside = len(tracker.last_detections)
        outside = tracker.detector.count_outside_roi(s) if h.wants_outside_count(inside) else None
        counted += outside is not None
        h.update(0.025 * k, s.frame_id, scan_problem(s), inside, outside, est.status, tracker.resets)
    r = h.report(4.0)
    assert counted == 40  # one scan in 4
    assert r.level == Level.WARN and "none inside for 4.0 s" in r.message
    assert r.value("scans LOST") == "160" and r.value("checked scans with candidates only outside the ROI") == "40"


# ----------------------------------------------------------------------------------------- dropped and late scans
def test_gaps_in_the_stamps_count_the_missing_inputs_from_the_median_period():
    t = InputTiming(max_delay=0.1)
    stamps = [0.025 * k for k in range(40)]
    missing = {10, 20, 21, 22, 30}  # five inputs never arrive: gaps of 2, 4 and 2 periods
    for s in (s for k, s in enumerate(stamps) if k not in missing):
        t.update(s + 1e-4 * (hash(s) % 3), now=s + 0.002)  # a little stamp jitter
    assert t.received == 35 and t.dropped == 5 and t.late == 0
    assert t.period == pytest.approx(0.025, abs=2e-4)


def test_a_stated_period_counts_drops_that_are_regular_from_the_start():
    # every 4th input only (a node that keeps up with one in four from the first one): the median gap is four
    # periods, so without a stated period the stream looks like a slower sensor; scan_time says the truth
    stated, median = InputTiming(), InputTiming()
    for k in range(0, 200, 4):
        stated.update(0.005 * k, now=0.005 * k, period=0.005)
        median.update(0.005 * k, now=0.005 * k)
    assert stated.received == 50 and stated.dropped == 49 * 3
    assert median.dropped == 0 and median.period == pytest.approx(0.02)


def test_pauses_repeated_stamps_and_time_going_back_are_not_drops():
    t = InputTiming(max_gap=1.0)
    for k in range(20):
        t.update(0.025 * k, now=0.025 * k)
    t.update(0.025 * 19, now=0.5)  # the same stamp again
    t.update(3.0, now=3.0)  # a 2.5 s pause: staleness, not 100 drops
    for k in range(1, 10):
        t.update(3.0 + 0.025 * k, now=3.0 + 0.025 * k)
    t.update(0.0, now=3.3)  # time went back (a replay restarted): a new chain
    t.update(0.025, now=3.35)
    assert t.dropped == 0 and t.received == 33


def test_late_inputs_are_counted_against_the_node_clock_when_the_callback_runs():
    t = InputTiming(max_delay=0.1)
    for k in range(10):
        t.update(0.025 * k, now=0.025 * k + 0.05)  # 50 ms behind: in time
    for k in range(10, 15):
        t.update(0.025 * k, now=0.025 * k + 0.3)  # a backlog: 300 ms behind
    t.update(100.0, now=50.0)  # a stamp ahead of the clock is not late (the predictor checks the future)
    assert t.late == 5 and t.last_delay == pytest.approx(-50.0)
    p = t.take_period(1.0)
    assert p.received == 16 and p.late == 5 and p.max_delay == pytest.approx(0.3)


def test_scan_health_reports_dropped_and_late_scans_with_rates_and_warns_only_while_they_last():
    h = ScanHealth(max_input_delay=0.1, stale_after=1.0)
    period = 1 / 40
    k = 0

    def feed(n, delay=0.002, every=1):
        nonlocal k
        for _ in range(n):
            if k % every == 0:
                stamp = k * period
                h.update(stamp + delay, "laser", None, 2, None, TrackStatus.TRACKING, stamp=stamp, period=period)
            k += 1

    feed(40)
    r = h.report(1.0)
    assert r.level == Level.OK, r.message
    assert r.value("scans dropped") == "0" and r.value("scans late") == "0" and r.value("scans period [s]") == "0.0250"
    feed(39, every=3)  # two in three never arrive: 26 dropped in a second
    r = h.report(2.0)
    assert r.level == Level.WARN and "26 scans dropped in the last 1.0 s (26.0/s" in r.message
    assert r.value("scans dropped") == "26" and r.value("scans dropped [1/s]") == "26.0"
    feed(40, delay=0.4)  # all arrive, 0.4 s after their stamps
    r = h.report(3.0)
    assert r.level == Level.WARN and "40 scans late in the last 1.0 s" in r.message and "max_input_delay = 0.1" in r.message
    assert r.value("scans late") == "40" and r.value("scans late [1/s]") == "40.0"
    assert r.value("scans dropped [1/s]") == "0.0" and r.value("scans dropped") == "26"
    assert r.value("scans delay (max in period) [s]") == "0.400"
    feed(40)
    r = h.report(4.0)
    assert r.level == Level.OK and r.value("scans late") == "40"  # totals stay, the WARN does not
    assert r.value("max_input_delay [s]") == "0.1"
    h.update(4.0, "laser", None, 2)  # a caller that does not time its scans changes no timing count
    assert h.timing.received == 133


def test_one_missing_input_in_a_short_period_is_no_warn():
    t = InputTiming()
    t.take_period(0.0)
    for k in (0, 1, 2, 3, 5, 6):  # one missing in a period of 0.2 s: 5/s, but a single one (a camera frame)
        t.update(0.04 * k, now=0.04 * k)
    p = t.take_period(0.2)
    assert p.dropped == 1 and p.rate(p.dropped) == pytest.approx(5.0)
    assert t.problem("scans", p, warn_rate=1.0) is None
    t.update(0.04 * 9, now=0.36)  # two more missing
    p = t.take_period(0.4)
    assert p.dropped == 2 and "2 scans dropped in the last 0.2 s" in t.problem("scans", p, warn_rate=1.0)
