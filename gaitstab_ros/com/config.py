"""Parameters of the CoM estimator and pose detector nodes (one list each), the rules between them, the typed
configs generated from them and the one factory that turns a config into a
:class:`~gaitstab_ros.com.pipeline.ComPipeline`.

The node declares ``PARAMS`` with rclpy (:class:`ComEstimatorConfig`); ``gaitstab evaluate com`` loads
``config/com_estimator.yaml`` against the same list (:func:`load`: the config's values by name), so the node and the
offline evaluation run the same configuration. :func:`build_pipeline` is the only place that maps the
parameters to the core's objects: every core field is named as the parameter that sets it (``UkfConfig.sigma_v``,
``TrackerConfig.gate_chi2``, ``DepthLookup.depth_min``, ``EllipsoidBodyModel.com_trunk_fraction``) and takes
its value by that name; a field without a parameter keeps the core's default.
"""

from __future__ import annotations

import dataclasses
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
from gaitstab_ros.params import Check, Config, ParamSpec, below, config_class, cross_check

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


# -- rules between parameters (each range alone is its spec's) ------------------------------------------------
_depth_range = below("depth_min", "depth_max", "every depth reading would be a hole")


@cross_check("depth_min_valid", "depth_half_window")
def _depth_window(v) -> str | None:
    window = (2 * v.depth_half_window + 1) ** 2
    if not v.depth_min_valid <= window:
        return (f"parameter 'depth_min_valid' = {v.depth_min_valid} exceeds the {window} readings of the depth window "
                f"(depth_half_window = {v.depth_half_window}): no keypoint would ever have a depth")
    return None


_torso_band = below("torso_min_height", "torso_max_height", "every torso point would be dropped")


def _interval(name: str):
    @cross_check(name)
    def ordered(v) -> str | None:
        lo, hi = getattr(v, name)
        return None if lo < hi else f"parameter '{name}' = {list(getattr(v, name))} must be [min, max] with min < max"
    return ordered


_sync = below("sync_tolerance", "sync_max_age", "frames would be dropped before they could pair")


@cross_check("time_jump_tolerance", "max_measurement_delay")
def _time_jump(v) -> str | None:
    if not v.time_jump_tolerance > v.max_measurement_delay:
        return (f"parameter 'time_jump_tolerance' = {v.time_jump_tolerance} must exceed 'max_measurement_delay' = "
                f"{v.max_measurement_delay}")
    return None


CHECKS: list[Check] = [_depth_range, _depth_window, _torso_band, _interval("com_roi_x"), _interval("com_roi_y"),
                       _sync, _time_jump]


@config_class(PARAMS, checks=CHECKS, node=NODE_NAME)
class ComEstimatorConfig(Config):
    """Every ``com_estimator`` parameter (one field per spec of ``PARAMS``; arrays are tuples), validated by its
    spec and by ``CHECKS`` whenever one is made; :func:`build_pipeline` turns it into the pipeline."""


@config_class(DETECTOR_PARAMS, node=DETECTOR_NODE_NAME)
class PoseDetectorConfig(Config):
    """Every ``pose_detector`` parameter."""


# -- the values API of the offline tools (dicts by parameter name, validated by the config) ---------------------
def defaults() -> dict[str, Any]:
    """Every com_estimator parameter at its default, by name."""
    return ComEstimatorConfig.defaults().as_dict()


def load(path: Path | str | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Validated com_estimator parameters from a params file (defaults if None), then ``overrides``: the values of
    :meth:`ComEstimatorConfig.from_file` by name (specs and cross-checks passed)."""
    cfg = ComEstimatorConfig.from_values(overrides or {}) if path is None else ComEstimatorConfig.from_file(path, overrides)
    return cfg.as_dict()


def check(v: dict[str, Any] | ComEstimatorConfig) -> ComEstimatorConfig:
    """Validated com_estimator values (a mapping: defaults for missing ones) as a config; ParameterError naming
    the parameters for a value out of its range or a broken rule of ``CHECKS``. Run by :func:`build_pipeline` (so
    by the node at start-up), :func:`load` and ``gaitstab doctor``."""
    return v if isinstance(v, ComEstimatorConfig) else ComEstimatorConfig.from_values(v)


# -- the one factory: parameters -> the core's objects ---------------------------------------------------------
def _core(cls: type, cfg: ComEstimatorConfig, **given: Any) -> Any:
    """``cls`` (a core dataclass) with each field from the parameter of its name; fields without a parameter
    keep the core's default, ``given`` ones are passed as they are."""
    names = set(cfg.names())
    kwargs = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cls)
              if f.init and f.name in names and f.name not in given}
    return cls(**kwargs, **given)


def build_pipeline(v: dict[str, Any] | ComEstimatorConfig | None = None) -> ComPipeline:
    """A fresh pipeline from a config or validated parameter values (defaults if None): the one place that
    maps the parameters to the core's objects (UKF, tracker logic, depth lookup, body model, measurement,
    camera pose, pairing)."""
    cfg = ComEstimatorConfig.defaults() if v is None else check(v)
    lookup = _core(DepthLookup, cfg)
    measurer = ComMeasurer(CameraExtrinsics(cfg.camera_position, cfg.camera_rpy), _core(EllipsoidBodyModel, cfg),
                           _core(MeasurementConfig, cfg, lookup=lookup))
    tracker = ComTracker(_core(UkfConfig, cfg), _core(TrackerConfig, cfg))
    matcher = StampMatcher(tolerance_ns=int(cfg.sync_tolerance * NS_PER_S), max_age_ns=int(cfg.sync_max_age * NS_PER_S))
    return ComPipeline(measurer, tracker, matcher)
