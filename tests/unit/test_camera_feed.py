"""The one camera feed (issue 17): ``gaitstab_ros.messages.camera.feed`` decodes a CameraInfo, depth Image or
BodyKeypoints message and hands it to the CoM pipeline; a malformed one is counted once as bad input. The node's
callbacks, ``gaitstab evaluate com`` and the stability dataset builder all go through it.

Messages are plain objects with the fields (as rclpy and rosbags messages have them)."""

from __future__ import annotations

import signal
from types import SimpleNamespace as NS

import numpy as np
import pytest

from gaitstab_ros.com.config import build_pipeline, defaults
from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig
from gaitstab_ros.lab.com import synthetic as S
from gaitstab_ros.messages.camera import (CameraInput, Fed, depth_from_msg, feed, intrinsics_from_msg,
                                          keypoints_from_msg)

MS = 1_000_000
T0 = 1_700_000_000 * 1000 * MS
CAMERA = 33 * MS
CAM = S.SyntheticCamera()


def _header(ns: int, frame_id: str = "camera_optical"):
    return NS(stamp=NS(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id)


def _camera_info(K=CAM.depth_intrinsics, ns: int = T0):
    return NS(header=_header(ns), width=K.width, height=K.height, k=[K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0])


def _depth(ns: int, com) -> NS:
    mm = S.to_uint16_mm(S.render_depth(com, CAM))
    h, w = mm.shape
    return NS(header=_header(ns), height=h, width=w, encoding="16UC1", is_bigendian=0, step=2 * w,
              data=mm.astype("<u2").tobytes())


def _keypoints(ns: int, com, rng) -> NS:
    f = S.keypoint_frame(ns, com, CAM, pixel_sigma=2.0, rng=rng)
    kps = [NS(name=n, u=float(u), v=float(v), confidence=float(c)) for n, (u, v), c in zip(f.names, f.uv, f.confidence)]
    return NS(header=_header(ns), image_width=f.width, image_height=f.height, keypoints=kps)


def _pipeline():
    v = defaults()
    v["camera_position"], v["camera_rpy"] = list(CAM.extrinsics.position), list(CAM.extrinsics.rpy)
    p = build_pipeline(v)
    p.measurer = ComMeasurer(CAM.extrinsics, S.body_model(), MeasurementConfig())
    return p


def _stream(n: int = 40):
    """(kind, message) in the order a bag has them: camera_info, then depth and keypoints per camera frame."""
    out = [(CameraInput.CAMERA_INFO, _camera_info())]
    for k in range(n):
        t = T0 + k * CAMERA
        com = (-0.6 + 0.03 * np.sin(k / 8), 0.02 * np.cos(k / 11))
        out += [(CameraInput.DEPTH, _depth(t, com)),
                (CameraInput.KEYPOINTS, _keypoints(t, com, np.random.default_rng(k)))]
    return out


def _direct(p, kind, msg):
    """What the three callers did before the feed existed (decode, then the pipeline method)."""
    if kind is CameraInput.CAMERA_INFO:
        p.set_camera_info(intrinsics_from_msg(msg))
        return []
    if kind is CameraInput.DEPTH:
        return p.add_depth(depth_from_msg(msg))
    return p.add_keypoints(keypoints_from_msg(msg))


def _estimate_fields(e):
    return (e.stamp_ns, e.x, e.y, e.v, e.omega, tuple(np.asarray(e.covariance, float).reshape(-1)), e.measured,
            e.time_since_measurement, e.status)


# -- valid messages ---------------------------------------------------------------------------------------------
def test_valid_messages_reach_the_pipeline():
    p = _pipeline()
    fed = feed(p, CameraInput.CAMERA_INFO, _camera_info())
    assert fed == Fed([], None)
    assert p.camera_info == CAM.depth_intrinsics
    com = (-0.6, 0.0)
    assert feed(p, CameraInput.DEPTH, _depth(T0, com)) == Fed([], None)  # waits for its keypoints
    records, error = feed(p, "keypoints", _keypoints(T0, com, np.random.default_rng(0)))  # the value works too
    assert error is None and len(records) == 1 and records[0].stamp_ns == T0
    assert records[0].measurement is not None and abs(records[0].measurement.xy[0] - com[0]) < 0.05
    c = p.counters
    assert (c.depth_frames, c.keypoint_frames, c.accepted, c.rejected_bad_input, c.unpaired) == (1, 1, 1, 0, 0)


def test_the_feed_gives_what_direct_calls_gave_bit_for_bit():
    """Same records, counters and estimates as decoding and calling the pipeline by hand (the callers' old code)."""
    fed, direct = _pipeline(), _pipeline()
    for k, (kind, msg) in enumerate(_stream()):
        a = feed(fed, kind, msg)
        b = _direct(direct, kind, msg)
        assert a.error is None
        assert [(r.stamp_ns, r.outcome) for r in a.records] == [(r.stamp_ns, r.outcome) for r in b]
        assert [None if r.measurement is None else r.measurement.xy.tobytes() for r in a.records] == \
            [None if r.measurement is None else r.measurement.xy.tobytes() for r in b]
        if kind is CameraInput.KEYPOINTS:
            t = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec) + 5 * MS
            assert _estimate_fields(fed.estimate(t)) == _estimate_fields(direct.estimate(t))
    assert fed.counters.as_dict() == direct.counters.as_dict()
    assert fed.counters.accepted == 40 and fed.counters.rejected_bad_input == 0


# -- malformed messages -----------------------------------------------------------------------------------------
def _truncated_depth():
    m = _depth(T0, (-0.6, 0.0))
    m.data = m.data[:-1]
    return m


MALFORMED = {
    "camera_info k of 8": (CameraInput.CAMERA_INFO, NS(header=_header(T0), width=320, height=240, k=[1.0] * 8),
                           "9 expected"),
    "depth encoding": (CameraInput.DEPTH, NS(**{**vars(_depth(T0, (-0.6, 0.0))), "encoding": "8UC1"}), "encoding"),
    "depth truncated": (CameraInput.DEPTH, _truncated_depth(), "bytes"),
    "depth step": (CameraInput.DEPTH, NS(**{**vars(_depth(T0, (-0.6, 0.0))), "step": 3}), "step"),
    "depth no pixels": (CameraInput.DEPTH, NS(**{**vars(_depth(T0, (-0.6, 0.0))), "width": 0}), "no pixels"),
    "keypoint not a number": (CameraInput.KEYPOINTS, NS(header=_header(T0), image_width=640, image_height=480,
                                                        keypoints=[NS(name="neck", u="x", v=1.0, confidence=1.0)]),
                              "float"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_message_is_counted_once_and_changes_nothing_else(case):
    kind, msg, reason = MALFORMED[case]
    p = _pipeline()
    feed(p, CameraInput.CAMERA_INFO, _camera_info())
    before = p.counters.as_dict()
    records, error = feed(p, kind, msg)
    assert records == [] and isinstance(error, ValueError) and reason in str(error)
    after = p.counters.as_dict()
    assert after.pop("rejected_bad_input") == before.pop("rejected_bad_input") + 1
    assert after == before  # not counted as a depth or keypoint frame, nothing paired
    assert p.camera_info.width == CAM.depth_width  # a bad camera_info does not replace a good one
    # and the stream carries on
    com = (-0.6, 0.0)
    feed(p, CameraInput.DEPTH, _depth(T0 + CAMERA, com))
    assert feed(p, CameraInput.KEYPOINTS, _keypoints(T0 + CAMERA, com, np.random.default_rng(1))).records


def test_other_exceptions_are_bugs_and_propagate_uncounted():
    """Only the decoders' ValueError is bad data; a message without the fields (a wrong type) is an error in
    the caller: the offline tools stop on it, the node counts and logs it itself (next test)."""
    p = _pipeline()
    with pytest.raises(AttributeError):
        feed(p, CameraInput.DEPTH, NS(header=_header(T0)))
    with pytest.raises(TypeError):
        feed(p, CameraInput.KEYPOINTS, NS(header=_header(T0), image_width=640, image_height=480,
                                          keypoints=[NS(name="neck", u=None, v=1.0, confidence=1.0)]))
    with pytest.raises(ValueError, match="not a valid CameraInput"):
        feed(p, "colour", _camera_info())
    assert p.counters.rejected_bad_input == 0


def test_the_node_callbacks_count_every_failure_once_and_log_it():
    """The node's _feed: the feed's ValueError is logged (counted once, by the feed); anything else is counted
    and logged by the node's last-resort guard, so it never dies on input data. Valid data logs nothing. Every
    message fed, used or rejected, is acknowledged once, after the pipeline had it (the lockstep replay's wait)."""
    handler = signal.getsignal(signal.SIGINT)
    try:
        node_mod = pytest.importorskip("gaitstab_nodes.com_estimator_node")
    finally:
        signal.signal(signal.SIGINT, handler)  # the module sets its own for a node process: not for this one
    logged, acked = [], []
    fake = NS(pipeline=_pipeline(), _FED_WHAT=node_mod.ComEstimatorNode._FED_WHAT,
              _warn=lambda what, exc: logged.append((what, type(exc).__name__)),
              _acknowledge=lambda kind, msg: acked.append((kind, msg, len(logged))))
    node_feed = node_mod.ComEstimatorNode._feed
    stream = list(_stream(3))
    for kind, msg in stream:
        node_feed(fake, kind, msg)
    assert logged == [] and fake.pipeline.counters.accepted == 3
    bad = [(CameraInput.DEPTH, _truncated_depth()), (CameraInput.CAMERA_INFO, MALFORMED["camera_info k of 8"][1]),
           (CameraInput.KEYPOINTS, NS(header=_header(T0)))]  # the last: no keypoints field
    for kind, msg in bad:
        node_feed(fake, kind, msg)
    assert logged == [("depth image", "ValueError"), ("camera_info", "ValueError"),
                      ("body_keypoints", "AttributeError")]
    assert fake.pipeline.counters.rejected_bad_input == 3
    assert [(k, m) for k, m, _ in acked] == stream + bad  # each once, in order, the rejected ones too
    assert [n for *_, n in acked[len(stream):]] == [1, 2, 3]  # after the pipeline (and the log) had it


@pytest.mark.parametrize("module", ["gaitstab_ros.lab.com.evaluate", "gaitstab_ros.lab.stability.dataset"])
def test_the_offline_tools_feed_every_camera_topic(module):
    import importlib

    m = importlib.import_module(module)
    assert set(m.CAMERA_INPUTS.values()) == set(CameraInput)
    assert m.feed is feed
