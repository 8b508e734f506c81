"""Simulated bags: same seed same bags, different seeds differ, and every topic decodes in rclpy."""

import json

import numpy as np
import pytest

from gaitstab_ros.bag import BagReader
from gaitstab_ros.sim.dataset import MANIFEST, simulate_dataset
from gaitstab_ros.sim.profiles import make_subject
from gaitstab_ros.sim.session import (GT_COM, GT_FEET, GT_GAIT, GT_MARGIN, GT_TORSO, TOPIC_DEPTH, TOPIC_DEPTH_INFO,
                                      TOPIC_KEYPOINTS, TOPIC_SCAN, simulate_session)

EXPECTED_TYPES = {
    TOPIC_SCAN: "sensor_msgs/msg/LaserScan",
    TOPIC_DEPTH: "sensor_msgs/msg/Image",
    TOPIC_DEPTH_INFO: "sensor_msgs/msg/CameraInfo",
    "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
    TOPIC_KEYPOINTS: "gaitstab_msgs/msg/BodyKeypoints",
    "/ground_truth/rollator_pose": "geometry_msgs/msg/PoseStamped",
    GT_GAIT: "gaitstab_msgs/msg/GaitState",
    GT_COM: "gaitstab_msgs/msg/CenterOfMass",
    GT_MARGIN: "geometry_msgs/msg/PointStamped",
    GT_FEET: "geometry_msgs/msg/PoseArray",
    GT_TORSO: "geometry_msgs/msg/PointStamped",
}


def _messages(path):
    with BagReader(path) as bag:
        return [(m.topic, m.timestamp, m.data) for m in bag.messages()]


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("simbags")
    subj = make_subject("t", "stumbling", 1.6, 65.0)
    out = {}
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        simulate_session(subj, 3.0, seed, d / name)
        out[name] = d / name
    return out


def test_same_seed_same_bag_different_seed_differs(bags):
    a, b, c = (_messages(bags[k]) for k in "abc")
    assert a == b
    assert len(a) > 300
    scans_a = [m for m in a if m[0] == TOPIC_SCAN]
    scans_c = [m for m in c if m[0] == TOPIC_SCAN]
    assert [m[2] for m in scans_a] != [m[2] for m in scans_c]


def test_topics_types_and_rclpy_decoding(bags):
    pytest.importorskip("rclpy")
    from gaitstab_ros.rostools.cdr import from_cdr, message_class

    with BagReader(bags["a"]) as bag:
        topics = bag.topics()
        assert {t: i.msgtype for t, i in topics.items()} == EXPECTED_TYPES
        seen = set()
        for raw in bag.messages():
            if raw.topic in seen:
                continue
            seen.add(raw.topic)
            msg = from_cdr(raw.data, raw.msgtype)
            assert isinstance(msg, message_class(raw.msgtype))
            if hasattr(msg, "header"):  # bag time = header stamp
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == raw.timestamp
    assert seen == set(EXPECTED_TYPES)


def test_ground_truth_shares_the_scan_stamps(bags):
    with BagReader(bags["a"]) as bag:
        stamps = {}
        frames = {}
        for raw, msg in bag.decoded([TOPIC_SCAN, GT_GAIT, GT_COM, GT_MARGIN, GT_FEET]):
            stamps.setdefault(raw.topic, []).append(raw.timestamp)
            frames.setdefault(raw.topic, []).append(msg.header.frame_id)
        scan = stamps[TOPIC_SCAN]
        assert all(np.all(np.diff(v) > 0) for v in stamps.values())
        for t in (GT_GAIT, GT_COM, GT_MARGIN, GT_FEET):
            assert stamps[t] == scan
            assert set(frames[t]) == {"base_link"}
        assert set(frames[TOPIC_SCAN]) == {"laser"}
        assert scan[0] >= 1_700_000_000 * 10**9
        period = np.median(np.diff(scan)) * 1e-9
        assert period == pytest.approx(0.028, abs=0.001)


def test_dataset_manifest(tmp_path):
    subjects = [make_subject("A", "healthy"), make_subject("B", "lateral_sway")]
    man = simulate_dataset(subjects, 2.0, 1, tmp_path)
    disk = json.loads((tmp_path / MANIFEST).read_text())
    assert disk["seed"] == 1 and len(disk["subjects"]) == 2
    for s in disk["subjects"]:
        assert (tmp_path / s["bag"] / "metadata.yaml").is_file()
        assert s["label_counts"]["safe"] + s["label_counts"]["fall_risk"] == s["lrf_frames"]
        assert "detection" in s["subject"]
    assert man["totals"]["lrf_frames"] == sum(s["lrf_frames"] for s in disk["subjects"])
