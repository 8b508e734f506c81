"""The Fast DDS discovery profile the tools and nodes apply (gaitstab_ros.launch.dds)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from gaitstab_ros.launch.dds import PROFILE_VARS, apply_discovery_profile, discovery_profile, profile_line

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_profile_is_set_where_nothing_else_was_chosen():
    env = {}
    assert apply_discovery_profile(env) == str(discovery_profile())
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(discovery_profile())
    assert "0.25 s" in profile_line(env)


@pytest.mark.parametrize("env", [
    {"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"},
    {"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"},
    {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
    {"GAITSTAB_DDS_PROFILE": "none"},
])
def test_the_users_choice_is_kept(env):
    before = dict(env)
    assert apply_discovery_profile(env) is None
    assert env == before


def test_profile_announces_often_and_changes_nothing_else():
    root = ET.parse(discovery_profile()).getroot()
    parts = root.findall("f:participant", NS)
    assert len(parts) == 1 and parts[0].get("is_default_profile") == "true"
    dc = parts[0].find("f:rtps/f:builtin/f:discovery_config", NS)
    ann = dc.find("f:leaseAnnouncement", NS)
    period = int(ann.find("f:sec", NS).text) + int(ann.find("f:nanosec", NS).text) * 1e-9
    lease = int(dc.find("f:leaseDuration/f:sec", NS).text)
    assert period == pytest.approx(0.25) and lease >= 20 * period
    # only discovery timing: no transports, peers or domain settings that would override the RMW's
    assert {c.tag.split("}")[1] for c in dc} == {"leaseDuration", "leaseAnnouncement", "initialAnnouncements"}
    assert [c.tag.split("}")[1] for c in parts[0].find("f:rtps", NS)] == ["builtin"]


def test_fast_dds_loads_the_profile_without_complaint():
    code = ("import rclpy; rclpy.init(); n = rclpy.create_node('profile_check'); "
            "n.create_publisher(__import__('std_msgs.msg', fromlist=['String']).String, 'x', 1); "
            "n.destroy_node(); rclpy.shutdown(); print('ok')")
    env = {k: v for k, v in __import__("os").environ.items() if k not in PROFILE_VARS}
    env.update(ROS_DOMAIN_ID="97", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    apply_discovery_profile(env)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
    # Fast DDS reports a profile it cannot parse or apply on stderr ([XMLPARSER Error ...], [RTPS_...])
    assert "XML" not in out.stderr and "Error" not in out.stderr, out.stderr
