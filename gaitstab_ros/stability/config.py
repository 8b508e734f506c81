"""Parameters of the stability predictor node (``stability_predictor``), shared with offline tools.

``PARAMS`` is the node's spec list (``config/stability_predictor.yaml``), ``CHECKS`` the rules between its
parameters; both generate the typed configs: :class:`StabilityConfig` (every parameter: the node, ``gaitstab
doctor``) and :class:`MonitorConfig` (the decision rules' part, ``MONITOR_PARAMS``: what
:class:`~gaitstab_ros.stability.alarm.FallRiskMonitor` and the offline event metrics take; it runs the checks over
its own fields). The alarm's threshold and hysteresis (``RUNTIME_PARAMS``: on_threshold, off_threshold,
min_off_frames, min_on_frames, evidence_level, evidence_threshold) may be set while the node runs (``ros2 param set``), validated by the same specs
and checks; every other parameter is read-only.
"""

from __future__ import annotations

from gaitstab_ros.params import Check, Config, ParamSpec, below, config_class, cross_check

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
    # the alarm: settable at run time (read_only=False), the rest of the monitor's rules are not
    ParamSpec("on_threshold", 0.5, "P(Fall Risk) at or above which the alarm turns on", minimum=0.0, maximum=1.0,
              read_only=False),
    ParamSpec("off_threshold", 0.4, "P(Fall Risk) below which frames count towards turning the alarm off",
              minimum=0.0, maximum=1.0, read_only=False),
    ParamSpec("min_off_frames", 8, "consecutive frames below off_threshold before the alarm turns off",
              minimum=1, maximum=1000, read_only=False),
    ParamSpec("min_on_frames", 1, "consecutive frames at or above on_threshold before the alarm turns on "
              "(a debounce against one-frame spikes)", minimum=1, maximum=100, read_only=False),
    ParamSpec("evidence_level", 0.5, "P(Fall Risk) over which frames add evidence towards the alarm (the "
              "log-odds above its log-odds; frames below it take evidence away, down to none)", minimum=0.01,
              maximum=0.99, read_only=False),
    ParamSpec("evidence_threshold", 0.0, "accumulated evidence (log-odds) at which the alarm also turns on: "
              "several moderate peaks in a row, as the steps of a freeze; 0: off", minimum=0.0, maximum=100.0,
              read_only=False),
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

_MONITOR_NAMES = ("on_threshold", "off_threshold", "min_off_frames", "min_on_frames", "evidence_level",
                  "evidence_threshold", "warmup_frames",
                  "max_input_age", "pair_timeout", "max_com_age", "alarm_beyond_horizon", "max_clock_skew",
                  "heartbeat_period")
MONITOR_PARAMS: list[ParamSpec] = [s for s in PARAMS if s.name in _MONITOR_NAMES]  # the monitor's part
RUNTIME_PARAMS: tuple[str, ...] = tuple(s.name for s in PARAMS if not s.read_only)  # settable while running


# -- rules between parameters (each range alone is its spec's) ------------------------------------------------
@cross_check("off_threshold", "on_threshold")
def _off_below_on(v) -> str | None:
    if not v.off_threshold <= v.on_threshold:
        return (f"parameter 'off_threshold' = {v.off_threshold} exceeds 'on_threshold' = {v.on_threshold}: need "
                "off_threshold <= on_threshold (an alarm could never hold)")
    return None


@cross_check("heartbeat_period", "max_input_age")
def _heartbeat_within_age(v) -> str | None:
    if v.heartbeat_period > v.max_input_age:
        return (f"parameter 'heartbeat_period' = {v.heartbeat_period} must not exceed 'max_input_age' = "
                f"{v.max_input_age} (the inputs would be stale before a heartbeat says so)")
    return None


_pairing_within_age = below("pair_timeout", "max_input_age",
                            "a gait_state waiting that long for its com_state would be stale when decided")


@cross_check("heartbeat_period", "deadline")
def _heartbeat_within_deadline(v) -> str | None:
    worst_silence = v.heartbeat_period * (1 + 1 / HEARTBEAT_CHECKS_PER_PERIOD)
    if worst_silence >= v.deadline:
        return (f"heartbeat_period {v.heartbeat_period} s can leave {worst_silence:.3f} s of silence, not inside "
                f"deadline {v.deadline} s: lower heartbeat_period")
    return None


CHECKS: list[Check] = [_off_below_on, _heartbeat_within_age, _pairing_within_age, _heartbeat_within_deadline]


@config_class(MONITOR_PARAMS, checks=CHECKS)
class MonitorConfig(Config):
    """The fall-risk monitor's rules (:mod:`gaitstab_ros.stability.alarm`): the ``MONITOR_PARAMS`` fields of the
    node's parameters, with their defaults, validated by their specs and the ``CHECKS`` over them whenever one is
    made."""


@config_class(PARAMS, checks=CHECKS, node=NODE_NAME)
class StabilityConfig(Config):
    """Every ``stability_predictor`` parameter, validated by its spec and all of ``CHECKS``."""

    @property
    def monitor(self) -> MonitorConfig:
        """The monitor's part."""
        return MonitorConfig.from_config(self)


def monitor_config(values) -> MonitorConfig:
    """The monitor's configuration from the node's parameter values (a mapping, defaults for missing ones, or a
    :class:`StabilityConfig`), validated with every check of the node (the deadline's too); ParameterError
    otherwise. Run by the node at start-up and by ``gaitstab doctor``."""
    cfg = values if isinstance(values, StabilityConfig) else StabilityConfig.from_values(values)
    return cfg.monitor
