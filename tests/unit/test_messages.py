"""gaitstab_msgs: one definition for rclpy and rosbags; values survive bag round trips both ways."""

import json
import math

import numpy as np
import pytest

from gaitstab_msgs.msg import BodyKeypoints, CenterOfMass, FallRisk, GaitState, Keypoint
from gaitstab_ros.rostools.cdr import from_cdr, to_cdr, type_name
from gaitstab_ros import paths
from gaitstab_ros.bag import BagReader, BagWriter
from gaitstab_ros.bag.typestore import gaitstab_type_names, typestore


def _gait_state() -> GaitState:
    m = GaitState()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_123, 456_000_000
    m.header.frame_id = "base_link"
    m.left.x, m.left.y, m.left.vx, m.left.vy = -0.55, 0.12, 0.31, -0.02
    m.left.position_covariance = [1e-4, 2e-6, 2e-6, 3e-4]
    m.left.visible = True
    m.right.x, m.right.y = -0.61, -0.14
    m.right.visible = False
    m.phase = GaitState.RIGHT_STANCE_LEFT_SWING
    m.phase_probabilities = [0.05, 0.1, 0.15, 0.7]
    m.status = GaitState.PARTIAL
    return m


def _fall_risk() -> FallRisk:
    m = FallRisk()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_124, 1
    m.header.frame_id = "base_link"
    m.probability = 0.875
    m.state = FallRisk.UNKNOWN
    m.reasons = FallRisk.REASON_WARMING_UP | FallRisk.REASON_COM_STALE
    m.frames_in_window = 42
    return m


def _com() -> CenterOfMass:
    m = CenterOfMass()
    m.header.stamp.sec = 5
    m.header.frame_id = "base_link"
    m.x, m.y, m.v, m.omega = -0.4, 0.02, 0.5, -0.1
    m.covariance = list(np.eye(4).ravel() * 0.01)
    m.measured = True
    m.time_since_measurement = math.inf
    m.status = CenterOfMass.STALE
    return m


def _keypoints() -> BodyKeypoints:
    m = BodyKeypoints()
    m.header.stamp.sec = 6
    m.header.frame_id = "camera_color_optical_frame"
    m.image_width, m.image_height = 640, 480
    m.keypoints = [Keypoint(name="left_shoulder", u=320.5, v=100.25, confidence=0.75),
                   Keypoint(name="neck", u=300.0, v=90.0, confidence=0.0)]
    return m


MESSAGES = [_gait_state, _fall_risk, _com, _keypoints]


def test_constants_follow_the_contract():
    assert (GaitState.LEFT_DOUBLE_SUPPORT, GaitState.LEFT_STANCE_RIGHT_SWING,
            GaitState.RIGHT_DOUBLE_SUPPORT, GaitState.RIGHT_STANCE_LEFT_SWING) == (0, 1, 2, 3)
    assert (FallRisk.SAFE, FallRisk.FALL_RISK, FallRisk.UNKNOWN) == (0, 1, 2)
    bits = [FallRisk.REASON_WARMING_UP, FallRisk.REASON_LEGS_STALE, FallRisk.REASON_COM_STALE,
            FallRisk.REASON_MODEL_ERROR]
    assert all(b and (b & (b - 1)) == 0 for b in bits) and len(set(bits)) == 4  # distinct single bits
    assert (GaitState.TRACKING, GaitState.PARTIAL, GaitState.LOST) == (0, 1, 2)
    assert (CenterOfMass.OK, CenterOfMass.STALE) == (0, 1)


def test_type_hashes_agree_with_rosidl():
    store = typestore()
    names = gaitstab_type_names()
    assert {"gaitstab_msgs/msg/GaitState", "gaitstab_msgs/msg/FallRisk", "gaitstab_msgs/msg/CenterOfMass",
            "gaitstab_msgs/msg/BodyKeypoints"} <= set(names)
    for full in names:
        js = json.loads((paths.msg_installed_dir() / f"{full.rsplit('/', 1)[1]}.json").read_text())
        assert store.hash_rihs01(full) == js["type_hashes"][0]["hash_string"], full


def _fields(ref, obj, prefix=""):
    """Flatten ``obj`` (rclpy or rosbags) into {dotted name: value}, walking the fields of rclpy ``ref``."""
    out = {}
    for n in ref.get_fields_and_field_types():
        r, v = getattr(ref, n), getattr(obj, n)
        if hasattr(r, "get_fields_and_field_types"):
            out.update(_fields(r, v, prefix + n + "."))
        elif isinstance(r, list) and r and hasattr(r[0], "get_fields_and_field_types"):
            assert len(v) == len(r), prefix + n
            for i, (ri, vi) in enumerate(zip(r, v)):
                out.update(_fields(ri, vi, f"{prefix}{n}[{i}]."))
        elif isinstance(r, (list, tuple, np.ndarray)) or type(r).__name__ == "array":
            out[prefix + n] = [float(x) for x in v]
        else:
            out[prefix + n] = v
    return out


def _assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        va, vb = a[k], b[k]
        if isinstance(va, list):
            np.testing.assert_allclose(va, vb, rtol=1e-6, err_msg=k)
        elif isinstance(va, float):
            assert va == pytest.approx(vb, rel=1e-6) or (math.isinf(va) and va == vb), k
        else:
            assert va == vb, k


@pytest.mark.parametrize("make", MESSAGES, ids=lambda f: f.__name__.strip("_"))
def test_rclpy_message_through_bag_reads_back_equal(tmp_path, make):
    msg = make()
    msgtype = type_name(msg)
    with BagWriter(tmp_path / "bag") as w:
        w.write("/topic", msgtype, 10, to_cdr(msg))
    with BagReader(tmp_path / "bag") as bag:
        (raw, decoded), = list(bag.decoded())
    assert raw.msgtype == msgtype and raw.timestamp == 10
    # through rosbags: compare decoded fields, not bytes
    _assert_same(_fields(msg, msg), _fields(msg, decoded))
    # through rclpy: the stored bytes give the original message back
    assert from_cdr(raw.data, msgtype) == msg


@pytest.mark.parametrize("make", MESSAGES, ids=lambda f: f.__name__.strip("_"))
def test_rosbags_serialised_message_reads_in_rclpy(make):
    msg = make()
    msgtype = type_name(msg)
    store = typestore()
    as_rosbags = store.deserialize_cdr(to_cdr(msg), msgtype)
    data = bytes(store.serialize_cdr(as_rosbags, msgtype))
    assert from_cdr(data, msgtype) == msg
