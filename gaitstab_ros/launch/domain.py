"""A DDS domain of its own for a graph that a tool starts (``gaitstab demo``, ``gaitstab replay --graph``).

Two such runs on one host in the same domain hear each other's nodes: a predictor then gets gait_state from
two leg trackers (two ``session_id``s, so its window keeps restarting) and a replay counts the other graph's
outputs. ``claim_domain()`` takes ``ROS_DOMAIN_ID`` from the environment when it is set (the user's choice),
otherwise the lowest id in 1..101 (the range whose Fast DDS ports are valid on Linux) that no other gaitstab
run on the host holds: each run keeps an exclusive ``flock`` on a lock file per id for as long as it lives, so
the claim ends with the process, even a killed one. Graphs that are not gaitstab's cannot be seen this way.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

FIRST, LAST = 1, 101
_held: list = []  # open lock files of this process (released when it exits)


def claim_domain(env: dict | None = None) -> tuple[int, bool]:
    """(domain id, chosen here); sets ``ROS_DOMAIN_ID`` in ``env`` (default: ``os.environ``)."""
    env = os.environ if env is None else env
    given = env.get("ROS_DOMAIN_ID", "").strip()
    if given:
        return int(given), False
    folder = Path(tempfile.gettempdir()) / "gaitstab-domains"
    folder.mkdir(exist_ok=True)
    for d in range(FIRST, LAST + 1):
        f = open(folder / f"{d}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held.append(f)
        env["ROS_DOMAIN_ID"] = str(d)
        return d, True
    raise RuntimeError(f"no free DDS domain in {FIRST}..{LAST}: set ROS_DOMAIN_ID")
