"""The installed executables ``<prefix>/lib/gaitstab_nodes/<node>`` (what ``ros2 run gaitstab_nodes <node>``
and launch_ros start) run their nodes, also in a shell where another ROS 2 is sourced, on an isolated domain.

The "sourced ROS 2" is a fake prefix first on AMENT_PREFIX_PATH whose Python 3.12 ``rclpy`` on PYTHONPATH
raises on import, with its own LD_LIBRARY_PATH and an RMW the venv does not have: the node must still start on
the venv's ROS (share/gaitstab_nodes/node_env.sh), publish, and stop cleanly; a misspelt parameter still
stops every node with exit code 2.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from fixtures.processes import node_process  # tests/fixtures: the tests' child processes
from test_leg_tracker_node import RosClient  # same folder: the in-process rclpy client

pytestmark = [pytest.mark.dds, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "gaitstab_nodes"
UP_S = 90.0  # generous: a loaded 2-core machine; a pass is much faster


@pytest.fixture
def sourced_ros(ros_env, tmp_path) -> dict[str, str]:
    """The test's isolated ROS environment as after `source /opt/ros/jazzy/setup.bash` and appending the venv."""
    system = tmp_path / "opt_ros_jazzy"
    site = system / "lib" / "python3.12" / "site-packages"
    (site / "rclpy").mkdir(parents=True)
    (site / "rclpy" / "__init__.py").write_text("raise ImportError('the sourced ROS 2 rclpy was imported')\n")
    (system / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (system / "share" / "ament_index" / "resource_index" / "packages" / "rclpy").touch()
    env = dict(ros_env)
    env.update(AMENT_PREFIX_PATH=os.pathsep.join([str(system), sys.prefix]), PYTHONPATH=str(site),
               LD_LIBRARY_PATH=str(system / "lib"), RMW_IMPLEMENTATION="rmw_cyclonedds_cpp", ROS_DISTRO="jazzy")
    return env


def _executable(env: dict[str, str], name: str) -> Path:
    """<package prefix>/lib/gaitstab_nodes/<name>, the package found as ros2 run finds it."""
    code = f"from ament_index_python.packages import get_package_prefix; print(get_package_prefix({PACKAGE!r}))"
    lookup = dict(env, PYTHONPATH="")  # ros2's own Python would have its ament_index_python
    prefix = subprocess.run([sys.executable, "-c", code], env=lookup, capture_output=True, text=True, check=True)
    path = Path(prefix.stdout.strip()) / "lib" / PACKAGE / name
    assert os.access(path, os.X_OK), f"{path} is not an executable: run `make setup`"
    return path


def test_leg_tracker_executable_starts_publishes_and_stops(sourced_ros):
    exe = _executable(sourced_ros, "leg_tracker")
    with node_process(sourced_ros, exe, "--ros-args", "--params-file", ROOT / "config" / "leg_tracker.yaml") as proc:
        with RosClient("test_executables_client") as c:
            c.spin_until(lambda: c.publishes("leg_tracker", "/gait_state"), UP_S, "leg_tracker publishing", proc)
            c.spin_until(lambda: c.publishes("leg_tracker", "/diagnostics"), UP_S, "leg_tracker diagnostics", proc)
            assert proc.poll() is None
    log = proc.output()
    assert proc.returncode == 0, log
    assert "Traceback" not in log and "sourced ROS 2 rclpy" not in log, log
    assert "RMW_IMPLEMENTATION=rmw_cyclonedds_cpp is not installed" in log


@pytest.mark.parametrize("name", ["leg_tracker", "com_estimator", "stability_predictor", "pose_detector"])
def test_misspelt_parameter_stops_every_executable_with_exit_code_2(sourced_ros, name):
    res = subprocess.run([str(_executable(sourced_ros, name)), "--ros-args", "-p", "no_such_parameter:=1"],
                         env=sourced_ros, capture_output=True, text=True, timeout=180)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    from gaitstab_ros.com.mediapipe_backend import INSTALL_HINT

    assert "no_such_parameter" in res.stderr or (name == "pose_detector" and INSTALL_HINT in res.stderr), res.stderr
