"""Bags whose custom message types are defined in the bag itself (ROS 1 connection headers, ROS 2 mcap schemas and
sqlite3 message_definitions) are read by the project's reader; broken definitions give a BagError naming them."""

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from gaitstab_ros.bag import BagError, BagReader, read_topic, typestore
from gaitstab_ros.bag.reader import _unresolved_types
from gaitstab_ros.paths import msg_dir

PERSON = "string name\ngeometry_msgs/Point position\nfloat64 reliability\n"
PERSON_ARRAY = "std_msgs/Header header\npeople_msgs/Person[] people\n"
PEOPLE = [("alice", (1.5, -0.25, 0.0), 0.9), ("bob", (2.75, 0.5, 0.125), 0.375)]


def _store(ros1: bool):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(PERSON, "people_msgs/msg/Person"))
    store.register(get_types_from_msg(PERSON_ARRAY, "people_msgs/msg/PersonArray"))
    return store


def _arrays(store, ros1: bool, n: int = 3):
    T = store.types
    out = []
    for i in range(n):
        hdr = dict(stamp=T["builtin_interfaces/msg/Time"](sec=10 + i, nanosec=250_000_000), frame_id="laser")
        if ros1:
            hdr["seq"] = 40 + i
        people = [T["people_msgs/msg/Person"](name=name, position=T["geometry_msgs/msg/Point"](
                  x=x + i, y=y, z=z), reliability=rel) for name, (x, y, z), rel in PEOPLE[: 1 + i % 2]]
        out.append(((10 + i) * 1_000_000_000 + 250_000_000,
                    T["people_msgs/msg/PersonArray"](header=T["std_msgs/msg/Header"](**hdr), people=people)))
    return out


def _ros1_bag(path: Path) -> Path:
    store = _store(ros1=True)
    Point = store.types["geometry_msgs/msg/Point"]
    with Writer1(path) as w:
        people = w.add_connection("/people", "people_msgs/msg/PersonArray", typestore=store)
        point = w.add_connection("/point", "geometry_msgs/msg/Point", typestore=store)
        for t, msg in _arrays(store, ros1=True):
            w.write(people, t, store.serialize_ros1(msg, "people_msgs/msg/PersonArray"))
            w.write(point, t, store.serialize_ros1(Point(x=1.0, y=2.0, z=3.0), "geometry_msgs/msg/Point"))
    return path


def _ros2_bag(path: Path, plugin) -> Path:
    store = _store(ros1=False)
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        conn = w.add_connection("/people", "people_msgs/msg/PersonArray", typestore=store)
        for t, msg in _arrays(store, ros1=False):
            w.write(conn, t, store.serialize_cdr(msg, "people_msgs/msg/PersonArray"))
    return path


def _check_people(got):
    assert len(got) == 3
    for i, (t, msg) in enumerate(got):
        assert t == (10 + i) * 1_000_000_000 + 250_000_000
        assert msg.header.frame_id == "laser"
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (10 + i, 250_000_000)
        assert not hasattr(msg.header, "seq")  # ROS 1 headers become ROS 2 headers
        want = PEOPLE[: 1 + i % 2]
        assert [p.name for p in msg.people] == [w[0] for w in want]
        for p, (_, (x, y, z), rel) in zip(msg.people, want):
            np.testing.assert_allclose([p.position.x, p.position.y, p.position.z], [x + i, y, z], atol=1e-12)
            assert p.reliability == pytest.approx(rel, abs=1e-12)


def test_ros1_bag_with_its_own_types_decodes(tmp_path):
    bag = _ros1_bag(tmp_path / "people.bag")
    with BagReader(bag) as b:
        assert b.is_ros1
        assert b.topics()["/people"].msgtype == "people_msgs/msg/PersonArray"
        got = [(raw.timestamp, msg) for raw, msg in b.decoded(["/people"])]
        # known types keep the project's (Jazzy) definitions, not the bag's ROS 1 ones
        assert b.store.fielddefs["std_msgs/msg/Header"] == typestore().fielddefs["std_msgs/msg/Header"]
        text, _ = b.msgdef("/people")
        assert "people_msgs/Person[] people" in text
        _, point = next(b.decoded(["/point"]))
    _check_people(got)
    assert (point.x, point.y, point.z) == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("plugin", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_ros2_bag_with_its_own_types_decodes(tmp_path, plugin):
    bag = _ros2_bag(tmp_path / "people", plugin)
    _check_people(read_topic(bag, "/people"))
    with BagReader(bag) as b:
        assert b.stale_definitions() == []


def test_project_definition_wins_for_gaitstab_types_in_ros1_bags(tmp_path):
    """A ROS 1 bag carrying another definition of a gaitstab_msgs type does not replace the project's."""
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg((msg_dir() / "LegState.msg").read_text(), "gaitstab_msgs/msg/LegState"))
    store.register(get_types_from_msg("gaitstab_msgs/LegState left\nuint8 status\n", "gaitstab_msgs/msg/GaitState"))
    store.register(get_types_from_msg(PERSON, "people_msgs/msg/Person"))
    with Writer1(tmp_path / "g.bag") as w:
        w.add_connection("/gait_state", "gaitstab_msgs/msg/GaitState", typestore=store)
        w.add_connection("/person", "people_msgs/msg/Person", typestore=store)
    with BagReader(tmp_path / "g.bag") as b:
        ours = typestore().fielddefs
        assert b.store.fielddefs["gaitstab_msgs/msg/GaitState"] == ours["gaitstab_msgs/msg/GaitState"]
        assert "people_msgs/msg/Person" in b.store.fielddefs


@pytest.mark.parametrize("ros1", [True, False])
def test_unparseable_definition_is_a_bag_error_naming_it(tmp_path, ros1):
    bad = "string name\nint32 x\n$$$ nonsense\n"
    if ros1:
        path = tmp_path / "bad.bag"
        with Writer1(path) as w:
            conn = w.add_connection("/person", "people_msgs/msg/Person", msgdef=bad, md5sum="0" * 32)
            w.write(conn, 1, b"\0" * 8)
    else:
        path = tmp_path / "bad"
        with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conn = w.add_connection("/person", "people_msgs/msg/Person", msgdef=bad, rihs01="RIHS01_" + "0" * 64)
            w.write(conn, 1, b"\0" * 12)
    with pytest.raises(BagError) as err:
        with BagReader(path) as b:
            list(b.decoded())
    text = str(err.value)
    assert "people_msgs/msg/Person" in text and "cannot be parsed" in text and "/person" in text
    assert "Traceback" not in text and "\n" not in text


def test_definition_using_an_undefined_type_is_named(tmp_path):
    with Writer1(tmp_path / "u.bag") as w:
        conn = w.add_connection("/person", "people_msgs/msg/Person", msgdef="flaot64 x\n", md5sum="0" * 32)
        w.write(conn, 1, b"\0" * 8)
    with pytest.raises(BagError, match=r"people_msgs/msg/flaot64.*neither the bag nor"):
        BagReader(tmp_path / "u.bag").open()


def test_unresolved_types_follows_nested_arrays():
    store = _store(ros1=False)
    assert _unresolved_types(store, ["people_msgs/msg/PersonArray"]) == {}
    store.register(get_types_from_msg("people_msgs/Missing[3] m\n", "people_msgs/msg/Holder"))
    assert _unresolved_types(store, ["people_msgs/msg/Holder", "std_msgs/msg/Header"]) == {
        "people_msgs/msg/Holder": "people_msgs/msg/Missing"}
