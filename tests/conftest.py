"""Shared test helpers: an isolated ROS 2 (DDS) environment per test.

``ros_env()`` (a plain function) returns an environment dict for child processes; the ``ros_env`` fixture
returns one too and also applies it to this process (so an in-process ``rclpy.init`` joins the same graph),
restoring the environment afterwards.
"""

from __future__ import annotations

import os
import random
from collections.abc import Mapping

import pytest

from gaitstab_ros.launch.dds import apply_discovery_profile

# In-process participants of the tests (one Fast DDS factory per process reads it once) and every child.
apply_discovery_profile()

# Variables that would connect a test's graph to something outside it.
_LEAKY_VARS = ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER")
_SYSRANDOM = random.SystemRandom()  # unaffected by test seeding (hypothesis, pytest-randomly)


def ros_env(domain_id: int | None = None, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default ``os.environ``) on a random ``ROS_DOMAIN_ID`` in 1..100 with discovery
    kept on this host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), no static peers or discovery server,
    and unbuffered Python output."""
    env = dict(os.environ if base is None else base)
    for var in _LEAKY_VARS:
        env.pop(var, None)
    env["ROS_DOMAIN_ID"] = str(_SYSRANDOM.randint(1, 100) if domain_id is None else domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    apply_discovery_profile(env)  # as the tools and nodes do: joins matched in < 0.5 s
    return env


@pytest.fixture(name="ros_env")
def ros_env_fixture(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """An isolated ROS environment (see :func:`ros_env`), also set in ``os.environ`` for this test."""
    env = ros_env()
    for var in _LEAKY_VARS:
        monkeypatch.delenv(var, raising=False)
    for var in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(var, env[var])
    return env


@pytest.fixture(scope="module", name="ros_env_module")
def ros_env_module_fixture() -> dict[str, str]:
    """Like ``ros_env`` for a whole module (a graph shared by several tests); child processes only."""
    return ros_env()
