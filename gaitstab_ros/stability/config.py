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
    ParamSpec("min_on_frames", 1, "consecutive frames at or above on_threshold before the alarm turns on "
              "(a debounce against one-frame spikes)", minimum=1, maximum=100),
    ParamSpec("warmup_frames", 40, "good consecutive frames in the window before SAFE/FALL_RISK is decided "
              "(UNKNOWN | WARMING_UP until then)", minimum=1, maximum=10000),
    ParamSpec("max_input_age", 0.25, "gait_state or com_state older than this on the node clock is stale",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("pair_timeout", 0.1, "a gait_state whose com_state has not come this much later (data time) is "
              "decided UNKNOWN | COM_STALE", minimum=0.001, maximum=5.0, unit="s"),
    ParamSpec("max_com_age", 1.0, "com_state whose time_since_measurement exceeds this is beyond the "
              "prediction horizon: UNKNOWN | COM_STALE, the window kept (at most com_estimator's "
              "prediction_horizon, and at most the CoM-age feature's cap of 1 s the model knows)", minimum=0.0,
              maximum=1.0, unit="s"),
    ParamSpec("alarm_beyond_horizon", False, "while the CoM is beyond the horizon, still publish FALL_RISK when "
              "the window's alarm is on (never SAFE); off: UNKNOWN (docs/results.md, legs-only decision)"),
    ParamSpec("max_clock_skew", 0.1, "input stamps ahead of the node clock by more than this are not trusted: "
              "UNKNOWN | CLOCK_AHEAD", minimum=0.0, maximum=10.0, unit="s"),
    ParamSpec("heartbeat_period", 0.1, "longest silence on fall_risk: when nothing was decided for this long, an "
              "UNKNOWN heartbeat is published (checked four times per period; must be below deadline / 1.25)",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("deadline", 0.2, "QoS deadline offered on fall_risk: a controller is told when it is missed",
              minimum=0.01, maximum=10.0, unit="s"),
    ParamSpec("diagnostics_period", 1.0, "period of the diagnostics message", minimum=0.1, maximum=60.0, unit="s"),
    ParamSpec("frame_id", "base_link", "frame of the published fall_risk"),
    ParamSpec("publish_markers", True, "publish visualization_msgs/MarkerArray on markers (legs, estimated BoS, "
              "CoM, alarm colour) for RViz / Foxglove"),
]


HEARTBEAT_CHECKS_PER_PERIOD = 4  # the node's heartbeat timer runs this many times per heartbeat_period


def monitor_config(values: dict) -> MonitorConfig:
    """The monitor's configuration from validated parameters; cross-parameter checks raise ParameterError
    (on_threshold >= off_threshold, heartbeat_period within max_input_age and the deadline, pair_timeout below
    max_input_age). Run by the node at start-up and by ``gaitstab doctor``."""
    from gaitstab_ros.params import ParameterError

    cfg = MonitorConfig(on_threshold=values["on_threshold"], off_threshold=values["off_threshold"],
                        min_off_frames=values["min_off_frames"], min_on_frames=values["min_on_frames"],
                        warmup_frames=values["warmup_frames"],
                        max_input_age=values["max_input_age"], pair_timeout=values["pair_timeout"],
                        max_com_age=values["max_com_age"], alarm_beyond_horizon=values["alarm_beyond_horizon"],
                        max_clock_skew=values["max_clock_skew"], heartbeat_period=values["heartbeat_period"])
    try:
        cfg.check()
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if not values["pair_timeout"] < values["max_input_age"]:
        raise ParameterError(f"parameter 'pair_timeout' = {values['pair_timeout']} must be below 'max_input_age' = "
                             f"{values['max_input_age']} (a gait_state waiting that long for its com_state would be "
                             "stale when decided)")
    worst_silence = values["heartbeat_period"] * (1 + 1 / HEARTBEAT_CHECKS_PER_PERIOD)
    if worst_silence >= values["deadline"]:
        raise ParameterError(f"heartbeat_period {values['heartbeat_period']} s can leave {worst_silence:.3f} s of "
                             f"silence, not inside deadline {values['deadline']} s: lower heartbeat_period")
    return cfg
