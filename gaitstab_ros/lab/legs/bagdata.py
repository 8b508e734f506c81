"""Bags -> leg-tracker core types, for the offline tools (evaluation, benchmark, real-scan checks).

Scans are decoded by :func:`gaitstab_ros.messages.laser.scan_from_msg`, the function the node uses too
(rosbags' message objects have the same fields as rclpy's).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from gaitstab_ros.bag import BagReader
from gaitstab_ros.extrinsics import quaternion_yaw
from gaitstab_ros.lab.legs.metrics import Truth
from gaitstab_ros.messages.laser import scan_from_msg
from gaitstab_ros.stamps import stamp_ns, stamp_seconds
from gaitstab_ros.types import LaserScanData

SCAN_TOPIC = "/scan"
TRUTH_TOPIC = "/ground_truth/gait_state"
OTHERS_TOPICS = ("/ground_truth/people", "/ground_truth/furniture")  # the simulator's busy scene


def read_scans(path: Path | str, topic: str = SCAN_TOPIC) -> Iterator[tuple[int, LaserScanData]]:
    """(header stamp [ns], scan) for every scan on ``topic``, in bag order."""
    with BagReader(path) as bag:
        for _, msg in bag.decoded([topic]):
            yield stamp_ns(msg.header.stamp), scan_from_msg(msg)


@dataclass(frozen=True)
class SimRun:
    """One simulated bag: scans and the ground truth of the same stamps (frame by frame)."""

    path: Path
    scans: list[LaserScanData]
    truth: Truth
    laser_pose: tuple[float, float, float] | None  # (x, y, yaw) of the laser in base_link (/tf_static or manifest)


def read_sim_bag(path: Path | str, scan_topic: str = SCAN_TOPIC, truth_topic: str = TRUTH_TOPIC) -> SimRun:
    """Scans with their ground truth (matched by header stamp; scans without truth are dropped)."""
    path = Path(path)
    scans: dict[int, LaserScanData] = {}
    truth: dict[int, Any] = {}
    frame = None
    tf: dict[str, tuple[str, float, float, float]] = {}
    others: dict[str, dict[int, np.ndarray]] = {}
    with BagReader(path) as bag:
        topics = [t for t in (scan_topic, truth_topic, "/tf_static", *OTHERS_TOPICS) if t in bag.topics()]
        for raw, msg in bag.decoded(topics):
            if raw.topic in OTHERS_TOPICS:
                others.setdefault(raw.topic, {})[stamp_ns(msg.header.stamp)] = np.array(
                    [[q.position.x, q.position.y] for q in msg.poses], float).reshape(-1, 2)
            elif raw.topic == scan_topic:
                s = scan_from_msg(msg)
                scans[stamp_ns(msg.header.stamp)] = s
                frame = s.frame_id
            elif raw.topic == truth_topic:
                truth[stamp_ns(msg.header.stamp)] = msg
            else:
                for t in msg.transforms:
                    tr = t.transform
                    tf[t.child_frame_id] = (t.header.frame_id, tr.translation.x, tr.translation.y,
                                            quaternion_yaw(tr.rotation))
    keys = sorted(set(scans) & set(truth))
    g = [truth[k] for k in keys]
    tr_ = Truth(stamp=np.array([k * 1e-9 for k in keys]),
                left=np.array([[m.left.x, m.left.y] for m in g], float).reshape(-1, 2),
                right=np.array([[m.right.x, m.right.y] for m in g], float).reshape(-1, 2),
                left_visible=np.array([bool(m.left.visible) for m in g]),
                right_visible=np.array([bool(m.right.visible) for m in g]),
                phase=np.array([int(m.phase) for m in g], int),
                others=_others_per_frame(others, keys))
    pose = None
    if frame is not None and frame in tf and tf[frame][0] == "base_link":
        pose = tf[frame][1:]
    if pose is None:
        pose = _manifest_laser_pose(path)
    return SimRun(path, [scans[k] for k in keys], tr_, pose)


def _others_per_frame(others: dict[str, dict[int, np.ndarray]], keys: list[int]) -> np.ndarray | None:
    """Other objects' legs (T, K, 2) for the frames ``keys`` (all topics side by side), None if the bag has none."""
    if not others:
        return None
    parts = []
    for topic in OTHERS_TOPICS:
        per = others.get(topic)
        if per:
            k = max(len(v) for v in per.values())
            parts.append(np.stack([per.get(t, np.full((k, 2), np.nan)) for t in keys]).reshape(len(keys), k, 2))
    return np.concatenate(parts, axis=1) if parts else None


def _manifest_laser_pose(bag: Path) -> tuple[float, float, float] | None:
    """The laser mount (x, y, yaw) from the simulator's ``manifest.json`` beside the bag, if there is one."""
    import json

    f = bag.parent / "manifest.json"
    try:
        laser = json.loads(f.read_text())["sensors"]["rollator"]["laser"]
        return float(laser["x"]), float(laser["y"]), float(laser["yaw"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def find_bags(root: Path | str) -> list[Path]:
    """ROS 2 bag directories (holding metadata.yaml) under ``root`` (or ``root`` itself), sorted."""
    root = Path(root)
    if (root / "metadata.yaml").is_file():
        return [root]
    return sorted(p.parent for p in root.rglob("metadata.yaml"))
