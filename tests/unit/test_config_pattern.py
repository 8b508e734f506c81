"""One config pattern (issue 17): typed configs generated from the parameter specs, the rules between parameters
in one place (a checks list per spec set), the ROS arguments read without rclpy's private state, and the
stability predictor's alarm settable at run time."""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import pytest

from gaitstab_ros.params import (Check, Config, ParameterError, ParamSpec, config_class, cross_check,
                                 parse_param_rule, ros_args_parameters, ros_args_rules)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"

SPECS = [
    ParamSpec("count", 3, "a count", minimum=1, maximum=10),
    ParamSpec("low", 0.2, "lower bound", minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("high", 0.8, "upper bound", minimum=0.0, maximum=1.0, unit="m", read_only=False),
    ParamSpec("mode", "a", "a mode", choices=("a", "b")),
    ParamSpec("on", True, "a switch"),
    ParamSpec("pair", [1.0, 2.0], "two numbers", length=2),
]


@cross_check("low", "high")
def _ordered(v):
    return None if v.low < v.high else f"parameter 'low' = {v.low} must be below 'high' = {v.high}"


@cross_check("count", "other")
def _not_mine(v):  # names a parameter the spec set has not: never run by Sample
    return "never"


Sample = config_class("Sample", SPECS, checks=[_ordered, _not_mine], node="sample_node")


# ----------------------------------------------------------------------------- the generated class
def test_fields_types_and_defaults_come_from_the_specs():
    fields = dataclasses.fields(Sample)
    assert [f.name for f in fields] == [s.name for s in SPECS]
    assert [f.type for f in fields] == [int, float, float, str, bool, tuple[float, ...]]
    cfg = Sample.defaults()
    assert cfg == Sample() and cfg.pair == (1.0, 2.0) and cfg.as_dict()["pair"] == [1.0, 2.0]
    assert Sample.SPECS == tuple(SPECS) and Sample.NODE_NAME == "sample_node" and Sample.CHECKS == (_ordered,)
    assert Sample.__module__ == __name__ and pickle.loads(pickle.dumps(cfg)) == cfg
    assert hash(cfg) == hash(Sample())
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.count = 4


def test_every_way_of_making_one_validates():
    cfg = Sample.from_values({"low": 0, "pair": [3, 4]})  # an int for a double, a list for a tuple
    assert cfg.low == 0.0 and isinstance(cfg.low, float) and cfg.pair == (3.0, 4.0)
    assert Sample(low=0, pair=[3, 4]) == cfg  # keyword arguments: the same coercion
    for make in (lambda: Sample(count=0), lambda: Sample.from_values({"count": 11}), lambda: Sample.default(count=0),
                 lambda: cfg.replace(count=0), lambda: dataclasses.replace(cfg, count=0)):
        with pytest.raises(ParameterError, match="'count'"):
            make()
    with pytest.raises(ParameterError, match="did you mean 'count'"):
        Sample.from_values({"cont": 2})
    with pytest.raises(ParameterError, match="did you mean 'count'"):
        cfg.replace(cont=2)
    with pytest.raises(ParameterError, match="not one of"):
        Sample(mode="c")
    with pytest.raises(ParameterError, match="2 elements"):
        Sample(pair=(1.0,))
    assert Sample.from_values({"use_sim_time": True}) == Sample()  # ROS builtins are not the config's


def test_the_checks_run_whenever_one_is_made():
    with pytest.raises(ParameterError, match="'low' = 0.9 must be below 'high' = 0.8"):
        Sample(low=0.9)
    cfg = Sample(low=0.5, high=0.6)
    with pytest.raises(ParameterError, match="must be below"):
        cfg.replace(high=0.4)
    assert cfg.replace(low=0.1, high=0.2).changes(cfg) == {"low": (0.1, 0.5), "high": (0.2, 0.6)}
    object.__setattr__(cfg, "low", 0.7)  # behind the dataclass's back
    with pytest.raises(ParameterError):
        cfg.check()


def test_from_file_reads_the_nodes_section(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    count: 5\n/sample_node:\n  ros__parameters:\n    high: 1\n")
    assert Sample.from_file(f) == Sample(count=5, high=1.0)
    assert Sample.from_file(f, {"mode": "b"}).mode == "b"
    f.write_text("/sample_node:\n  ros__parameters:\n    low: 0.9\n")
    with pytest.raises(ParameterError, match="must be below"):
        Sample.from_file(f)
    f.write_text("/sample_node:\n  ros__parameters:\n    lowe: 0.9\n")
    with pytest.raises(ParameterError, match=f"in {f}: 'lowe' .did you mean 'low'"):
        Sample.from_file(f)


def test_a_part_of_a_config_and_its_checks():
    Part = config_class("Part", SPECS[1:3], checks=[_ordered, _not_mine])
    assert Part.CHECKS == (_ordered,)
    assert Part.from_config(Sample(low=0.3)) == Part(low=0.3)
    assert Part.from_config({"low": 0.1, "high": 0.2, "count": 1}) == Part(low=0.1, high=0.2)


def test_the_decorator_form_keeps_the_class_body():
    @config_class(SPECS[:2], checks=[_ordered])  # _ordered names 'high', which this part has not
    class Small(Config):
        """doc"""

        @property
        def doubled(self) -> int:
            return 2 * self.count

    assert Small(count=4).doubled == 8 and Small.__doc__ == "doc" and Small.CHECKS == ()
    with pytest.raises(TypeError, match="derive from"):
        config_class(SPECS)(type("NotAConfig", (), {}))
    with pytest.raises(ValueError, match="Config's own"):
        config_class("Bad", [ParamSpec("replace", 1, "a name the config's methods use")])
    with pytest.raises(ValueError, match="duplicate"):
        config_class("Twice", [SPECS[0], SPECS[0]])
    assert isinstance(_ordered, Check) and _ordered(Sample()) is None


# ----------------------------------------------------------------------------- every node's config
NODES = ("leg_tracker", "com_estimator", "stability_predictor", "pose_detector")


@pytest.mark.parametrize("node", NODES)
def test_each_node_has_a_config_generated_from_its_specs(node):
    from gaitstab_ros.checks import NODE_CONFIGS, NODE_PARAM_SPECS, _specs, config_class_of

    assert set(NODE_CONFIGS) == set(NODE_PARAM_SPECS) == set(NODES)
    cls = config_class_of(node)
    assert cls.SPECS == tuple(_specs(NODE_PARAM_SPECS[node])) and cls.NODE_NAME == node
    assert cls.defaults().as_dict() == {s.name: s.default for s in cls.SPECS}
    for f in CONFIG.glob("*.yaml"):
        if f.read_text().startswith(f"/{node}:"):
            assert cls.from_file(f).NODE_NAME == node


def test_leg_tracker_config():
    from gaitstab_ros.legs.config import CHECKS, PARAMS, LegTrackerConfig

    assert [f.name for f in dataclasses.fields(LegTrackerConfig)] == [s.name for s in PARAMS]
    assert "extrinsics_from_tf_static" in LegTrackerConfig.names()  # the node's switch is one of its parameters
    assert LegTrackerConfig.CHECKS == tuple(CHECKS)
    cfg = LegTrackerConfig.from_file(CONFIG / "leg_tracker.yaml")
    assert cfg.transitions.shape == (4, 4) and cfg.ignore.shape == (2, 3) and math.isclose(cfg.roi_area, 1.3)
    assert LegTrackerConfig.from_file(CONFIG / "leg_tracker_room.yaml").ignore_circles == ()  # ignore_circles: []


def test_stability_configs_and_their_checks():
    from gaitstab_ros.stability import alarm
    from gaitstab_ros.stability.config import (CHECKS, MONITOR_PARAMS, PARAMS, RUNTIME_PARAMS, MonitorConfig,
                                               StabilityConfig, monitor_config)

    assert alarm.MonitorConfig is MonitorConfig  # the alarm's import keeps working
    assert RUNTIME_PARAMS == ("on_threshold", "off_threshold", "min_off_frames", "min_on_frames", "evidence_level",
                              "evidence_threshold")
    assert [s.name for s in PARAMS if not s.read_only] == list(RUNTIME_PARAMS)
    # the monitor's defaults are the node's
    assert dataclasses.asdict(MonitorConfig()) == {
        "on_threshold": 0.5, "off_threshold": 0.4, "min_off_frames": 8, "min_on_frames": 1, "evidence_level": 0.5,
        "evidence_threshold": 0.0, "warmup_frames": 40,
        "max_input_age": 0.25, "pair_timeout": 0.1, "max_com_age": 1.0, "alarm_beyond_horizon": False,
        "max_clock_skew": 0.1, "heartbeat_period": 0.1}
    assert MonitorConfig.SPECS == tuple(MONITOR_PARAMS)
    assert len(MonitorConfig.CHECKS) == 3 and StabilityConfig.CHECKS == tuple(CHECKS)  # the deadline's: node only
    # off_threshold <= on_threshold: checked once, by the config, however it is made
    for make in (lambda: MonitorConfig(on_threshold=0.3), lambda: StabilityConfig(on_threshold=0.3),
                 lambda: monitor_config({"on_threshold": 0.3}), lambda: MonitorConfig().replace(off_threshold=0.6)):
        with pytest.raises(ParameterError, match="off_threshold <= on_threshold"):
            make()
    assert MonitorConfig(on_threshold=0.4).off_threshold == 0.4  # equal is fine
    with pytest.raises(ParameterError, match="deadline"):
        StabilityConfig(heartbeat_period=0.2, deadline=0.2, max_input_age=0.5)
    MonitorConfig(heartbeat_period=0.2, max_input_age=0.5)  # no deadline in the monitor's part
    cfg = StabilityConfig.from_file(CONFIG / "stability_predictor.yaml")
    assert cfg.monitor == monitor_config(cfg) == MonitorConfig.from_config(cfg.as_dict())


def test_the_monitor_takes_a_new_alarm_while_it_runs():
    from gaitstab_ros.stability.alarm import FALL_RISK, SAFE, ComSample, FallRiskMonitor, GaitSample
    from gaitstab_ros.stability.config import MonitorConfig

    class Constant:
        frames = 0

        def reset(self):
            self.frames = 0

        def step(self, x):
            self.frames += 1
            return 0.45

    cfg = MonitorConfig(warmup_frames=2)
    m = FallRiskMonitor(Constant(), cfg)
    dt = 25_000_000

    def frame(k):
        g = GaitSample(k * dt, (-0.5, 0.1), (-0.55, -0.1), 1, 0)
        m.on_gait(g, k * dt)
        return m.on_com(ComSample(k * dt, (-0.45, 0.0), 0), k * dt)[0].state

    assert [frame(k) for k in range(1, 5)][-1] == SAFE
    m.reconfigure(cfg.replace(on_threshold=0.42))  # p = 0.45 is above the new threshold
    assert frame(5) == FALL_RISK and m.cfg.on_threshold == 0.42
    m.reconfigure(m.cfg.replace(on_threshold=0.5, off_threshold=0.46, min_off_frames=2))
    assert [frame(k) for k in (6, 7)] == [FALL_RISK, SAFE]  # two frames below the new off_threshold
    with pytest.raises(ValueError, match="warmup_frames"):
        m.reconfigure(m.cfg.replace(warmup_frames=3))
    with pytest.raises(AssertionError):
        FallRiskMonitor(Constant(), {"on_threshold": 0.5})


def test_com_config_and_the_one_factory():
    """build_pipeline maps every parameter to the core exactly as the hand-written mapping before issue 17 did."""
    from gaitstab_ros.com import config
    from gaitstab_ros.com.body_model import EllipsoidBodyModel
    from gaitstab_ros.com.depth import DepthLookup
    from gaitstab_ros.com.estimator import TrackerConfig
    from gaitstab_ros.com.measurement import MeasurementConfig
    from gaitstab_ros.com.transforms import CameraExtrinsics
    from gaitstab_ros.com.ukf import UkfConfig

    def before(v):  # issue 16's ukf_config / tracker_config / measurer / build_pipeline
        ukf = UkfConfig(motion_model=v["motion_model"], sigma_v=v["sigma_v"], sigma_omega=v["sigma_omega"],
                        position_noise=v["position_noise"], velocity_damping=v["velocity_damping"],
                        obs_sigma=tuple(v["obs_sigma"]), init_sigma_v=v["init_sigma_v"],
                        init_sigma_omega=v["init_sigma_omega"], max_predict_step=v["max_predict_step"])
        tracker = TrackerConfig(gate_chi2=v["gate_chi2"], max_consecutive_rejections=v["max_consecutive_rejections"],
                                prediction_horizon=v["prediction_horizon"],
                                max_measurement_delay=v["max_measurement_delay"],
                                time_jump_tolerance=v["time_jump_tolerance"])
        lookup = DepthLookup(depth_half_window=v["depth_half_window"], depth_min=v["depth_min"],
                             depth_max=v["depth_max"], depth_min_valid=v["depth_min_valid"],
                             depth_band=v["depth_band"])
        meas = MeasurementConfig(v["min_keypoint_confidence"], v["min_torso_points"], v["max_vote_spread"],
                                 tuple(v["com_roi_x"]), tuple(v["com_roi_y"]), v["torso_min_height"],
                                 v["torso_max_height"], lookup)
        body = EllipsoidBodyModel(com_depth_offset_upper=v["com_depth_offset_upper"],
                                  com_depth_offset_hips=v["com_depth_offset_hips"],
                                  shoulder_half_width=v["shoulder_half_width"], hip_half_width=v["hip_half_width"],
                                  com_lateral_offset=v["com_lateral_offset"],
                                  com_trunk_fraction=v["com_trunk_fraction"])
        ext = CameraExtrinsics(tuple(v["camera_position"]), tuple(v["camera_rpy"]))
        return ukf, tracker, meas, body, ext, int(v["sync_tolerance"] * 1e9), int(v["sync_max_age"] * 1e9)

    changed = {name: spec.maximum if isinstance(spec.default, float) and spec.maximum is not None else spec.default
               for name, spec in ((s.name, s) for s in config.PARAMS)}
    changed.update(depth_min=0.3, depth_max=5.0, torso_min_height=0.2, torso_max_height=2.5, sync_tolerance=0.02,
                   sync_max_age=0.6, time_jump_tolerance=2.0, max_measurement_delay=0.4, motion_model="ctrv")
    for values in (config.defaults(), config.load(CONFIG / "com_estimator.yaml"), config.load(None, changed)):
        p = config.build_pipeline(values)
        assert p.matcher.tolerance_ns > 0
        got = (p.tracker.ukf_cfg, p.tracker.cfg, p.measurer.cfg, p.measurer.body, p.measurer.extrinsics,
               p.matcher.tolerance_ns, p.matcher.max_age_ns)
        assert got == before(values)
        assert config.build_pipeline(config.ComEstimatorConfig.from_values(values)).tracker.ukf_cfg == got[0]
    assert config.check(config.defaults()) == config.ComEstimatorConfig()
    assert config.load(CONFIG / "com_estimator.yaml") == config.ComEstimatorConfig.from_file(
        CONFIG / "com_estimator.yaml").as_dict()


# ----------------------------------------------------------------------------- the ROS arguments, as rcl reads them
def _files(tmp_path, *texts):
    paths = []
    for i, text in enumerate(texts):
        p = tmp_path / f"p{i}.yaml"
        p.write_text(text)
        paths.append(str(p))
    return paths


# each case: rclpy's (Jazzy) overrides for node /n, found by running it (the files, the arguments, what it gave)
RCL_CASES = [
    (["/n:\n  ros__parameters: {a: 1}\n/**:\n  ros__parameters: {a: 2}\n"], ["--params-file", "@0"], {"a": 2}),
    (["/**:\n  ros__parameters: {a: 2}\n/n:\n  ros__parameters: {a: 1}\n"], ["--params-file", "@0"], {"a": 1}),
    (["/n:\n  ros__parameters: {a: 1}\n"], ["-p", "a:=3", "--params-file", "@0"], {"a": 1}),
    (["/n:\n  ros__parameters: {a: 1}\n"], ["--params-file", "@0", "-p", "a:=3"], {"a": 3}),
    ([], ["-p", "n:a:=4", "-p", "a:=3"], {"a": 3}),
    ([], ["-p", "a:=3", "-p", "n:a:=4"], {"a": 4}),
    ([], ["-p", "m:b:=1", "-p", "c:=[]", "-p", "e:=1e3", "-p", "f:=abc", "-p", "g:='1'", "-p", "h.i:=2"],
     {"c": [], "e": 1000.0, "f": "abc", "g": "1", "h.i": 2}),
    (["/n:\n  ros__parameters: {a: 1}\n", "/n:\n  ros__parameters: {a: 5}\n"],
     ["--params-file", "@0", "-p", "a:=3", "--params-file", "@1"], {"a": 3}),  # keys in order of first appearance
    (["/**:\n  ros__parameters: {a: 1}\n/n:\n  ros__parameters: {a: 2}\n"], ["--params-file", "@0", "-p", "a:=3"],
     {"a": 2}),
    (["n:\n  ros__parameters: {a: 1}\n/**:\n  ros__parameters: {a: 3}\n/n:\n  ros__parameters: {a: 2}\n"],
     ["--params-file", "@0"], {"a": 2}),
    (["n:\n  ros__parameters: {a: 1}\n"], ["--params-file", "@0", "-p", "a:=3", "-p", "n:a:=2"], {"a": 3}),
    (["/m:\n  ros__parameters: {a: 1}\n"], ["--params-file", "@0", "-p", "m:b:=2"], {}),
    ([], ["-p", "a:=1", "--", "--ros-args", "-p", "a:=2", "--", "-p", "a:=9"], {"a": 2}),
    ([], ["--param", "a:=1", "-r", "__ns:=/x", "--log-level", "debug"], {"a": 1}),
]


@pytest.mark.parametrize("texts, args, expected", RCL_CASES)
def test_ros_args_parameters_as_rcl_resolves_them(tmp_path, texts, args, expected):
    files = _files(tmp_path, *texts)
    argv = ["prog", "--ros-args", *[files[int(a[1:])] if a.startswith("@") else a for a in args]]
    assert ros_args_parameters(argv, "/n") == expected
    assert ros_args_parameters(argv, "n") == expected


def test_namespaced_node_and_rules(tmp_path):
    (f,) = _files(tmp_path, "/ns/n:\n  ros__parameters: {a: 1}\nns:\n  n:\n    ros__parameters: {b: 2}\n"
                            "/n:\n  ros__parameters: {c: 3}\n")
    assert ros_args_parameters(["x", "--ros-args", "--params-file", f], "/ns/n") == {"a": 1, "b": 2}
    assert ros_args_rules(["x", "--params-file", f, "--ros-args", "-p", "a:=1", "--params-file", f]) == [
        ("param", "a:=1"), ("file", f)]
    assert parse_param_rule("node:x.y:=[1.0, 2.5]") == ("node", "x.y", [1.0, 2.5])
    with pytest.raises(ParameterError, match="NAME:=VALUE"):
        parse_param_rule("a=1")


# ----------------------------------------------------------------------------- a node's parameters over rclpy
@pytest.fixture
def ros_context():
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def test_declare_config_reads_the_arguments_and_sets_at_run_time(tmp_path, ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from gaitstab_nodes.params import declare_config, given_parameter_values

    (f,) = _files(tmp_path, "/sample_node:\n  ros__parameters:\n    count: 4\n    pair: [1, 3]\n    use_sim_time: "
                            "false\n")
    args = ["--ros-args", "--params-file", f, "-p", "low:=0.1", "-p", "qos_overrides./x.publisher.depth:=3"]
    node = Node("sample_node", context=ros_context, cli_args=args)
    changes = []
    try:
        assert given_parameter_values(node, argv=[], cli_args=args) == {"count": 4, "pair": [1, 3], "low": 0.1}
        cfg = declare_config(node, Sample, argv=[], cli_args=args, on_change=lambda old, new: changes.append((old, new)))
        assert cfg == Sample(count=4, pair=(1.0, 3.0), low=0.1)
        assert list(node.get_parameter("pair").value) == [1.0, 3.0]
        assert [d.read_only for d in node.describe_parameters(["count", "high"])] == [True, False]
        # a writable parameter: validated by its spec and the checks, then handed over whole
        assert node.set_parameters([Parameter("high", value=0.5)])[0].successful
        assert changes == [(cfg, cfg.replace(high=0.5))]
        refused = node.set_parameters([Parameter("high", value=0.05)])[0]  # below low = 0.1
        assert not refused.successful and "'low' = 0.1 must be below 'high' = 0.05" in refused.reason
        assert node.get_parameter("high").value == 0.5 and len(changes) == 1
        assert not node.set_parameters([Parameter("high", value=1.5)])[0].successful  # its range (rclpy's)
        read_only = node.set_parameters([Parameter("count", value=5)])[0]
        assert not read_only.successful and "read-only" in read_only.reason
        assert len(changes) == 1 and node.get_parameter("count").value == 4
    finally:
        node.destroy_node()


def test_declare_config_refuses_bad_values_before_declaring(tmp_path, ros_context):
    from rclpy.node import Node

    from gaitstab_nodes.params import declare_config

    for args, words in ((["--ros-args", "-p", "low:=0.9"], "must be below"), (["--ros-args", "-p", "lo:=0.1"],
                                                                               "did you mean 'low'")):
        node = Node("sample_node", context=ros_context, cli_args=args)
        try:
            with pytest.raises(ParameterError, match=words):
                declare_config(node, Sample, argv=[], cli_args=args)
            assert not node.has_parameter("count")
        finally:
            node.destroy_node()


def test_the_stability_predictors_alarm_is_settable_at_run_time_and_nothing_else(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from gaitstab_nodes.params import declare_config
    from gaitstab_ros.stability.config import RUNTIME_PARAMS, StabilityConfig

    node = Node("stability_predictor", context=ros_context)
    seen = []
    try:
        declare_config(node, StabilityConfig, argv=[], on_change=lambda old, new: seen.append(new.monitor))
        writable = {s.name for s in StabilityConfig.SPECS
                    if not node.describe_parameters([s.name])[0].read_only}
        assert writable == set(RUNTIME_PARAMS)
        # together, atomically: on below the old off, with a lower off
        assert node.set_parameters_atomically([Parameter("on_threshold", value=0.35),
                                               Parameter("off_threshold", value=0.3)]).successful
        assert (seen[-1].on_threshold, seen[-1].off_threshold) == (0.35, 0.3)
        result = node.set_parameters([Parameter("off_threshold", value=0.36)])[0]
        assert not result.successful and "off_threshold <= on_threshold" in result.reason
        assert not node.set_parameters([Parameter("warmup_frames", value=3)])[0].successful
    finally:
        node.destroy_node()
