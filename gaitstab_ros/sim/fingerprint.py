"""Which simulator made a bag or dataset: a SHA-256 over the simulator's sources (``gaitstab_ros/sim``).

Datasets, the demo's sample walk and everything trained or evaluated on them are derived data: a copy made by
other simulator code is stale (its walks, labels and scores no longer follow from this code).
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

SIM_DIR = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def simulator_fingerprint() -> str:
    """Hex SHA-256 over the names and bytes of ``gaitstab_ros/sim/*.py``, in name order."""
    h = hashlib.sha256()
    for f in sorted(SIM_DIR.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()
