"""Parameters of the CoM estimator and pose detector nodes (one list each) and the builder that turns
validated values into a :class:`~gaitstab_ros.com.pipeline.ComPipeline`.

The node declares ``PARAMS`` with rclpy; ``gaitstab evaluate com`` loads ``config/com_estimator.yaml``
against the same list, so the node and the offline evaluation run the same configuration.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from gaitstab_ros.com.body_model import EllipsoidBodyModel
from gaitstab_ros.com.depth import DepthLookup
from gaitstab_ros.com.estimator import ComTracker, TrackerConfig
from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig
from gaitstab_ros.com.pipeline import ComPipeline
from gaitstab_ros.com.sync import StampMatcher
from gaitstab_ros.com.transforms import CameraExtrinsics
from gaitstab_ros.com.types import NS_PER_S
from gaitstab_ros.com.ukf import GATE_CHI2_2DOF_999, MODELS, UkfConfig
from gaitstab_ros.params import ParameterError, ParamSpec, load_params_file, validate_all

NODE_NAME = "com_estimator"
DETECTOR_NODE_NAME = "pose_detector"

PARAMS: list[ParamSpec] = [
    # -- frames and camera pose
    ParamSpec("base_frame", "base_link", "frame_id of com_state (the robot frame the estimate is in)"),
    ParamSpec("camera_position", [0.15, 0.0, 1.05], "camera optical centre in base_link (x, y, z)", length=3,
              minimum=-5.0, maximum=5.0, unit="m"),
    ParamSpec("camera_rpy", [0.0, -0.06, math.pi], "camera body frame (x along the optical axis) roll, pitch, "
              "yaw in base_link; yaw pi looks back at the user, positive pitch looks down", length=3,
              minimum=-2 * math.pi, maximum=2 * math.pi, unit="rad"),
    # -- pairing keypoints with depth
    ParamSpec("sync_tolerance", 0.015, "largest stamp difference between a keypoint frame and the depth image "
              "it is paired with", minimum=0.0, maximum=0.5, unit="s"),
    ParamSpec("sync_max_age", 0.5, "unpaired keypoint frames / depth images older than this are dropped",
              minimum=0.01, maximum=10.0, unit="s"),
    # -- detection
    ParamSpec("min_keypoint_confidence", 0.3, "keypoints below this detector confidence are not used",
              minimum=0.0, maximum=1.0),
    ParamSpec("min_torso_points", 2, "valid torso keypoints (neck, shoulders, hips) a frame needs",
              minimum=1, maximum=5),
    ParamSpec("depth_half_window", 2, "depth is read in a (2n+1)^2 window around a keypoint", minimum=0,
              maximum=10, unit="px"),
    ParamSpec("depth_min", 0.2, "depth readings nearer than this are holes", minimum=0.0, maximum=10.0, unit="m"),
    ParamSpec("depth_max", 4.0, "depth readings farther than this are holes", minimum=0.1, maximum=20.0, unit="m"),
    ParamSpec("depth_min_valid", 3, "fewer valid readings in the window and the keypoint has no depth",
              minimum=1, maximum=441),
    ParamSpec("depth_band", 0.08, "only readings this close to the window's near quartile count (body, not "
              "background)", minimum=0.005, maximum=2.0, unit="m"),
    ParamSpec("torso_min_height", 0.3, "torso points below this base_link height are dropped", minimum=-1.0,
              maximum=3.0, unit="m"),
    ParamSpec("torso_max_height", 2.2, "torso points above this base_link height are dropped", minimum=0.0,
              maximum=4.0, unit="m"),
    ParamSpec("max_vote_spread", 0.12, "CoM votes of single keypoints farther than this from their median "
              "are dropped", minimum=0.01, maximum=2.0, unit="m"),
    ParamSpec("com_roi_x", [-1.4, -0.2], "base_link x range where a CoM can be (votes outside came from the "
              "background)", length=2, minimum=-10.0, maximum=10.0, unit="m"),
    ParamSpec("com_roi_y", [-0.7, 0.7], "base_link y range where a CoM can be", length=2, minimum=-10.0,
              maximum=10.0, unit="m"),
    ParamSpec("com_depth_offset_upper", 0.071, "body model: neck/shoulder keypoint (front surface) to CoM, "
              "backwards (-x)", minimum=-0.5, maximum=0.5, unit="m"),
    ParamSpec("com_depth_offset_hips", 0.04, "body model: hip keypoint (front surface) to CoM, backwards (-x)",
              minimum=-0.5, maximum=0.5, unit="m"),
    ParamSpec("shoulder_half_width", 0.155, "body model: shoulder keypoint to the body's midline", minimum=0.0,
              maximum=0.5, unit="m"),
    ParamSpec("hip_half_width", 0.095, "body model: hip keypoint to the body's midline", minimum=0.0,
              maximum=0.5, unit="m"),
    ParamSpec("com_lateral_offset", 0.0, "body model: constant CoM shift to the user's left", minimum=-0.5,
              maximum=0.5, unit="m"),
    ParamSpec("com_trunk_fraction", 0.391, "body model: with both hip and neck/shoulder votes, the CoM is this "
              "fraction of the way from the hips' votes to the upper trunk's (a forward lean moves the shoulders "
              "far more than the CoM)", minimum=0.0, maximum=1.0),
    # -- UKF
    ParamSpec("motion_model", "paper", "UKF motion model: the paper's Eq. 1 or constant turn rate and "
              "velocity with heading", choices=MODELS),
    ParamSpec("sigma_v", 0.98, "process noise of the speed (SD reached in 1 s)", minimum=1e-4, maximum=20.0,
              unit="m/s"),
    ParamSpec("sigma_omega", 1.88, "process noise of the turn rate (SD reached in 1 s)", minimum=1e-4,
              maximum=50.0, unit="rad/s"),
    ParamSpec("position_noise", 0.3, "extra isotropic position process noise (SD reached in 1 s; 0 in the "
              "paper, whose Eq. 1 cannot move the CoM sideways)", minimum=0.0, maximum=5.0, unit="m"),
    ParamSpec("velocity_damping", 0.5, "decay rate of the speed, v' = exp(-rate dt) v (0 in the paper)",
              minimum=0.0, maximum=100.0, unit="1/s"),
    ParamSpec("obs_sigma", [0.03, 0.03], "observation noise SD of the detected CoM (x, y) (paper: 0.15, 0.20)", length=2,
              minimum=1e-4, maximum=5.0, unit="m"),
    ParamSpec("init_sigma_v", 0.5, "initial SD of the speed at a (re)start", minimum=1e-4, maximum=10.0,
              unit="m/s"),
    ParamSpec("init_sigma_omega", 1.0, "initial SD of the turn rate at a (re)start", minimum=1e-4,
              maximum=10.0, unit="rad/s"),
    ParamSpec("max_predict_step", 0.05, "predictions longer than this are split into sub-steps",
              minimum=0.001, maximum=1.0, unit="s"),
    # -- tracker logic
    ParamSpec("gate_chi2", GATE_CHI2_2DOF_999, "Mahalanobis gate: squared distance (chi-square, 2 dof) above "
              "which a detection is rejected", minimum=0.1, maximum=1e6),
    ParamSpec("max_consecutive_rejections", 10, "gated detections in a row before the track restarts at the "
              "newest", minimum=1, maximum=10000),
    ParamSpec("prediction_horizon", 1.0, "the UKF predicts through a camera gap up to this long after the last "
              "accepted detection (status OK, measured false); STALE beyond it (docs/com.md: error against gap "
              "length)", minimum=0.01, maximum=60.0, unit="s"),
    ParamSpec("max_measurement_delay", 0.5, "detections up to this much older than the newest data are "
              "fused where they belong; older ones are rejected", minimum=0.0, maximum=5.0, unit="s"),
    ParamSpec("time_jump_tolerance", 1.0, "time going backwards by more than this resets the estimator (must "
              "exceed max_measurement_delay)", minimum=0.01, maximum=3600.0, unit="s"),
    # -- diagnostics (node)
    ParamSpec("max_input_delay", 0.1, "an input (gait_state, depth image, body_keypoints) whose stamp is older than "
              "this on the node clock when it reaches the node is counted late on /diagnostics (dropped ones are "
              "counted from gaps in the stamps); more than 1 late or dropped per second: a WARN", minimum=0.001,
              maximum=60.0, unit="s"),
    ParamSpec("diagnostics_period", 1.0, "period of the /diagnostics status (inputs received, dropped, late; "
              "pipeline counters)", minimum=0.05, maximum=60.0, unit="s"),
]

from gaitstab_ros.extrinsics import COM_ESTIMATOR_PARAMS  # noqa: E402  (the node's /tf_static switch)

PARAMS += COM_ESTIMATOR_PARAMS

DETECTOR_PARAMS: list[ParamSpec] = [
    ParamSpec("static_image_mode", False, "run MediaPipe's person detector on every frame (slower) instead "
              "of tracking the previous frame's landmarks"),
    ParamSpec("min_detection_confidence", 0.5, "MediaPipe person detection threshold", minimum=0.0, maximum=1.0),
    ParamSpec("min_tracking_confidence", 0.5, "MediaPipe landmark tracking threshold (tracking mode)",
              minimum=0.0, maximum=1.0),
    ParamSpec("smooth_landmarks", True, "MediaPipe's temporal landmark filter (tracking mode)"),
    ParamSpec("publish_empty", True, "publish a BodyKeypoints with no keypoints when nobody is found (so "
              "downstream sees the camera is alive)"),
]


def defaults() -> dict[str, Any]:
    return validate_all(PARAMS, {})


def load(path: Path | str | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Validated com_estimator parameters from a params file (defaults if None), then ``overrides``."""
    values = defaults() if path is None else load_params_file(path, NODE_NAME, PARAMS)
    if overrides:
        values = validate_all(PARAMS, {**values, **overrides})
    check(values)
    return values


def _need(ok: bool, message: str) -> None:
    if not ok:
        raise ParameterError(message)


def check(v: dict[str, Any]) -> None:
    """Cross-parameter checks of validated com_estimator values (each range alone is checked by its spec);
    raises ParameterError naming the parameters. Run by :func:`build_pipeline` (so by the node at start-up),
    :func:`load` and ``gaitstab doctor``."""
    _need(v["depth_min"] < v["depth_max"], f"parameter 'depth_min' = {v['depth_min']} must be below 'depth_max' = "
          f"{v['depth_max']} (every depth reading would be a hole)")
    window = (2 * v["depth_half_window"] + 1) ** 2
    _need(v["depth_min_valid"] <= window, f"parameter 'depth_min_valid' = {v['depth_min_valid']} exceeds the "
          f"{window} readings of the depth window (depth_half_window = {v['depth_half_window']}): no keypoint "
          "would ever have a depth")
    _need(v["torso_min_height"] < v["torso_max_height"], f"parameter 'torso_min_height' = {v['torso_min_height']} "
          f"must be below 'torso_max_height' = {v['torso_max_height']} (every torso point would be dropped)")
    for name in ("com_roi_x", "com_roi_y"):
        lo, hi = v[name]
        _need(lo < hi, f"parameter '{name}' = {list(v[name])} must be [min, max] with min < max")
    _need(v["sync_tolerance"] < v["sync_max_age"], f"parameter 'sync_tolerance' = {v['sync_tolerance']} must be "
          f"below 'sync_max_age' = {v['sync_max_age']} (frames would be dropped before they could pair)")
    _need(v["time_jump_tolerance"] > v["max_measurement_delay"], f"parameter 'time_jump_tolerance' = "
          f"{v['time_jump_tolerance']} must exceed 'max_measurement_delay' = {v['max_measurement_delay']}")


def ukf_config(v: dict[str, Any]) -> UkfConfig:
    return UkfConfig(model=v["motion_model"], sigma_v=v["sigma_v"], sigma_omega=v["sigma_omega"],
                     position_noise=v["position_noise"], velocity_damping=v["velocity_damping"], obs_sigma=tuple(v["obs_sigma"]),
                     init_sigma_v=v["init_sigma_v"], init_sigma_omega=v["init_sigma_omega"],
                     max_step=v["max_predict_step"])


def tracker_config(v: dict[str, Any]) -> TrackerConfig:
    _need(v["time_jump_tolerance"] > v["max_measurement_delay"], f"parameter 'time_jump_tolerance' = "
          f"{v['time_jump_tolerance']} must exceed 'max_measurement_delay' = {v['max_measurement_delay']}")
    return TrackerConfig(gate_chi2=v["gate_chi2"], max_consecutive_rejections=v["max_consecutive_rejections"],
                         prediction_horizon=v["prediction_horizon"], max_measurement_delay=v["max_measurement_delay"],
                         time_jump_tolerance=v["time_jump_tolerance"])


def measurer(v: dict[str, Any]) -> ComMeasurer:
    lookup = DepthLookup(half_window=v["depth_half_window"], min_depth=v["depth_min"], max_depth=v["depth_max"],
                         min_valid=v["depth_min_valid"], band=v["depth_band"])
    cfg = MeasurementConfig(min_confidence=v["min_keypoint_confidence"], min_torso_points=v["min_torso_points"],
                            max_vote_spread=v["max_vote_spread"], roi_x=tuple(v["com_roi_x"]),
                            roi_y=tuple(v["com_roi_y"]), min_height=v["torso_min_height"],
                            max_height=v["torso_max_height"], lookup=lookup)
    ext = CameraExtrinsics(tuple(v["camera_position"]), tuple(v["camera_rpy"]))
    body = EllipsoidBodyModel(depth_offset_upper=v["com_depth_offset_upper"],
                              depth_offset_hips=v["com_depth_offset_hips"],
                              shoulder_half_width=v["shoulder_half_width"], hip_half_width=v["hip_half_width"],
                              lateral_offset=v["com_lateral_offset"], trunk_fraction=v["com_trunk_fraction"])
    return ComMeasurer(ext, body, cfg)


def build_pipeline(v: dict[str, Any] | None = None) -> ComPipeline:
    """A fresh pipeline from validated parameter values (defaults if None)."""
    v = defaults() if v is None else v
    check(v)
    matcher = StampMatcher(tolerance_ns=int(v["sync_tolerance"] * NS_PER_S),
                           max_age_ns=int(v["sync_max_age"] * NS_PER_S))
    return ComPipeline(measurer(v), ComTracker(ukf_config(v), tracker_config(v)), matcher)
