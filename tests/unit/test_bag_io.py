"""Bag I/O on the real recordings, on ROS 2 bags of both storages, and on broken input."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from gaitstab_ros.bag import BagError, BagReader, BagWriter, read_topic, typestore

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"
DEMO = REAL / "leg_tracker_demo_stationary.bag"
POSITIVE = REAL / "leg_tracker_positive_1_extracted.bag"

needs_real = pytest.mark.skipif(not DEMO.is_file(), reason="shared real recordings not present")


@needs_real
def test_ros1_demo_bag_has_1265_scans_of_512_beams():
    with BagReader(DEMO) as bag:
        assert bag.is_ros1
        topics = bag.topics()
        assert topics["/scan"].msgtype == "sensor_msgs/msg/LaserScan" and topics["/scan"].count == 1265
        n, stamps = 0, []
        for raw, scan in bag.decoded(["/scan"]):
            n += 1
            assert len(scan.ranges) == 512 and scan.header.frame_id == "laser"
            stamps.append(scan.header.stamp.sec + scan.header.stamp.nanosec * 1e-9)
    assert n == 1265
    assert np.isclose(scan.angle_min, -np.pi / 2, atol=1e-3) and np.isclose(scan.angle_max, np.pi / 2, atol=1e-2)
    rate = (n - 1) / (stamps[-1] - stamps[0])
    assert 9.0 < rate < 11.0  # about 10 Hz


@needs_real
def test_ros1_positive_bag_has_labelled_leg_positions():
    poses = read_topic(POSITIVE, "/leg_cluster_positions")
    scans = read_topic(POSITIVE, "/training_scan")
    assert len(poses) == len(scans) == 197
    assert scans[0][1].header.frame_id == "right_laser"
    assert any(len(m.poses) > 0 for _, m in poses)


@needs_real
def test_ros1_payload_converts_to_ros2_cdr_that_rclpy_reads():
    from gaitstab_ros.rostools.cdr import from_cdr

    with BagReader(DEMO) as bag:
        raw = next(bag.messages(["/scan"]))
    scan = from_cdr(raw.data, raw.msgtype)
    assert len(scan.ranges) == 512 and scan.header.frame_id == "laser"


@needs_real
def test_truncated_ros1_bag_gives_clear_error(tmp_path):
    cut = tmp_path / "cut.bag"
    data = DEMO.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        with BagReader(cut) as bag:
            for _ in bag.messages():
                pass
    assert "cut.bag" in str(err.value)
    assert "Traceback" not in str(err.value)


def _write_scans(path: Path, n: int = 200) -> None:
    ts = typestore()
    LaserScan, Header, Time = (ts.types[t] for t in
                               ("sensor_msgs/msg/LaserScan", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    rng = np.random.default_rng(0)
    with BagWriter(path) as w:
        for i in range(n):
            msg = LaserScan(header=Header(stamp=Time(sec=100 + i // 10, nanosec=(i % 10) * 100_000_000), frame_id="laser"),
                            angle_min=-1.0, angle_max=1.0, angle_increment=2.0 / 719, time_increment=0.0,
                            scan_time=0.1, range_min=0.05, range_max=5.0,
                            ranges=rng.uniform(0.1, 5.0, 720).astype(np.float32),
                            intensities=np.zeros(0, np.float32))
            w.write_msg("/scan", 100_000_000_000 + i * 100_000_000, msg)


def test_mcap_write_read_round_trip(tmp_path):
    _write_scans(tmp_path / "b")
    assert (tmp_path / "b" / "metadata.yaml").is_file()
    assert not any(p.name.endswith(".partial") for p in tmp_path.iterdir())
    with BagReader(tmp_path / "b") as bag:
        assert not bag.is_ros1
        assert bag.topics()["/scan"].count == 200
        msgs = list(bag.decoded(["/scan"]))
    assert len(msgs[0][1].ranges) == 720
    assert [r.timestamp for r, _ in msgs] == sorted(r.timestamp for r, _ in msgs)
    # the storage file itself is accepted too
    mcap = next((tmp_path / "b").glob("*.mcap"))
    with BagReader(mcap) as bag:
        assert bag.topics()["/scan"].count == 200


def test_sqlite3_bag_reads(tmp_path):
    store = typestore()
    String = store.types["std_msgs/msg/String"]
    with Writer(tmp_path / "sq", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for i in range(5):
            w.write(conn, i, bytes(store.serialize_cdr(String(data=f"m{i}"), "std_msgs/msg/String")))
    got = read_topic(tmp_path / "sq", "/chatter")
    assert [m.data for _, m in got] == [f"m{i}" for i in range(5)]


def test_truncated_mcap_gives_clear_error_naming_file(tmp_path):
    _write_scans(tmp_path / "b", n=500)
    mcap = next((tmp_path / "b").glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        with BagReader(tmp_path / "b") as bag:
            for _ in bag.messages():
                pass
    assert str(tmp_path / "b") in str(err.value)


def test_garbage_file_and_missing_path(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"this is not a bag" * 100)
    with pytest.raises(BagError, match="junk.bag"):
        BagReader(junk).open()
    with pytest.raises(BagError, match="no such file"):
        BagReader(tmp_path / "nothing").open()
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(BagError, match="metadata.yaml"):
        BagReader(tmp_path / "emptydir").open()


def test_unknown_type_and_missing_topic_are_named(tmp_path):
    with pytest.raises(BagError) as err:
        with BagWriter(tmp_path / "u") as w:
            w.add_topic("/weird", "nosuch_msgs/msg/Thing")
    assert "/weird" in str(err.value) and "nosuch_msgs/msg/Thing" in str(err.value)
    assert not (tmp_path / "u").exists()  # failed write leaves nothing that looks complete
    _write_scans(tmp_path / "b", n=3)
    with pytest.raises(BagError, match="/nope"):
        with BagReader(tmp_path / "b") as bag:
            list(bag.messages(["/nope"]))


def test_corrupt_payload_names_topic(tmp_path):
    with BagWriter(tmp_path / "c") as w:
        w.write("/scan", "sensor_msgs/msg/LaserScan", 1, b"\x00\x01\x00\x00garbage")
    with pytest.raises(BagError) as err:
        with BagReader(tmp_path / "c") as bag:
            list(bag.decoded())
    assert "/scan" in str(err.value) and "sensor_msgs/msg/LaserScan" in str(err.value)


def test_writer_exception_leaves_no_output(tmp_path):
    with pytest.raises(RuntimeError):
        with BagWriter(tmp_path / "x") as w:
            w.write("/scan", "sensor_msgs/msg/LaserScan", 1, b"\x00\x01\x00\x00")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_writer_refuses_to_overwrite_unless_asked(tmp_path):
    _write_scans(tmp_path / "b", n=2)
    with pytest.raises(BagError, match="exists"):
        BagWriter(tmp_path / "b").open()
    _write_scans_over = BagWriter(tmp_path / "b", overwrite=True)
    with _write_scans_over as w:
        w.write("/x", "std_msgs/msg/String", 1, bytes(typestore().serialize_cdr(
            typestore().types["std_msgs/msg/String"](data="a"), "std_msgs/msg/String")))
    with BagReader(tmp_path / "b") as bag:
        assert set(bag.topics()) == {"/x"}
