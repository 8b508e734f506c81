"""A DDS domain of its own for a graph that a tool starts (``gaitstab demo``, ``gaitstab replay --graph``).

Two such runs on one host in the same domain hear each other's nodes: a predictor then gets gait_state from
two leg trackers (two ``session_id``s, so its window keeps restarting) and a replay counts the other graph's
outputs. ``claim_domain()`` takes ``ROS_DOMAIN_ID`` from the environment when it is set (the user's choice;
it is claimed too if no other gaitstab run holds it, and :func:`domain_line` says when one does), otherwise
the lowest id in 1..101 (the range whose Fast DDS ports are valid on Linux) that no other gaitstab run on the
host holds and where no DDS participant of any program is bound: each gaitstab run keeps an exclusive
``flock`` on a lock file per id for as long as it lives, so the claim ends with the process, even a killed one;
other programs are seen by their UDP sockets on the domain's ports (``/proc/net/udp``, ``udp6``: RTPS puts
every participant of domain ``d`` on ports 7400 + 250 d .. + 249). A program that joins a domain after the
claim is not seen; the replay's publisher check (``gaitstab_ros.rostools.replay``) catches what it publishes.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

FIRST, LAST = 1, 101
PORT_BASE, DOMAIN_GAIN, PORTS_PER_DOMAIN = 7400, 250, 250  # RTPS well-known ports (DDSI-RTPS 9.6.1.1)
_held: dict[int, object] = {}  # domain -> open lock file of this process (released when it exits)
_shared: set[int] = set()  # ids given by ROS_DOMAIN_ID that another gaitstab run held when claimed


def _folder() -> Path:
    folder = Path(tempfile.gettempdir()) / "gaitstab-domains"
    folder.mkdir(exist_ok=True)
    return folder


def _lock(d: int) -> bool:
    """Take the exclusive lock of domain ``d`` for this process's lifetime; False if another run (or an
    earlier claim of this process) holds it."""
    f = open(_folder() / f"{d}.lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return False
    _held[d] = f
    return True


def bound_udp_ports() -> set[int]:
    """Local UDP ports with a socket bound on this host's network namespace (empty if /proc cannot tell)."""
    ports = set()
    for name in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ":" in fields[1]:
                ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def domain_in_use(d: int, ports: set[int] | None = None) -> bool:
    """Whether some DDS participant (of any program) has a socket on domain ``d``'s RTPS ports."""
    ports = bound_udp_ports() if ports is None else ports
    lo = PORT_BASE + DOMAIN_GAIN * d
    return any(lo <= p < lo + PORTS_PER_DOMAIN for p in ports)


def claim_domain(env: dict | None = None) -> tuple[int, bool]:
    """(domain id, chosen here); sets ``ROS_DOMAIN_ID`` in ``env`` (default: ``os.environ``)."""
    env = os.environ if env is None else env
    given = env.get("ROS_DOMAIN_ID", "").strip()
    if given:
        d = int(given)
        if FIRST <= d <= LAST and d not in _held and not _lock(d):
            _shared.add(d)
        return d, False
    ports = bound_udp_ports()
    for d in range(FIRST, LAST + 1):
        if domain_in_use(d, ports):
            continue
        if _lock(d):
            env["ROS_DOMAIN_ID"] = str(d)
            return d, True
    raise RuntimeError(f"no free DDS domain in {FIRST}..{LAST}: set ROS_DOMAIN_ID")


def domain_line(domain: int, chosen: bool) -> str:
    """What a tool prints about the domain it claimed."""
    if chosen:
        return f"DDS domain {domain} (free on this host)"
    if domain in _shared:
        return (f"DDS domain {domain} (ROS_DOMAIN_ID; warning: another gaitstab run on this host uses it too, "
                "their graphs hear each other)")
    return f"DDS domain {domain} (ROS_DOMAIN_ID)"
