"""The ROS 2 surface: ament layout for ``ros2 run gaitstab_nodes <node>``, the launch file, the graph files, and
the laser pose from ``/tf_static`` (docs/ros2.md).

No ROS process runs here (tests/integration/test_executables.py starts the executables): the ament index is
read with ament_index_python as ``ros2 run`` reads it, the executables' environment script runs on a fake
prefix, and config/graph.launch.py is executed against stand-ins of ``launch`` / ``launch_ros`` (not installed
here) that record what it builds, which is then compared with what gaitstab_ros.launch loads from the graph files.
"""

from __future__ import annotations

import ast
import importlib.util
import math
import os
import re
import subprocess
import sys
import tomllib
import types
from pathlib import Path
from types import SimpleNamespace as NS

import pytest
import yaml

from gaitstab_ros.launch import load_graph

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
PACKAGE = "gaitstab_nodes"
EXECUTABLES = {"leg_tracker", "com_estimator", "pose_detector", "stability_predictor"}
PREFIX = Path(sys.prefix).resolve()


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _installer():
    spec = importlib.util.spec_from_file_location("install_ros_surface", ROOT / "scripts" / "install_ros_surface.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _console_script(executable: str) -> str:
    """The console script ``nodes/ros/lib/<executable>`` execs."""
    names = re.findall(r"/bin/(gaitstab-[a-z-]+)\"", (ROOT / "nodes" / "ros" / "lib" / executable).read_text())
    assert len(names) == 1, f"nodes/ros/lib/{executable} must exec one gaitstab-* console script, found {names}"
    return names[0]


def _executable_modules() -> dict[str, str]:
    """executable -> the node module its console script runs (``module:main`` in pyproject.toml)."""
    scripts = _pyproject()["project"]["scripts"]
    out = {}
    for exe in EXECUTABLES:
        target = scripts[_console_script(exe)]
        module, func = target.split(":")
        assert func == "main", target
        out[exe] = module
    return out


# ------------------------------------------------------------------------------------------ package layout
def test_one_console_script_per_node_each_with_a_main():
    modules = _executable_modules()
    for exe, module in modules.items():
        assert _console_script(exe) == "gaitstab-" + exe.replace("_", "-")
        path = ROOT / "nodes" / (module.split(".")[-1] + ".py")
        assert module.startswith("gaitstab_nodes.") and path.is_file(), module
        tree = ast.parse(path.read_text())
        assert any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), f"{path}: no main()"
        assert (PREFIX / "bin" / _console_script(exe)).is_file(), "run `make setup`"
    assert sorted(modules.values()) == sorted(f"gaitstab_nodes.{p.stem}" for p in (ROOT / "nodes").glob("*_node.py"))


def test_package_xml_is_format_3_with_the_projects_name_version_licence_and_dependencies():
    from catkin_pkg.package import parse_package_string

    pkg = parse_package_string((ROOT / "nodes" / "ros" / "package.xml").read_text())
    pkg.validate()
    project = _pyproject()["project"]
    assert (pkg.package_format, pkg.name, pkg.version) == (3, PACKAGE, project["version"])
    assert [str(lic) for lic in pkg.licenses] == [project["license"]["text"]] == ["BSD-3-Clause"]
    assert [e.content for e in pkg.exports if e.tagname == "build_type"] == ["ament_python"]
    depends = {d.name for d in pkg.exec_depends}
    # every ROS package the nodes import is a dependency, and every dependency is a package of the prefix
    index = {p.name for p in (PREFIX / "share" / "ament_index" / "resource_index" / "packages").iterdir()}
    imported = set()
    for path in (ROOT / "nodes").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
    imported.discard(PACKAGE)  # the nodes' own package
    assert {"rclpy", "sensor_msgs", "diagnostic_msgs", "gaitstab_msgs"} <= imported & index <= depends
    assert depends <= index, f"not in the prefix's ament index: {depends - index}"


def test_the_prefix_holds_every_data_file_up_to_date():
    """`make setup` copied them (the editable install does not); a wheel install puts them there itself."""
    files = _installer().surface_files()
    assert {str(rel) for _, rel in files} == {
        f"share/ament_index/resource_index/packages/{PACKAGE}", f"share/{PACKAGE}/package.xml",
        f"share/{PACKAGE}/node_env.sh", *(f"lib/{PACKAGE}/{exe}" for exe in EXECUTABLES)}
    assert _installer().install(PREFIX, check=True) == [], "stale ament layout: run `make setup`"


def test_installer_is_idempotent_and_finds_stale_files(tmp_path):
    installer = _installer()
    prefix = tmp_path / "prefix"
    first = installer.install(prefix)
    assert len(first) == len(installer.surface_files())
    assert installer.install(prefix) == [] and installer.install(prefix, check=True) == []
    for exe in EXECUTABLES:
        assert os.access(prefix / "lib" / PACKAGE / exe, os.X_OK)
    (prefix / "share" / PACKAGE / "package.xml").write_text("<package/>")
    (prefix / "lib" / PACKAGE / "leg_tracker").chmod(0o644)
    stale = {f"share/{PACKAGE}/package.xml", f"lib/{PACKAGE}/leg_tracker"}
    assert set(installer.install(prefix, check=True)) == stale
    assert set(installer.install(prefix)) == stale and installer.install(prefix, check=True) == []
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "install_ros_surface.py"), "--check",
                          "--prefix", str(tmp_path / "empty")], capture_output=True, text=True)
    assert res.returncode == 1 and "missing or stale" in res.stderr


def test_ament_index_resolves_the_package_and_its_executables(monkeypatch, tmp_path):
    """What `ros2 run gaitstab_nodes <exe>` does: the package prefix from AMENT_PREFIX_PATH (the venv after a
    sourced ROS 2), then the executable files in <prefix>/lib/<package>."""
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    from ament_index_python.resources import get_resource

    system = tmp_path / "opt_ros_jazzy"  # a sourced ROS 2 before the venv, without the package
    (system / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (system / "share" / "ament_index" / "resource_index" / "packages" / "rclpy").touch()
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(system), str(PREFIX)]))
    prefix = Path(get_package_prefix(PACKAGE))
    assert prefix.resolve() == PREFIX
    share = Path(get_package_share_directory(PACKAGE))
    assert share == prefix / "share" / PACKAGE and (share / "package.xml").is_file()
    assert get_resource("packages", PACKAGE)[1] == str(prefix)
    lib = prefix / "lib" / PACKAGE
    found = {p.name for p in lib.rglob("*") if p.is_file() and os.access(p, os.X_OK)}
    assert found == EXECUTABLES  # `ros2 pkg executables gaitstab_nodes` lists exactly the nodes


# ------------------------------------------------------------------------------ the executables' environment
def _env_after_wrapper(tmp_path: Path, env: dict[str, str]) -> dict[str, str]:
    """The environment a wrapper of a fake prefix hands to its console script (which prints it)."""
    prefix = tmp_path / "venv"
    _installer().install(prefix)
    (prefix / "bin").mkdir()
    probe = prefix / "bin" / "gaitstab-leg-tracker"
    probe.write_text("#!/bin/sh\nenv\n")
    probe.chmod(0o755)
    (prefix / "lib" / "librmw_fastrtps_cpp.so").touch()
    out = subprocess.run([str(prefix / "lib" / PACKAGE / "leg_tracker")], env={"PATH": os.environ["PATH"], **env},
                         capture_output=True, text=True, check=True)
    got = dict(line.split("=", 1) for line in out.stdout.splitlines() if "=" in line)
    got["stderr"] = out.stderr
    return got


def test_wrapper_runs_the_node_on_its_own_prefix_beside_a_sourced_ros(tmp_path):
    prefix = str((tmp_path / "venv").resolve())
    ros, ws = "/opt/ros/jazzy", str(tmp_path / "ws" / "install")
    env = _env_after_wrapper(tmp_path, {
        "AMENT_PREFIX_PATH": f"{ws}:{ros}:{prefix}",
        "PYTHONPATH": f"{ws}/lib/python3.12/site-packages:{ros}/lib/python3.12/site-packages:/home/me/tools:"
                      f"{prefix}/lib/python3.11/site-packages",
        "LD_LIBRARY_PATH": f"{ros}/opt/rviz_ogre_vendor/lib:{ros}/lib:{prefix}/lib",
        "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", "ROS_DOMAIN_ID": "42", "_ROS_WHEELS_BOOTSTRAP_COMPLETE": "1",
    })
    assert env["AMENT_PREFIX_PATH"] == prefix
    assert env["PYTHONPATH"] == f"/home/me/tools:{prefix}/lib/python3.11/site-packages"
    assert env["LD_LIBRARY_PATH"] == f"{prefix}/lib"
    assert "RMW_IMPLEMENTATION" not in env and "rmw_cyclonedds_cpp is not installed" in env["stderr"]
    assert env["ROS_DOMAIN_ID"] == "42" and "_ROS_WHEELS_BOOTSTRAP_COMPLETE" not in env


def test_wrapper_without_a_sourced_ros_changes_nothing_else(tmp_path):
    env = _env_after_wrapper(tmp_path, {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "PYTHONPATH": "/a:/b"})
    assert env["AMENT_PREFIX_PATH"] == str((tmp_path / "venv").resolve())
    assert env["PYTHONPATH"] == "/a:/b" and "LD_LIBRARY_PATH" not in env
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp" and env["stderr"] == ""


# ------------------------------------------------------------------------------------------- launch file
# Jazzy's keyword arguments of launch_ros.actions.Node (with ExecuteProcess, ExecuteLocal and Action's)
NODE_KWARGS = {
    "executable", "package", "name", "namespace", "exec_name", "parameters", "remappings", "ros_arguments",
    "arguments", "prefix", "cwd", "env", "additional_env", "shell", "sigterm_timeout", "sigkill_timeout",
    "emulate_tty", "output", "output_format", "cached_output", "log_cmd", "on_exit", "respawn", "respawn_delay",
    "respawn_max_retries", "condition",
}


class _Recorded:
    """A stand-in launch entity: keeps its arguments; only Jazzy's keyword arguments are accepted."""

    KWARGS: set[str] = set()
    POSITIONAL = 0

    def __init__(self, *args, **kwargs):
        assert len(args) <= self.POSITIONAL, f"{type(self).__name__}: too many positional arguments {args}"
        unknown = set(kwargs) - self.KWARGS
        assert not unknown, f"{type(self).__name__}: not an argument in ROS 2 Jazzy: {sorted(unknown)}"
        self.args, self.kwargs = args, kwargs


def _stand_ins() -> dict[str, types.ModuleType]:
    classes = {
        "LaunchDescription": ({"initial_entities"}, 1),
        "DeclareLaunchArgument": ({"name", "default_value", "description", "choices"}, 1),
        "Shutdown": ({"reason"}, 0),
        "IfCondition": ({"predicate_expression"}, 1),
        "LaunchConfiguration": ({"variable_name", "default"}, 2),
        "Node": (NODE_KWARGS, 0),
    }
    made = {name: type(name, (_Recorded,), {"KWARGS": kw, "POSITIONAL": n}) for name, (kw, n) in classes.items()}
    where = {"launch": ["LaunchDescription"], "launch.actions": ["DeclareLaunchArgument", "Shutdown"],
             "launch.conditions": ["IfCondition"], "launch.substitutions": ["LaunchConfiguration"],
             "launch_ros": [], "launch_ros.actions": ["Node"]}
    modules = {}
    for mod, names in where.items():
        modules[mod] = types.ModuleType(mod)
        for name in names:
            setattr(modules[mod], name, made[name])
    return modules


def _launch_nodes(monkeypatch, **launch_args: str) -> tuple[list, dict]:
    """The nodes config/graph.launch.py starts with ``launch_args`` (conditions evaluated) and its arguments."""
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("graph_launch", CONFIG / "graph.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    desc = module.generate_launch_description()
    assert type(desc).__name__ == "LaunchDescription"
    entities = desc.args[0]
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    assert set(launch_args) <= set(declared), f"unknown launch arguments {set(launch_args) - set(declared)}"
    values = {**declared, **launch_args}

    def resolve(value):
        if type(value).__name__ == "LaunchConfiguration":
            return values[value.args[0]]
        return value

    nodes = []
    for e in entities:
        if type(e).__name__ != "Node":
            continue
        cond = e.kwargs.get("condition")
        if cond is not None:
            assert type(cond).__name__ == "IfCondition"
            if str(resolve(cond.args[0])).lower() not in ("true", "1"):
                continue
        params = [{k: resolve(v) for k, v in p.items()} if isinstance(p, dict) else p for p in e.kwargs["parameters"]]
        nodes.append(NS(kwargs=e.kwargs, params=params))
    return nodes, declared


def _exits_until_shutdown(on_exit, limit: int = 100) -> int | None:
    """How many exits of the node make its on_exit shut the launch down (None: never within ``limit``)."""
    for k in range(1, limit + 1):
        actions = on_exit(NS(returncode=1), None)
        if actions:
            assert [type(a).__name__ for a in actions] == ["Shutdown"]
            return k
    return None


@pytest.mark.parametrize("graph_file, launch_args", [
    ("graph.yaml", {}),
    ("graph.yaml", {"use_sim_time": "true"}),
    ("graph_with_detector.yaml", {"with_detector": "true"}),
])
def test_launch_file_starts_what_the_graph_file_does(monkeypatch, graph_file, launch_args):
    graph = load_graph(CONFIG / graph_file)
    nodes, declared = _launch_nodes(monkeypatch, **launch_args)
    use_sim_time = launch_args.get("use_sim_time", declared["use_sim_time"])
    if not launch_args:  # the launch file's defaults are the graph file's
        assert declared["use_sim_time"] == str(graph.use_sim_time).lower()
    modules = _executable_modules()
    assert [n.kwargs["name"] for n in nodes] == [s.name for s in graph.nodes]
    for node, spec in zip(nodes, graph.nodes):
        kw = node.kwargs
        assert kw["package"] == PACKAGE and kw.get("namespace", "") == graph.namespace.strip("/")
        assert modules[kw["executable"]] == spec.module, spec.name
        params_file, overrides = node.params  # the params file, then use_sim_time (later entries win)
        assert Path(params_file).resolve() == spec.params
        assert overrides == {"use_sim_time": use_sim_time}
        assert dict(kw.get("remappings", [])) == spec.remap
        assert (kw["respawn"], kw["respawn_delay"], kw["respawn_max_retries"]) == \
               (spec.respawn, spec.respawn_delay, spec.max_respawns)
        if spec.required:  # shut down on the exit after the last respawn
            assert _exits_until_shutdown(kw["on_exit"]) == spec.max_respawns + 1
        else:
            assert kw.get("on_exit") is None


def test_the_detector_is_off_by_default(monkeypatch):
    nodes, declared = _launch_nodes(monkeypatch)
    assert declared["with_detector"] == "false"
    assert "pose_detector" not in [n.kwargs["name"] for n in nodes]


# ----------------------------------------------------------------------------------------------- graph files
def test_every_graph_file_named_in_config_exists_and_loads():
    named = set()
    for path in CONFIG.iterdir():
        if path.is_file():
            named |= set(re.findall(r"[\w.-]*graph[\w.-]*\.yaml", path.read_text()))
    named.discard("graph_echo.yaml")  # the documented example in tests/fixtures, named by graph.py only
    assert {"graph.yaml", "graph_with_detector.yaml"} <= named
    for name in sorted(named):
        assert (CONFIG / name).is_file(), f"config/ names {name}, which does not exist"
        assert load_graph(CONFIG / name).nodes
    graphs = {p.name for p in CONFIG.glob("*.yaml") if "graph" in (yaml.safe_load(p.read_text()) or {})}
    assert graphs <= named, f"graph files that config/ does not name: {graphs - named}"


def test_graph_with_detector_is_graph_yaml_plus_the_pose_detector():
    base, with_det = load_graph(CONFIG / "graph.yaml"), load_graph(CONFIG / "graph_with_detector.yaml")
    assert with_det.nodes[: len(base.nodes)] == base.nodes
    (extra,) = with_det.nodes[len(base.nodes):]
    assert (extra.name, extra.module, extra.params.name) == (
        "pose_detector", "gaitstab_nodes.pose_detector_node", "pose_detector.yaml")
    assert (with_det.name, with_det.namespace, with_det.use_sim_time) == (base.name, base.namespace, base.use_sim_time)
