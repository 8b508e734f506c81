"""From the torso keypoints seen by the camera to the body's centre of mass (paper Sec. III-B).

The paper models the upper body as an ellipsoid whose centre is the CoM and uses statistics of that fit
"to translate the torso center in a position representing the CoM". Here each torso keypoint is a point
of that ellipsoid with a known place relative to its centre: the camera on the rollator faces the user,
so a keypoint lifted with the depth image lies on the body's *front* surface, ``depth_offset`` in front of
the CoM (more for the shoulders and neck, which a stooping trunk carries forward, than for the hips), and
the shoulders and hips are ``half_width`` to the side of the body's midline. Moving every valid keypoint
by its offset gives one CoM "vote" per keypoint; the CoM detection is their median.

For a full set of symmetric keypoints this is the paper's recipe (median of the torso keypoints, then one
shift); it differs when keypoints are missing, which at the rollator's close range is most of the time
(the shoulders leave the image for tall users, the hips for short ones, one side is often occluded): the
median of whichever keypoints are left would jump sideways by half a shoulder width and forwards or back
by the shoulder/hip depth difference, while the votes do not.

Frames: the user walks behind the rollator holding its handles, facing the robot's forward direction, so
the user's backward direction is base_link -x and the user's left is +y.

Parameters (``config/com_estimator.yaml``; values fitted on simulated training sessions, see docs/com.md):

* ``com_depth_offset_upper`` [m]: neck and shoulders, front surface to CoM along -x;
* ``com_depth_offset_hips`` [m]: hips, front surface to CoM along -x;
* ``shoulder_half_width`` / ``hip_half_width`` [m]: lateral distance of a shoulder / hip keypoint from the
  body's midline (adults: 0.10-0.12 x height and about 0.06 x height);
* ``com_lateral_offset`` [m]: a constant shift of the CoM to the user's left (0 for a symmetric body);
* ``com_trunk_fraction`` in [0, 1]: where a frame has votes from both the hips and the upper trunk (neck,
  shoulders), the CoM is this fraction of the way from the hips' votes (their median) to the upper trunk's.
  A trunk that leans forward carries the shoulders forward far more than the CoM (the CoM sits low in the
  trunk, a little above the hips), so the plain median of the votes (an upper vote whenever those are the
  majority) follows the lean; the fraction follows it by its own share. With votes of one group only, their
  median. 0.5 is close to the plain median of a full set; a fitted value lies below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EllipsoidBodyModel:
    """Keypoint-to-CoM offsets; see the module docstring (the fields are named as the parameters that set
    them). Lengths in metres."""

    com_depth_offset_upper: float = 0.071
    com_depth_offset_hips: float = 0.04
    shoulder_half_width: float = 0.155
    hip_half_width: float = 0.095
    com_lateral_offset: float = 0.0
    com_trunk_fraction: float = 0.391

    def offset(self, name: str) -> np.ndarray | None:
        """The planar vector (2,) [m] from keypoint ``name`` to the CoM in base_link, or None for a keypoint
        that is not a torso keypoint."""
        up, hip, ws, wh, lat = (self.com_depth_offset_upper, self.com_depth_offset_hips, self.shoulder_half_width,
                                self.hip_half_width, self.com_lateral_offset)
        table = {
            "neck": (-up, lat),
            "left_shoulder": (-up, lat - ws),
            "right_shoulder": (-up, lat + ws),
            "left_hip": (-hip, lat - wh),
            "right_hip": (-hip, lat + wh),
        }
        v = table.get(name)
        return None if v is None else np.array(v, dtype=float)

    def offsets(self, names: tuple[str, ...]) -> np.ndarray:
        """The offsets (N, 2) [m] of torso keypoints ``names``, in their order."""
        return np.array([self.offset(n) for n in names], dtype=float).reshape(-1, 2)

    def votes(self, points: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """CoM votes (N, 2) [m]: each keypoint's planar base_link position (N, 3) moved by its offset."""
        return np.asarray(points, dtype=float)[:, :2] + self.offsets(names)

    def combine(self, votes: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """The CoM (2,) [m] from consistent votes (N, 2) of keypoints ``names``: hips +
        ``com_trunk_fraction`` x (upper trunk - hips) of the two groups' medians where both groups voted, else
        the votes' median."""
        hips = np.array([n.endswith("_hip") for n in names])
        if hips.any() and not hips.all():
            h, u = _median(votes[hips]), _median(votes[~hips])
            return h + self.com_trunk_fraction * (u - h)
        return _median(votes)


def _median(a: np.ndarray) -> np.ndarray:
    """Per-column median of a small (n, k) array (np.median's overhead dominates at n <= 5)."""
    s = np.sort(a, axis=0)
    n = s.shape[0]
    return 0.5 * (s[(n - 1) // 2] + s[n // 2])
