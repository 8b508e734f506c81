"""The project's Fast DDS discovery profile (``config/fastdds_discovery.xml``) for the processes it starts.

``apply_discovery_profile(env)`` points ``FASTRTPS_DEFAULT_PROFILES_FILE`` (the variable Fast DDS 2.x, ROS 2
Jazzy's, reads; ``FASTDDS_DEFAULT_PROFILES_FILE`` is Fast DDS 3's) at the profile, which announces each
participant every 0.25 s instead of every 3 s, so that a node joining a running graph is matched within a
fraction of a second (measured in the profile's comment and docs/performance.md). It leaves ``env`` alone
when the user chose a profile of their own, another RMW than Fast DDS, or ``GAITSTAB_DDS_PROFILE=none``.
It must run before ``rclpy.init`` of the process (Fast DDS reads the file when its first participant is
made) and is inherited by child processes through their environment.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from gaitstab_ros.paths import config_dir

PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
OPT_OUT_VAR = "GAITSTAB_DDS_PROFILE"


def discovery_profile() -> Path:
    """The profile file shipped in ``config/``."""
    return config_dir() / "fastdds_discovery.xml"


def apply_discovery_profile(env: MutableMapping[str, str] | None = None) -> str | None:
    """Set the profile in ``env`` (default ``os.environ``) where nothing else was chosen.

    Returns the profile path set, or None when ``env`` was left as it was (the reason is the caller's to
    report: :func:`profile_line`).
    """
    env = os.environ if env is None else env
    if env.get(OPT_OUT_VAR, "").strip().lower() in ("none", "0", "off", "false"):
        return None
    if any(env.get(v) for v in PROFILE_VARS):
        return None
    rmw = env.get("RMW_IMPLEMENTATION", "").strip()
    if rmw and rmw != "rmw_fastrtps_cpp":
        return None
    path = discovery_profile()
    if not path.is_file():  # an installed copy without config/: keep Fast DDS's defaults
        return None
    env[PROFILE_VARS[0]] = str(path)
    return str(path)


def profile_line(env: MutableMapping[str, str] | None = None) -> str:
    """One line saying which DDS discovery settings a process with ``env`` uses."""
    env = os.environ if env is None else env
    for v in PROFILE_VARS:
        if env.get(v):
            mine = Path(env[v]).resolve() == discovery_profile().resolve()
            return f"DDS profile {env[v]} ({'gaitstab discovery, 0.25 s announcements' if mine else v})"
    rmw = env.get("RMW_IMPLEMENTATION", "").strip()
    if rmw and rmw != "rmw_fastrtps_cpp":
        return f"DDS profile: {rmw}'s defaults"
    return "DDS profile: Fast DDS defaults (announcements every 3 s)"
