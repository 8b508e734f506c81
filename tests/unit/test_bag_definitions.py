"""A bag recorded with an older definition of a gaitstab_msgs type is found before its raw CDR reaches a node."""

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from gaitstab_ros.bag import BagReader
from gaitstab_ros.paths import msg_dir

OLD_GAIT = """std_msgs/Header header
gaitstab_msgs/LegState left
gaitstab_msgs/LegState right
uint8 phase
float32[4] phase_probabilities
uint8 status
"""


def _bag(path, gait_def: str):
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg((msg_dir() / "LegState.msg").read_text(), "gaitstab_msgs/msg/LegState"))
    store.register(get_types_from_msg(gait_def, "gaitstab_msgs/msg/GaitState"))
    T = store.types
    leg = T["gaitstab_msgs/msg/LegState"](x=0.0, y=0.0, vx=0.0, vy=0.0, position_covariance=np.zeros(4), visible=True)
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="base_link")
    fields = dict(header=hdr, left=leg, right=leg, phase=0, phase_probabilities=np.full(4, 0.25, np.float32), status=0)
    if "session_id" in gait_def:
        fields["session_id"] = 7
    msg = T["gaitstab_msgs/msg/GaitState"](**fields)
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/gait_state", "gaitstab_msgs/msg/GaitState", typestore=store)
        w.write(conn, 1_000_000_000, store.serialize_cdr(msg, "gaitstab_msgs/msg/GaitState"))


def test_older_definition_is_reported(tmp_path):
    _bag(tmp_path / "old", OLD_GAIT)
    with BagReader(tmp_path / "old") as b:
        assert b.stale_definitions() == ["/gait_state (gaitstab_msgs/msg/GaitState)"]
        _, msg = next(b.decoded(["/gait_state"]))  # still readable offline with its own definition
        assert not hasattr(msg, "session_id")


def test_current_definition_passes(tmp_path):
    _bag(tmp_path / "new", (msg_dir() / "GaitState.msg").read_text())
    with BagReader(tmp_path / "new") as b:
        assert b.stale_definitions() == []
        assert next(b.decoded(["/gait_state"]))[1].session_id == 7
