"""Packaging: every Python package on disk is installed, the core never imports rclpy, one entry point."""

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_is_listed():
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "gaitstab_ros").rglob("__init__.py")}
    on_disk |= {"gaitstab_nodes"} if (ROOT / "nodes" / "__init__.py").is_file() else set()
    assert on_disk == listed, f"pyproject packages differ: missing {on_disk - listed}, extra {listed - on_disk}"


ROS_ROOTS = {"rclpy", "rosidl_runtime_py", "gaitstab_msgs", "gaitstab_nodes", "sensor_msgs", "std_msgs"}


def _imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield node, [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node, [node.module]


def test_core_never_imports_rclpy():
    """No ROS import in gaitstab_ros but in ``gaitstab_ros.rostools`` (the ROS-side tools: replay driver,
    doctor's ROS checks, CDR); the CLI may import the rclpy side, lazily inside a function."""
    offenders = []
    for path in (ROOT / "gaitstab_ros").rglob("*.py"):
        if path.parent.name == "rostools":
            continue
        tree = ast.parse(path.read_text(), str(path))
        top_level = {id(n) for n in tree.body}
        for node, names in _imports(tree):
            if not any(n.split(".")[0] in ROS_ROOTS for n in names):
                continue
            lazy_in_cli = path.parent.name == "cli" and id(node) not in top_level
            if not lazy_in_cli:
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {names}")
    assert not offenders, offenders


def test_importing_the_core_does_not_load_rclpy():
    code = ("import sys, gaitstab_ros, gaitstab_ros.bag, gaitstab_ros.params, gaitstab_ros.checks, "
            "gaitstab_ros.replay.contract, gaitstab_ros.rostools, gaitstab_ros.lab, gaitstab_ros.messages; "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_console_entry_points():
    """`gaitstab`, and one per node running its module's main (tests/unit/test_ros_surface.py: ros2 run)."""
    assert _pyproject()["project"]["scripts"] == {
        "gaitstab": "gaitstab_ros.cli:main",
        "gaitstab-leg-tracker": "gaitstab_nodes.leg_tracker_node:main",
        "gaitstab-com-estimator": "gaitstab_nodes.com_estimator_node:main",
        "gaitstab-pose-detector": "gaitstab_nodes.pose_detector_node:main",
        "gaitstab-stability-predictor": "gaitstab_nodes.stability_node:main",
    }
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "--help"], capture_output=True, text=True)
    assert res.returncode == 0
    for sub in ("launch", "replay", "doctor"):
        assert sub in res.stdout


def test_torch_is_pinned_to_the_cpu_build():
    lock = (ROOT / "requirements.lock").read_text().splitlines()
    assert "torch==2.13.0+cpu" in lock
    assert not any(l.lower().startswith("nvidia-") for l in lock)
    assert all("==" in l for l in lock if l and not l.startswith("#"))
