"""Parameters: typed, ranged, validated the same offline and in a node; unknown names are errors."""

import subprocess
import sys
from pathlib import Path

import pytest

from gaitstab_ros.params import ParameterError, ParamSpec, load_params_file, validate_all

SPECS = [
    ParamSpec("particles", 300, "particles per leg", minimum=10, maximum=10000),
    ParamSpec("gate_probability", 0.99, "PDA gate probability", minimum=0.5, maximum=1.0),
    ParamSpec("frame_id", "base_link", "output frame"),
    ParamSpec("mode", "ukf", "filter", choices=("ukf", "ctrv")),
    ParamSpec("roi", [-1.5, -0.1, -0.6, 0.6], "ROI [x_min, x_max, y_min, y_max]", length=4, unit="m"),
]


def test_defaults_and_coercion():
    v = validate_all(SPECS, {"gate_probability": 1 - 1e-3, "roi": [-2, 0, -1, 1]})
    assert v["particles"] == 300 and v["roi"] == [-2.0, 0.0, -1.0, 1.0]
    assert validate_all(SPECS, {"particles": 500})["particles"] == 500


@pytest.mark.parametrize("values, match", [
    ({"particle": 100}, "did you mean 'particles'"),
    ({"particles": 1.5}, "must be integer"),
    ({"particles": 5}, "below its minimum"),
    ({"gate_probability": 2.0}, "above its maximum"),
    ({"gate_probability": float("nan")}, "finite"),
    ({"mode": "kalman"}, "not one of"),
    ({"roi": [1.0, 2.0]}, "4 elements"),
    ({"frame_id": 3}, "must be string"),
])
def test_bad_values_are_named(values, match):
    with pytest.raises(ParameterError, match=match):
        validate_all(SPECS, values)


def test_params_file_sections_and_misspelling(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n    particles: 50\n"
                 "leg_tracker:\n  ros__parameters:\n    particles: 80\n")
    assert load_params_file(f, "leg_tracker", SPECS)["particles"] == 80
    assert load_params_file(f, "other", SPECS)["particles"] == 50
    f.write_text("leg_tracker:\n  ros__parameters:\n    gate_probabilty: 0.9\n")
    with pytest.raises(ParameterError, match="gate_probabilty.*gate_probability"):
        load_params_file(f, "leg_tracker", SPECS)
    f.write_text("leg_tracker:\n  parameters:\n    particles: 1\n")
    with pytest.raises(ParameterError, match="ros__parameters"):
        load_params_file(f, "leg_tracker", SPECS)


def test_rclpy_node_rejects_misspelled_yaml_parameter(tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from gaitstab_nodes.params import declare_parameters

    good = tmp_path / "good.yaml"
    good.write_text("/test_params_node:\n  ros__parameters:\n    particles: 120\n    gate_probability: 1\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/test_params_node:\n  ros__parameters:\n    particels: 120\n")
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        # the node's own arguments are passed on: declare_parameters reads the given values from the ROS arguments
        # (the process's, and these), not from rclpy's private state
        args = ["--ros-args", "--params-file", str(good)]
        node = Node("test_params_node", context=ctx, cli_args=args)
        values = declare_parameters(node, SPECS, cli_args=args)
        assert values["particles"] == 120
        assert node.get_parameter("particles").value == 120
        assert node.get_parameter("gate_probability").value == 1.0  # int in YAML, double declared
        desc = node.describe_parameters(["particles"])[0]
        assert "particles per leg" in desc.description and desc.integer_range[0].from_value == 10
        node.destroy_node()
        args = ["--ros-args", "--params-file", str(bad)]
        node = Node("test_params_node", context=ctx, cli_args=args)
        with pytest.raises(ParameterError, match="particels"):
            declare_parameters(node, SPECS, cli_args=args)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_parameter_reference_matches_the_specs():
    # docs/parameters.md is generated from the specs; a spec changed without regenerating it fails here
    root = Path(__file__).resolve().parents[2]
    run = subprocess.run([sys.executable, str(root / "scripts" / "param_reference.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
