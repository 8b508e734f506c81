"""Which simulator made a bag or dataset: a SHA-256 over the simulator's sources (``gaitstab_ros/sim`` and the
core modules it imports: ``gait/``, ``bag/``, ``extrinsics.py``, ``types.py``; a test keeps the list complete).

Datasets, the demo's sample walk and everything trained or evaluated on them are derived data: a copy made by
other simulator code is stale (its walks, labels and scores no longer follow from this code).
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

SIM_DIR = Path(__file__).resolve().parent
CORE_DIR = SIM_DIR.parent
# what the simulator imports from outside gaitstab_ros/sim (tests/unit/test_sim_fingerprint.py checks it)
DEPENDENCIES = ("gait", "bag", "extrinsics.py", "types.py", "stamps.py", "paths.py")


def source_files() -> list[Path]:
    """The files the fingerprint covers, in a fixed order."""
    files = sorted(SIM_DIR.glob("*.py"))
    for dep in DEPENDENCIES:
        p = CORE_DIR / dep
        files += sorted(p.glob("*.py")) if p.is_dir() else [p]
    return files


@lru_cache(maxsize=1)
def simulator_fingerprint() -> str:
    """Hex SHA-256 over the names (relative to ``gaitstab_ros``) and bytes of :func:`source_files`."""
    h = hashlib.sha256()
    for f in source_files():
        h.update(f.relative_to(CORE_DIR).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()
