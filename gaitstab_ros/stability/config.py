"""Parameters of the stability predictor node (``stability_predictor``), shared with offline tools."""

from __future__ import annotations

from gaitstab_ros.params import ParamSpec
from gaitstab_ros.stability.alarm import MonitorConfig

NODE_NAME = "stability_predictor"
DEFAULT_MODEL = "stability_fc_lstm.json"

PARAMS: list[ParamSpec] = [
    ParamSpec("model_file", DEFAULT_MODEL, "model card (JSON) of the shipped bundle; a relative path is taken "
              "from the project's models/ folder"),
    ParamSpec("inference", "windowed", "windowed: the network on the last T frames at each frame (exactly the "
              "trained model; all open windows advanced together in numpy); windowed_torch: the same, re-running "
              "torch's LSTM over the window each frame (reference, slower); streaming: carry the LSTM state "
              "(differs from the trained model, see docs/performance.md)",
              choices=("windowed", "windowed_torch", "streaming")),
    ParamSpec("threads", 1, "BLAS / torch intra-op threads for inference", minimum=1, maximum=16),
    ParamSpec("on_threshold", 0.5, "P(Fall Risk) at or above which the alarm turns on", minimum=0.0, maximum=1.0),
    ParamSpec("off_threshold", 0.4, "P(Fall Risk) below which frames count towards turning the alarm off",
              minimum=0.0, maximum=1.0),
    ParamSpec("min_off_frames", 8, "consecutive frames below off_threshold before the alarm turns off",
              minimum=1, maximum=1000),
    ParamSpec("warmup_frames", 40, "good consecutive frames in the window before SAFE/FALL_RISK is decided "
              "(UNKNOWN | WARMING_UP until then)", minimum=1, maximum=10000),
    ParamSpec("max_input_age", 0.25, "gait_state or com_state older than this on the node clock is stale",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("pair_timeout", 0.1, "a gait_state whose com_state has not come this much later (data time) is "
              "decided UNKNOWN | COM_STALE", minimum=0.001, maximum=5.0, unit="s"),
    ParamSpec("heartbeat_period", 0.1, "period of the check that publishes UNKNOWN when the inputs stop",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("deadline", 0.2, "QoS deadline offered on fall_risk: a controller is told when it is missed",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("diagnostics_period", 1.0, "period of the diagnostics message", minimum=0.1, maximum=60.0, unit="s"),
    ParamSpec("frame_id", "base_link", "frame of the published fall_risk"),
    ParamSpec("publish_markers", True, "publish visualization_msgs/MarkerArray on markers (legs, estimated BoS, "
              "CoM, alarm colour) for RViz / Foxglove"),
]


def monitor_config(values: dict) -> MonitorConfig:
    if values["off_threshold"] > values["on_threshold"]:
        from gaitstab_ros.params import ParameterError

        raise ParameterError("off_threshold must not exceed on_threshold")
    return MonitorConfig(on_threshold=values["on_threshold"], off_threshold=values["off_threshold"],
                         min_off_frames=values["min_off_frames"], warmup_frames=values["warmup_frames"],
                         max_input_age=values["max_input_age"], pair_timeout=values["pair_timeout"])
