"""What the visualisation shows for one frame: legs, the estimated base of support, the CoM, the alarm.

Pure geometry for the ``markers`` topic of the stability node (RViz / Foxglove). The BoS is drawn from
the *estimated* legs and phase the way the rule-based baseline builds it (tibia points shifted to foot
centres, foot rectangles of a typical adult), so it is an illustration of the inputs, not ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.stability.alarm import FALL_RISK, SAFE, ComSample, GaitSample
from gaitstab_ros.gait.margins import base_of_support

FOOT_LENGTH, FOOT_WIDTH = 0.25, 0.09  # [m] typical adult foot
STATE_COLOURS = {SAFE: (0.1, 0.8, 0.2, 0.9), FALL_RISK: (0.9, 0.1, 0.1, 0.9)}
UNKNOWN_COLOUR = (0.6, 0.6, 0.6, 0.9)


@dataclass(frozen=True)
class FrameVisual:
    left_xy: tuple[float, float]
    right_xy: tuple[float, float]
    com_xy: tuple[float, float] | None
    bos: np.ndarray  # (K, 2) closed polygon (first vertex repeated at the end), base_link [m]
    colour: tuple[float, float, float, float]  # RGBA of the alarm state


def frame_visual(g: GaitSample, c: ComSample | None, state: int) -> FrameVisual | None:
    """Geometry of one frame; None when the legs are not usable."""
    if not (np.all(np.isfinite(g.left_xy)) and np.all(np.isfinite(g.right_xy))) or g.phase not in (0, 1, 2, 3):
        return None
    poly = base_of_support(g.phase, g.left_xy, g.right_xy, FOOT_LENGTH, FOOT_WIDTH)
    poly = np.vstack([poly, poly[:1]])
    com = c.xy if c is not None and np.all(np.isfinite(c.xy)) else None
    return FrameVisual(tuple(g.left_xy), tuple(g.right_xy), com, poly, STATE_COLOURS.get(state, UNKNOWN_COLOUR))
