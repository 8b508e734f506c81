"""Leg tracker parameters: specs, the shipped params files, doctor registration, message conversion."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from gaitstab_ros.checks import NODE_PARAM_SPECS, check_config_file
from gaitstab_ros.legs.config import NODE_NAME, PARAMS, LegTrackerConfig, params_yaml
from gaitstab_ros.legs.estimate import GaitEstimate, LegEstimate, TrackStatus
from gaitstab_ros.params import ParameterError, read_params_file
from gaitstab_ros.types import GaitPhase

CONFIG = Path(__file__).resolve().parents[2] / "config"


def test_every_parameter_is_set_in_the_shipped_file_with_valid_values():
    given = read_params_file(CONFIG / "leg_tracker.yaml", NODE_NAME)
    assert set(given) == {p.name for p in PARAMS}
    cfg = LegTrackerConfig.from_file(CONFIG / "leg_tracker.yaml")
    assert cfg.frame_id == "base_link"


@pytest.mark.parametrize("name", ["leg_tracker.yaml", "leg_tracker_room.yaml"])
def test_doctor_validates_the_params_files(name):
    assert NODE_PARAM_SPECS[NODE_NAME] == "gaitstab_ros.legs.config:PARAMS"
    r = check_config_file(CONFIG / name)
    assert r.ok, r.detail
    assert "validated: leg_tracker" in r.detail


def test_specs_are_documented_and_defaults_valid():
    for p in PARAMS:
        assert p.description and p.validate(p.default) == p.default
    LegTrackerConfig.default()


@pytest.mark.parametrize("bad, words", [
    ({"particle_per_mode": 10}, "did you mean 'particles_per_mode'"),
    ({"particles_per_mode": 1}, "below its minimum"),
    ({"gate_probability": 2.0}, "above its maximum"),
    ({"transition_matrix": [0.25] * 15}, "16 elements"),
    ({"transition_matrix": [0.5] * 16}, "rows must sum to 1"),
    ({"roi_x_min": 1.0, "roi_x_max": 0.5}, "region of interest is empty"),
    ({"initial_mode_probabilities": [0.5, 0.5, 0.5, 0.5]}, "sum to 1"),
    ({"seed": "zero"}, "must be integer"),
])
def test_bad_parameters_are_errors_naming_the_parameter(bad, words):
    with pytest.raises(ParameterError, match=words.replace("(", r"\(").replace(")", r"\)")):
        LegTrackerConfig.from_values(bad)


def test_params_yaml_round_trips(tmp_path):
    text = params_yaml({"particles_per_mode": 32}, header="generated")
    f = tmp_path / "p.yaml"
    f.write_text(text)
    assert yaml.safe_load(text)[f"/{NODE_NAME}"]["ros__parameters"]["particles_per_mode"] == 32
    assert LegTrackerConfig.from_file(f) == LegTrackerConfig.default(particles_per_mode=32)


def test_replace_validates_again():
    cfg = LegTrackerConfig.default()
    assert cfg.replace(particles_per_mode=16).particles_per_mode == 16
    with pytest.raises(ParameterError):
        cfg.replace(particles_per_mode=0)


def test_gait_state_message_round_trip():
    from builtin_interfaces.msg import Time

    from gaitstab_nodes.convert import gait_estimate_from_msg, gait_state_to_msg, laser_scan_from_msg
    from gaitstab_ros.rostools.cdr import from_cdr, to_cdr
    from gaitstab_ros.lab.legs.synthetic import raycast_circles

    est = GaitEstimate(12.5, LegEstimate(np.array([-0.6, 0.1]), np.array([0.3, 0.0]), np.eye(2) * 1e-4, True),
                       LegEstimate(np.array([-0.7, -0.1]), np.array([-0.4, 0.01]), np.diag([2e-4, 1e-4]), False),
                       GaitPhase.RIGHT_STANCE_LEFT_SWING, np.array([0.1, 0.1, 0.1, 0.7]), TrackStatus.PARTIAL)
    stamp = Time(sec=12, nanosec=500_000_001)  # not representable exactly as float seconds
    msg = from_cdr(to_cdr(gait_state_to_msg(est, stamp)), "gaitstab_msgs/msg/GaitState")
    assert msg.header.stamp.nanosec == 500_000_001 and msg.header.frame_id == "base_link"
    back = gait_estimate_from_msg(msg)
    np.testing.assert_allclose(back.left.position, est.left.position)
    np.testing.assert_allclose(back.right.covariance, est.right.covariance)
    assert back.phase == est.phase and back.status == est.status and not back.right.visible
    np.testing.assert_allclose(back.phase_probabilities, est.phase_probabilities, atol=1e-6)
    lost = gait_state_to_msg(GaitEstimate.lost(1.0), stamp)
    assert lost.status == TrackStatus.LOST and lost.left.x == 0.0 and not lost.left.visible
    np.testing.assert_allclose(sum(lost.phase_probabilities), 1.0, atol=1e-6)

    from sensor_msgs.msg import LaserScan

    s = raycast_circles(np.array([[-0.5, 0.1]]), 0.05, stamp=3.25)
    m = LaserScan(angle_min=s.angle_min, angle_max=s.angle_max, angle_increment=s.angle_increment,
                  range_min=s.range_min, range_max=s.range_max, ranges=s.ranges.tolist())
    m.header.stamp = Time(sec=3, nanosec=250_000_000)
    m.header.frame_id = "laser"
    back_scan = laser_scan_from_msg(m)
    assert back_scan.stamp == 3.25 and back_scan.expected_beams == len(back_scan.ranges) == len(s.ranges)
    np.testing.assert_array_equal(back_scan.ranges, s.ranges)
