"""The CoM estimator's input health (gaitstab_ros.com.input_health): per stream received, dropped (gaps in the
stamps), late (behind the node clock) and silent inputs, levels and messages, with node times."""

import pytest

from gaitstab_ros.com.input_health import STREAMS, ComInputHealth
from gaitstab_ros.diagnostics import Level

LASER, CAMERA = 1 / 35.7, 1 / 30.0


def _feed(h, t0, t1, skip_camera=1, camera_delay=0.01, gait_delay=0.004):
    """The laser's gait_state and the camera's depth + keypoints over [t0, t1); every ``skip_camera``-th frame."""
    k = 0
    while t0 + k * LASER < t1:
        s = t0 + k * LASER
        h.update("gait_state", s, s + gait_delay)
        k += 1
    k = 0
    while t0 + k * CAMERA < t1:
        s = t0 + k * CAMERA
        if k % skip_camera == 0:
            h.update("depth images", s, s + camera_delay)
            h.update("body_keypoints", s, s + camera_delay)
        k += 1


def test_nothing_yet_is_a_warn_per_stream_then_ok_with_counts_and_counters():
    h = ComInputHealth(max_input_delay=0.1, stale_after=1.0)
    r = h.report(0.0)
    assert r.level == Level.WARN
    assert all(f"no {s} received yet" in r.message for s in STREAMS)
    _feed(h, 0.0, 1.0)
    r = h.report(1.0, {"estimates": 36, "unpaired": 0})
    assert r.level == Level.OK and r.message == "ok"
    assert r.value("gait_state received") == "36" and r.value("depth images received") == "30"
    assert r.value("gait_state dropped") == "0" and r.value("body_keypoints late") == "0"
    assert r.value("estimates") == "36" and r.value("max_input_delay [s]") == "0.1"
    assert r.value("depth images period [s]") == f"{CAMERA:.4f}"


def test_dropped_late_and_silent_streams_warn_while_they_last():
    h = ComInputHealth(max_input_delay=0.1, stale_after=1.0)
    _feed(h, 0.0, 1.0)
    h.report(1.0)
    _feed(h, 1.0, 2.0, skip_camera=2, camera_delay=0.25)  # every other camera frame lost, the rest 250 ms late
    r = h.report(2.0)
    assert r.level == Level.WARN
    assert "14 depth images dropped in the last 1.0 s" in r.message and "15 body_keypoints late" in r.message
    assert "gait_state dropped" not in r.message and "gait_state late" not in r.message
    assert r.value("depth images dropped") == "14" and r.value("depth images late [1/s]") == "15.0"
    _feed(h, 2.0, 3.0)
    assert h.report(3.0).level == Level.OK
    for k in range(36):  # the camera stops, the laser goes on
        h.update("gait_state", 3.0 + k * LASER, 3.0 + k * LASER)
    r = h.report(4.5)
    assert r.level == Level.WARN and "no depth images for 1.5 s" in r.message and "gait_state" not in r.message
    assert r.value("depth images dropped") == "15"  # the 30th frame of 1..2 s, and the pause is not counted


def test_a_camera_that_halves_its_rate_is_not_dropping():
    # auto-exposure in the dark: 30 -> 15 frames/s for good; without a stated period the median follows
    h = ComInputHealth()
    _feed(h, 0.0, 2.0)
    _feed(h, 2.0, 10.0, skip_camera=2)
    h.report(9.0)
    _feed(h, 10.0, 11.0, skip_camera=2)
    r = h.report(11.0)
    assert r.level == Level.OK, r.message
    assert int(r.value("depth images dropped")) <= 30  # only while the median moved over
    assert r.value("depth images period [s]") == f"{2 * CAMERA:.4f}"


def test_bad_arguments():
    with pytest.raises(ValueError):
        ComInputHealth(stale_after=0.0)
