"""Where leg-like things stand still: a coarse occupancy memory of leg candidates, to start no track on furniture.

A laser that does not move (a room, a parked robot) sees table and chair legs in the same place scan after
scan; a person's legs move. :class:`StaticMap` keeps, per cell of a grid over ``base_link`` (``cell`` [m]),
since when it has held a leg candidate without a break longer than ``forget_after`` [s]; a candidate in a cell
held for ``static_after`` [s] or more is static. Like the local occupancy grid of other leg trackers, this keeps
tracks from *starting* on such objects; and a track that comes to rest on objects that stood there
``static_after`` before it arrived (it followed a person to a table, the person walked on) is dropped by the
tracker. A track on a person who then stands still where nothing stood before is kept.

On a rollator the laser moves with the user, so furniture does not stay in one cell of ``base_link`` while
the rollator moves, and the user stands still at the handles: leave it off there (``static_after = 0``).
"""

from __future__ import annotations

import numpy as np


class StaticMap:
    """Cells (``cell`` [m]) that have held a leg candidate for ``static_after`` [s]; off when that is 0."""

    def __init__(self, static_after: float, cell: float = 0.1, forget_after: float = 1.0):
        self.static_after = float(static_after)
        self.cell = float(cell)
        self.forget_after = float(forget_after)
        self._since: dict[tuple[int, int], float] = {}  # cell -> first stamp of its current occupancy
        self._last: dict[tuple[int, int], float] = {}  # cell -> last stamp it held a candidate

    @property
    def enabled(self) -> bool:
        return self.static_after > 0

    def reset(self) -> None:
        self._since.clear()
        self._last.clear()

    def _cells(self, positions: np.ndarray) -> list[tuple[int, int]]:
        ij = np.floor(np.asarray(positions, float).reshape(-1, 2) / self.cell).astype(int)
        return [(int(i), int(j)) for i, j in ij]

    def update(self, positions: np.ndarray, stamp: float) -> None:
        """Record one scan's candidates (M, 2) [m] at ``stamp`` [s]; forget cells empty for ``forget_after``."""
        if not self.enabled:
            return
        for c in self._cells(positions):
            last = self._last.get(c)
            if last is None or stamp - last > self.forget_after or stamp < last:
                self._since[c] = stamp
            self._last[c] = stamp
        if len(self._last) > 4096:  # bound the memory: drop what has been empty for a while
            old = [c for c, t in self._last.items() if stamp - t > self.forget_after]
            for c in old:
                del self._last[c]
                self._since.pop(c, None)

    def held_since(self, positions: np.ndarray, stamp: float) -> np.ndarray:
        """(M,) [s]: since when the cell of each position (or one of the eight around it) has held a candidate
        without a break, the earliest of them; +inf where none is held now."""
        pos = np.asarray(positions, float).reshape(-1, 2)
        out = np.full(len(pos), np.inf)
        if not self.enabled:
            return out
        for k, (i, j) in enumerate(self._cells(pos)):
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    c = (i + di, j + dj)
                    since, last = self._since.get(c), self._last.get(c)
                    if since is not None and stamp - last <= self.forget_after:
                        out[k] = min(out[k], since)
        return out

    def is_static(self, positions: np.ndarray, stamp: float) -> np.ndarray:
        """(M,) bool: the candidates at ``positions`` stand where something has stood for ``static_after``.

        A candidate counts as static if its cell or one of the eight around it (a leg's centre wobbles
        across a cell border) has been held that long.
        """
        if not self.enabled:
            return np.zeros(len(np.asarray(positions).reshape(-1, 2)), bool)
        return stamp - self.held_since(positions, stamp) >= self.static_after
