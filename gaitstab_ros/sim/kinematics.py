"""Forward kinematics of the walker's body: pelvis, thighs, shanks, feet and trunk from joint angles.

The chain follows OpenSim's gait2392 joint conventions (so that real ``.mot`` joint angles drive it
unchanged): pelvis rotations tilt (about the lateral axis), list (about the forward axis), rotation (about
the vertical axis), in that order; hip flexion, adduction, rotation; knee and ankle about the lateral axis.
OpenSim's frame (x forward, y up, z right) is converted to the walk frame (x forward, y left, z up) on the way
out. Segment lengths come from body height with Winter's proportions (``profiles.Body``).

Everything is vectorised over time: angles are arrays (N,) [rad], positions come back as (N, 3) [m] relative
to the pelvis origin (the midpoint of the hip joint centres), in the walk frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.sim.profiles import Body

# Foot points along the foot's long axis, as fractions of the foot length from the ankle joint: the ankle
# sits a quarter of the foot length in front of the heel; the ball (metatarsal heads) and the toe tip.
FOOT_HEEL, FOOT_BALL, FOOT_TOE = -0.25, 0.50, 0.75

# Winter (2009), Table 4.1: segment mass fractions and the CoM's distance from the proximal joint as a
# share of the segment length. HAT = head, arms and trunk, segment "greater trochanter / glenohumeral joint":
# its CoM lies 0.626 of the way from the greater trochanter (the proximal end, listed first as for the thigh)
# up to the shoulders. (Read the other way round, 0.374 up, the HAT's CoM would sit below the trunk's own
# mid-point, 0.50 / 0.50 in the same table, although the head lies above it; and the whole-body CoM would come
# out at 0.535 H instead of 0.58 H.)
MASS_HAT, MASS_THIGH, MASS_SHANK, MASS_FOOT = 0.678, 0.100, 0.0465, 0.0145
COM_HAT_FROM_HIP, COM_THIGH, COM_SHANK = 0.626, 0.433, 0.433

_OS_TO_WALK = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # walk <- OpenSim


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _apply(r: np.ndarray, v) -> np.ndarray:
    return np.einsum("nij,nj->ni", r, np.broadcast_to(np.asarray(v, dtype=float), r.shape[:-1]))


def _walk(v: np.ndarray) -> np.ndarray:
    return v @ _OS_TO_WALK.T


@dataclass
class LegPoints:
    """One leg's joints and foot points (N, 3) [m], relative to the pelvis origin, walk frame."""

    hip: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    heel: np.ndarray
    ball: np.ndarray
    toe: np.ndarray


def pelvis_rotation(tilt, list_, rot) -> np.ndarray:
    """OpenSim pelvis orientation (N, 3, 3): tilt, then list, then rotation."""
    return _rz(np.asarray(tilt, float)) @ _rx(np.asarray(list_, float)) @ _ry(np.asarray(rot, float))


def leg_points(body: Body, r_pelvis: np.ndarray, side: str, flexion, adduction, rotation, knee, ankle,
               toe_out: float = 0.0) -> LegPoints:
    """Forward kinematics of one leg (``side`` ``"r"`` or ``"l"``) for the pelvis orientation ``r_pelvis``.

    ``toe_out`` [rad] turns the foot outwards about the shank axis (the foot progression angle that the
    simplified ankle would otherwise not have).
    """
    sign = 1.0 if side == "r" else -1.0  # OpenSim mirrors the left leg's adduction and rotation axes
    flexion, adduction, rotation = (np.asarray(a, float) for a in (flexion, adduction, rotation))
    knee, ankle = np.asarray(knee, float), np.asarray(ankle, float)
    hip = _apply(r_pelvis, [0.0, 0.0, sign * body.hip_width / 2])
    r_thigh = r_pelvis @ _rz(flexion) @ _rx(sign * adduction) @ _ry(sign * rotation)
    knee_p = hip + _apply(r_thigh, [0.0, -body.thigh_length, 0.0])
    r_shank = r_thigh @ _rz(knee)
    ankle_p = knee_p + _apply(r_shank, [0.0, -body.shank_length, 0.0])
    r_foot = r_shank @ _ry(np.full_like(knee, sign * toe_out)) @ _rz(ankle)
    fl, ah = body.foot_length, body.ankle_height
    pts = [ankle_p + _apply(r_foot, [f * fl, -ah, 0.0]) for f in (FOOT_HEEL, FOOT_BALL, FOOT_TOE)]
    return LegPoints(_walk(hip), _walk(knee_p), _walk(ankle_p), *(_walk(p) for p in pts))


def trunk_axes(r_pelvis: np.ndarray, extension, bending, rotation) -> np.ndarray:
    """Trunk orientation (N, 3, 3) in the walk frame: columns forward, left, up."""
    r = r_pelvis @ _rz(np.asarray(extension, float)) @ _rx(np.asarray(bending, float)) @ _ry(np.asarray(rotation, float))
    # OpenSim body axes x forward, y up, z right -> walk-frame forward, left (-z), up (y)
    cols = np.stack([r[..., :, 0], -r[..., :, 2], r[..., :, 1]], axis=-1)
    return np.einsum("ij,njk->nik", _OS_TO_WALK, cols)


def segmental_com(body: Body, hip_mid: np.ndarray, shoulder_mid: np.ndarray, legs: tuple[LegPoints, LegPoints]) -> np.ndarray:
    """Whole-body CoM (N, 3) from Winter's segment masses (any common origin; arms lumped into HAT)."""
    com = MASS_HAT * (hip_mid + COM_HAT_FROM_HIP * (shoulder_mid - hip_mid))
    for leg in legs:
        com = com + MASS_THIGH * (leg.hip + COM_THIGH * (leg.knee - leg.hip))
        com = com + MASS_SHANK * (leg.knee + COM_SHANK * (leg.ankle - leg.knee))
        com = com + MASS_FOOT * (leg.heel + leg.toe) / 2
    return com / (MASS_HAT + 2 * (MASS_THIGH + MASS_SHANK + MASS_FOOT))
