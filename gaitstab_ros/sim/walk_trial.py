"""A simulated walk as a ``mocap.LandmarkTrial``: the same gait statistics and labels run on real and simulated
walks (``gaitstats``), so the realism table compares like with like.

The walk's markers are placed where a lab's would be: heel and toe at the foot's sole points, knee and ankle
at the joint centres, hip joint centres, shoulders; the CoM is the walker's segmental CoM.
"""

from __future__ import annotations

import numpy as np

from gaitstab_ros.sim.mocap import LandmarkTrial
from gaitstab_ros.sim.gait_walker import KinematicWalk


def walk_to_trial(traj: KinematicWalk, name: str = "sim", t0: float = 1.0, t1: float | None = None) -> tuple[LandmarkTrial, np.ndarray]:
    """The walk between ``t0`` and ``t1`` [s] as a landmark trial in its own walk frame (x along the corridor),
    with its contacts as events, and the CoM (N, 3)."""
    t1 = traj.t[-1] if t1 is None else t1
    keep = (traj.t >= t0) & (traj.t <= t1)
    pts = {}
    for side in ("left", "right"):
        for nm in ("hip", "knee", "ankle", "heel", "toe"):
            pts[f"{nm}_{side}"] = traj.points[f"{nm}_{side}"][keep]
        pts[f"shoulder_{side}"] = traj.points[f"shoulder_{side}"][keep]
    pts["pelvis"] = traj.points["pelvis"][keep]
    t = traj.t[keep] - traj.t[keep][0]
    events = []
    c = traj.contact[keep]
    for k, side in enumerate(("left", "right")):
        on = np.flatnonzero(c[1:, k] & ~c[:-1, k]) + 1
        off = np.flatnonzero(~c[1:, k] & c[:-1, k]) + 1
        events += [(float(t[i]), side, "strike") for i in on] + [(float(t[i]), side, "off") for i in off]
    events.sort()
    trial = LandmarkTrial(name, t, pts, height=traj.subject.body.height, mass=traj.subject.body.mass,
                          events=events, source=f"simulated {traj.subject.profile.name}")
    return trial, traj.com3[keep]
