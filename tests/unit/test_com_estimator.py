"""The CoM estimator's per-stamp logic and the whole pipeline on synthetic data, including bad input:
one estimate per gait stamp, measured / time_since_measurement / STALE, the gate, late detections, time
going backwards, and depth images that are empty, NaN, the wrong size, or keypoints off the image."""

import numpy as np
import pytest

from gaitstab_ros.lab.com import synthetic as S
from gaitstab_ros.com.config import PARAMS, build_pipeline, defaults, load
from gaitstab_ros.com.estimator import ComTracker, Outcome, TrackerConfig
from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig
from gaitstab_ros.com.pipeline import ComPipeline
from gaitstab_ros.com.sync import StampMatcher
from gaitstab_ros.com.types import ComMeasurement, ComStatus, DepthFrame, KeypointFrame
from gaitstab_ros.com.ukf import UkfConfig
from gaitstab_ros.params import ParameterError, load_params_file
from gaitstab_ros.paths import config_dir

MS = 1_000_000
T0 = 1_700_000_000 * 1000 * MS
LASER, CAMERA = 28 * MS, 33 * MS


def _m(t, x=-0.6, y=0.0):
    return ComMeasurement(int(t), np.array([x, y]))


def _spd(P):
    P = np.asarray(P)
    return np.allclose(P, P.T) and np.linalg.eigvalsh(P).min() > 0


@pytest.fixture(params=["paper", "ctrv"])
def tracker(request):
    return ComTracker(UkfConfig(motion_model=request.param, obs_sigma=(0.04, 0.04), position_noise=0.15,
                                velocity_damping=1.0), TrackerConfig(prediction_horizon=0.5))


# -- tracker -------------------------------------------------------------------------------------------------
def test_no_estimate_before_the_first_detection(tracker):
    e = tracker.estimate(T0)
    assert e.stamp_ns == T0 and e.status == ComStatus.STALE and not e.measured
    assert np.isnan(e.x) and e.time_since_measurement == float("inf")


def test_one_estimate_per_stamp_with_truthful_flags(tracker):
    assert tracker.add_measurement(_m(T0)) == Outcome.INITIALISED
    t_cam, last, got_detection = T0 + CAMERA, T0, True
    for k in range(1, 60):
        t = T0 + k * LASER
        while t_cam <= t:
            assert tracker.add_measurement(_m(t_cam, -0.6 + 0.01 * np.sin(k))) == Outcome.ACCEPTED
            last, t_cam, got_detection = t_cam, t_cam + CAMERA, True
        e = tracker.estimate(t)
        assert e.stamp_ns == t and e.status == ComStatus.OK
        assert e.measured == got_detection
        got_detection = False
        assert e.time_since_measurement == pytest.approx((t - last) / 1e9)
        assert _spd(e.covariance) and e.covariance.shape == (4, 4)
        assert abs(e.x + 0.6) < 0.05 and abs(e.y) < 0.05
    assert tracker.counters.estimates == 59


def test_camera_silent_for_5_s_turns_stale_then_recovers(tracker):
    for k in range(30):
        tracker.add_measurement(_m(T0 + k * CAMERA))
    t_last = T0 + 29 * CAMERA
    t = t_last
    statuses = []
    while t < t_last + 5000 * MS:                 # 5 s of laser stamps, no camera
        t += LASER
        e = tracker.estimate(t)
        statuses.append((t - t_last, e.status))
        assert np.isfinite(e.x) and _spd(e.covariance)
        assert e.measured == (len(statuses) == 1)  # only the first estimate has a new detection in it
    assert all(s == ComStatus.OK for dt, s in statuses if dt <= 500 * MS)
    assert all(s == ComStatus.STALE for dt, s in statuses if dt > 500 * MS)
    assert e.time_since_measurement == pytest.approx((t - t_last) / 1e9)
    assert tracker.add_measurement(_m(t + MS, -0.7, 0.1)) == Outcome.REINITIALISED
    e = tracker.estimate(t + LASER)
    assert e.status == ComStatus.OK and e.measured and abs(e.x + 0.7) < 0.02 and abs(e.y - 0.1) < 0.02


def test_time_going_backwards_resets(tracker):
    for k in range(10):
        tracker.add_measurement(_m(T0 + k * CAMERA))
        tracker.estimate(T0 + k * CAMERA + MS)
    e = tracker.estimate(T0 - 10_000 * MS)     # a bag started again
    assert tracker.counters.resets == 1
    assert e.status == ComStatus.STALE and np.isnan(e.x)
    assert tracker.add_measurement(_m(T0 - 9_990 * MS, -0.8)) == Outcome.INITIALISED
    assert tracker.estimate(T0 - 9_980 * MS).status == ComStatus.OK


def test_gate_rejects_outliers_and_restarts_a_lost_track(tracker):
    for k in range(30):
        tracker.add_measurement(_m(T0 + k * CAMERA))
    t = T0 + 30 * CAMERA
    assert tracker.add_measurement(_m(t, -0.6 + 1.0)) == Outcome.GATED
    assert tracker.counters.rejected_gate == 1
    assert abs(tracker.estimate(t + MS).x + 0.6) < 0.05     # the outlier did not move the estimate
    outcomes = [tracker.add_measurement(_m(t + k * CAMERA, -1.1, 0.3)) for k in range(1, 15)]
    assert Outcome.REINITIALISED in outcomes            # the user really is elsewhere: follow them
    assert tracker.counters.reinitialisations == 1
    assert abs(tracker.estimate(t + 15 * CAMERA).x + 1.1) < 0.05


def test_late_detection_equals_in_order_processing(tracker):
    """A detection that arrives after later gait stamps were answered is fused where it belongs."""
    rng = np.random.default_rng(5)
    cams = [T0 + k * CAMERA for k in range(40)]
    zs = {t: (-0.6 + rng.normal(0, 0.02), rng.normal(0, 0.02)) for t in cams}
    gaits = [T0 + 5 * MS + k * LASER for k in range(45)]
    ordered = ComTracker(tracker.ukf_cfg, tracker.cfg)
    events = sorted([(t, 0) for t in cams] + [(t, 1) for t in gaits])
    for t, kind in events:
        (ordered.add_measurement(_m(t, *zs[t])) if kind == 0 else ordered.estimate(t))
    # now every detection but the first arrives 40 ms late (after the gait stamps that follow it)
    late = sorted([(t + (40 * MS if t > T0 else 0), 0, t) for t in cams] + [(t, 1, t) for t in gaits])
    for _, kind, t in late:
        (tracker.add_measurement(_m(t, *zs[t])) if kind == 0 else tracker.estimate(t))
    np.testing.assert_allclose(tracker.filter.kf.x, ordered.filter.kf.x, atol=1e-9)
    np.testing.assert_allclose(tracker.filter.kf.P, ordered.filter.kf.P, atol=1e-12)
    assert tracker.counters.accepted == ordered.counters.accepted == len(cams)


def test_too_late_detection_is_counted(tracker):
    for k in range(40):
        tracker.add_measurement(_m(T0 + k * CAMERA))
    assert tracker.add_measurement(_m(T0 + 39 * CAMERA - 600 * MS)) == Outcome.TOO_LATE
    assert tracker.counters.rejected_too_late == 1


# -- stamp matching -----------------------------------------------------------------------------------------
def test_stamp_matcher_pairs_exact_and_nearest_within_tolerance():
    m = StampMatcher(tolerance_ns=10 * MS, max_age_ns=200 * MS)
    assert m.add_a(T0, "k0") is None
    assert m.add_b(T0, "d0") == ("k0", "d0")
    assert m.add_b(T0 + 30 * MS, "d1") is None
    assert m.add_b(T0 + 36 * MS, "d2") is None
    assert m.add_a(T0 + 35 * MS, "k1") == ("k1", "d2")          # nearest wins
    assert m.add_a(T0 + 70 * MS, "k2") is None                   # nothing within 10 ms
    m.add_a(T0 + 500 * MS, "k3")                                  # d1 and k2 are now too old
    assert m.unpaired_a == 1 and m.unpaired_b == 1
    m.add_b(T0 - 5_000 * MS, "old")                               # time went backwards: buffers cleared
    assert m.unpaired_a == 2
    assert m.add_a(T0 - 5_000 * MS, "k") == ("k", "old")


# -- the pipeline on synthetic frames, good and bad ------------------------------------------------------------
def _pipeline() -> ComPipeline:
    cam = S.SyntheticCamera()
    v = defaults()
    v["camera_position"], v["camera_rpy"] = list(cam.extrinsics.position), list(cam.extrinsics.rpy)
    p = build_pipeline(v)
    p.measurer = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    p.set_camera_info(cam.depth_intrinsics)
    return p


def _feed(p, n, t0=T0, bad=None, rng=None):
    """n camera frames and the laser stamps between them; ``bad(k, frame, depth)`` may spoil frame k."""
    cam = S.SyntheticCamera()
    out = []
    for k in range(n):
        t = t0 + k * CAMERA
        com = (-0.6 + 0.03 * np.sin(k / 8), 0.02 * np.cos(k / 11))
        frame = S.keypoint_frame(t, com, cam, pixel_sigma=2.0, rng=rng or np.random.default_rng(k))
        depth = S.depth_frame(t, com, cam)
        if bad is not None:
            frame, depth = bad(k, frame, depth)
        p.add_depth(depth)
        p.add_keypoints(frame)
        out.append(p.estimate(t + 5 * MS))
    return out


def test_pipeline_tracks_the_synthetic_user():
    p = _pipeline()
    est = _feed(p, 60)
    assert all(e.status == ComStatus.OK for e in est)
    assert p.counters.accepted == 60 and p.counters.unpaired == 0
    assert abs(est[-1].x - (-0.6 + 0.03 * np.sin(59 / 8))) < 0.03


@pytest.mark.parametrize("spoil, counter", [
    ("zero_depth", "rejected_few_points"),
    ("nan_depth", "rejected_few_points"),
    ("off_image", "rejected_few_points"),
    ("size_mismatch", "rejected_bad_input"),
])
def test_pipeline_survives_bad_frames(spoil, counter):
    def bad(k, frame, depth):
        if k < 20:
            return frame, depth
        if spoil == "zero_depth":
            return frame, DepthFrame(depth.stamp_ns, np.zeros_like(depth.depth_m) * np.nan, depth.frame_id)
        if spoil == "nan_depth":
            return frame, DepthFrame(depth.stamp_ns, np.full_like(depth.depth_m, np.nan), depth.frame_id)
        if spoil == "off_image":
            return KeypointFrame(frame.stamp_ns, frame.width, frame.height, frame.names,
                                 frame.uv + np.array([5000.0, -9000.0]), frame.confidence), depth
        return frame, DepthFrame(depth.stamp_ns, depth.depth_m[:100, :200], depth.frame_id)
    p = _pipeline()
    est = _feed(p, 60, bad=bad)
    assert getattr(p.counters, counter) == 40
    assert p.counters.accepted == 20
    assert len(est) == 60 and all(_spd(e.covariance) for e in est)
    # the last good frame is 20: 2 frames (67 ms) later still OK, 40 frames (1.3 s) later STALE (> 0.2 s)
    assert est[21].status == ComStatus.OK and est[-1].status == ComStatus.STALE


def test_pipeline_without_camera_info_counts_and_continues():
    p = _pipeline()
    p.camera_info = None
    est = _feed(p, 10)
    assert p.counters.rejected_bad_input == 10 and all(e.status == ComStatus.STALE for e in est)


def test_pipeline_resets_when_time_goes_backwards():
    p = _pipeline()
    _feed(p, 20)
    est = _feed(p, 20, t0=T0 - 60_000 * MS)
    assert p.counters.resets == 1
    assert est[-1].status == ComStatus.OK and p.counters.accepted == 40


# -- parameters ------------------------------------------------------------------------------------------------
def test_shipped_params_file_is_valid_and_complete():
    values = load_params_file(config_dir() / "com_estimator.yaml", "com_estimator", PARAMS)
    assert values == load(config_dir() / "com_estimator.yaml")
    assert build_pipeline(values).tracker.ukf_cfg.motion_model == values["motion_model"]


def test_bad_parameters_are_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/com_estimator:\n  ros__parameters:\n    obs_sigmaa: [0.1, 0.1]\n")
    with pytest.raises(ParameterError, match="obs_sigma"):
        load(f)
    with pytest.raises(ParameterError, match="motion_model"):
        load(None, {"motion_model": "bicycle"})
    with pytest.raises(ParameterError, match="camera_rpy"):
        load(None, {"camera_rpy": [0.0, 0.0]})
