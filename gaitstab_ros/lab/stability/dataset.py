"""Dataset builder: the leg tracker and CoM estimator cores, run offline over simulated sessions.

For each bag the same code the nodes run (``gaitstab_ros.legs.tracker.LegTracker`` and
``gaitstab_ros.com.pipeline.ComPipeline``, configured from the same ``config/*.yaml``) processes the
sensor messages in bag order, and every scan stamp gives one row: the estimated features
[CoM x, y, left x, y, right x, y, phase] (as the paper: estimated inputs) with the ground-truth label,
phase, CoM and feet of that stamp (labels from ground truth). A frame is *valid* (in the predictor's
window) under the node's rules (``stability.alarm``): legs not LOST and seen by the laser within
``max_input_age``, CoM initialised; it is *com_ok* (answered) when the CoM is within the estimator's
prediction horizon. Results are cached per bag as ``.npz``
next to the bag (keyed by the code's config) so experiments do not redo the tracking.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from gaitstab_ros.bag import BagReader
from gaitstab_ros.com import config as com_config
from gaitstab_ros.extrinsics import quaternion_yaw
from gaitstab_ros.messages.camera import CameraInput, feed, stamp_ns
from gaitstab_ros.lab.legs.bagdata import find_bags, scan_from_msg
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.paths import config_dir
from gaitstab_ros.stability.alarm import MonitorConfig
from gaitstab_ros.stability.features import N_RAW, feature_vector
from gaitstab_ros.lab.stability.session_data import SessionData

SCAN, KEYPOINTS, DEPTH, DEPTH_INFO = "/scan", "/body_keypoints", "/camera/depth/image_raw", "/camera/depth/camera_info"
GT_GAIT, GT_COM, GT_MARGIN, GT_FEET = "/ground_truth/gait_state", "/ground_truth/com", "/ground_truth/margin", "/ground_truth/feet"
CAMERA_INPUTS = {KEYPOINTS: CameraInput.KEYPOINTS, DEPTH: CameraInput.DEPTH, DEPTH_INFO: CameraInput.CAMERA_INFO}
CACHE_VERSION = 2  # 2: CoM age feature, frames in camera gaps kept (issue 14)


def _body_dims(manifest_entry: dict | None) -> tuple[float, float, float]:
    """(foot length, foot width, CoM height) [m] of the simulated subject (from its manifest body)."""
    from gaitstab_ros.sim.profiles import Body

    body = Body(**manifest_entry["subject"]["body"]) if manifest_entry else Body(height=1.65, mass=70.0)
    return float(body.foot_length), float(body.foot_width), float(body.com_height)


def build_session(bag: Path, leg_cfg: LegTrackerConfig, com_values: dict, manifest_entry: dict | None = None,
                  seed: int = 0, max_input_age: float = MonitorConfig().max_input_age) -> SessionData:
    """Run both estimators over one simulated bag; one row per scan that has ground truth."""
    tracker = LegTracker(leg_cfg, np.random.default_rng(seed))
    pipeline = com_config.build_pipeline(com_values)
    rows: dict[int, tuple] = {}
    gt_gait, gt_com, gt_margin, gt_feet = {}, {}, {}, {}
    with BagReader(bag) as reader:
        topics = [t for t in (SCAN, KEYPOINTS, DEPTH, DEPTH_INFO, GT_GAIT, GT_COM, GT_MARGIN, GT_FEET)
                  if t in reader.topics()]
        for raw, msg in reader.decoded(topics):
            t = raw.topic
            if t == SCAN:
                key = stamp_ns(msg.header.stamp)
                est = tracker.step(scan_from_msg(msg))
                com = pipeline.estimate(key)
                rows[key] = (est, com)
            elif t in CAMERA_INPUTS:
                feed(pipeline, CAMERA_INPUTS[t], msg)  # a malformed message is counted (com_counters)
            elif t == GT_GAIT:
                gt_gait[stamp_ns(msg.header.stamp)] = msg
            elif t == GT_COM:
                gt_com[stamp_ns(msg.header.stamp)] = msg
            elif t == GT_MARGIN:
                gt_margin[stamp_ns(msg.header.stamp)] = msg
            elif t == GT_FEET:
                gt_feet[stamp_ns(msg.header.stamp)] = msg
    keys = sorted(set(rows) & set(gt_gait) & set(gt_com) & set(gt_margin) & set(gt_feet))
    if not keys:
        raise ValueError(f"{bag}: no scan has ground truth ({', '.join((GT_GAIT, GT_COM, GT_MARGIN, GT_FEET))})")
    n = len(keys)
    feats = np.full((n, N_RAW), np.nan)
    valid = np.zeros(n, bool)
    com_ok = np.zeros(n, bool)
    max_age_ns = int(round(max_input_age * 1e9))
    last_seen = None
    for i, k in enumerate(keys):
        est, com = rows[k]
        if est.status != TrackStatus.LOST and (est.left.visible or est.right.visible):
            last_seen = k
        feats[i] = feature_vector((com.x, com.y), est.left.position, est.right.position, int(est.phase),
                                  com.time_since_measurement)
        legs_ok = est.status != TrackStatus.LOST and last_seen is not None and k - last_seen <= max_age_ns
        valid[i] = legs_ok and bool(np.all(np.isfinite(feats[i])))
        com_ok[i] = valid[i] and int(com.status) == 0
    g = [gt_gait[k] for k in keys]
    c = [gt_com[k] for k in keys]
    f = [gt_feet[k] for k in keys]
    stamps = np.array(keys, np.int64)
    gt_com_xy = np.array([[m.x, m.y] for m in c], float)
    t = stamps * 1e-9
    vel = np.gradient(gt_com_xy, t, axis=0) if n > 1 else np.zeros_like(gt_com_xy)
    foot_length, foot_width, com_height = _body_dims(manifest_entry)
    subj = manifest_entry["subject"] if manifest_entry else {"subject_id": bag.name, "profile": "unknown"}
    return SessionData(
        subject=str(subj["subject_id"]), profile=str(subj["profile"]), stamps=stamps, features=feats, valid=valid, com_ok=com_ok,
        labels=np.array([int(round(gt_margin[k].point.y)) for k in keys], np.int64),
        gt_phase=np.array([int(m.phase) for m in g], np.int64), gt_com=gt_com_xy, gt_com_vel=vel,
        gt_legs=np.array([[m.left.x, m.left.y, m.right.x, m.right.y] for m in g], float),
        gt_feet=np.array([[m.poses[0].position.x, m.poses[0].position.y, m.poses[1].position.x,
                           m.poses[1].position.y] for m in f], float),
        gt_heading=np.array([[quaternion_yaw(m.poses[0].orientation), quaternion_yaw(m.poses[1].orientation)]
                             for m in f], float),
        gt_margin=np.array([gt_margin[k].point.x for k in keys], float),
        foot_length=foot_length, foot_width=foot_width, com_height=com_height,
        meta={"bag": str(bag), "com_counters": {k: int(v) for k, v in vars(pipeline.counters).items()
                                                 if isinstance(v, (int, np.integer))}})


def _config_key(leg_cfg: LegTrackerConfig, com_values: dict) -> str:
    from dataclasses import asdict

    legs = asdict(leg_cfg)
    legs.pop("extrinsics_from_tf_static", None)  # the node's /tf_static switch, not the tracker's: keys as before
    doc = json.dumps({"v": CACHE_VERSION, "legs": legs, "com": dict(com_values)}, sort_keys=True, default=str)
    return hashlib.sha256(doc.encode()).hexdigest()[:16]


def load_dataset(bag_dir: Path | str, leg_params: Path | None = None, com_params: Path | None = None,
                 cache: bool = True, progress: bool = True) -> list[SessionData]:
    """All sessions of a simulated dataset folder (with ``manifest.json``), estimated and labelled."""
    bag_dir = Path(bag_dir)
    leg_cfg = LegTrackerConfig.from_file(leg_params or config_dir() / "leg_tracker.yaml")
    com_values = com_config.load(com_params or config_dir() / "com_estimator.yaml")
    manifest = {}
    mpath = bag_dir / "manifest.json"
    if mpath.is_file():
        manifest = {e["bag"]: e for e in json.loads(mpath.read_text())["subjects"]}
    bags = find_bags(bag_dir)
    if not bags:
        raise FileNotFoundError(f"no bags under {bag_dir}")
    key = _config_key(leg_cfg, com_values)
    sessions = []
    it = bags
    if progress:
        from tqdm import tqdm

        it = tqdm(bags, desc="estimating sessions", file=sys.stderr, leave=False)
    for bag in it:
        cached = bag.parent / f".{bag.name}.features-{key}.npz"
        if cache and cached.is_file():
            sessions.append(SessionData.load(cached))
            continue
        s = build_session(bag, leg_cfg, com_values, manifest.get(bag.name))
        if cache:
            s.save(cached)
        sessions.append(s)
    return sessions
