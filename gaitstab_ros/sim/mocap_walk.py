"""Real motion capture as the walk of a simulated session: ``gaitstab simulate --from-mocap FILE``.

A marker trial (.trc, .c3d, zipped .c3d; ``mocap.load_trial``) or an OpenSim joint-angle file (.mot, .sto) is
turned into a ``gait_walker.KinematicWalk`` (the API ``session.simulate_session(walk=...)`` reads), so the LRF,
the RGB-D camera and the ground truth (phases, CoM-BoS margins, labels) are made from real kinematics exactly
as from a simulated walk.

Frames: the trial's walk frame (``mocap.to_walk_frame``: x the direction of progression, y left, z up, floor
z = 0, pelvis starting at x = y = 0) is taken as ``odom``. The rollator (base_link, heading 0) follows the
walker at the rollator geometry of the sensor setup: its x is the CoM's x smoothed over about a stride
(``FOLLOW_WINDOW``; linear trends kept at the ends), plus ``distance - laser_x`` so that the CoM stays the
profile's ``distance`` behind the LRF on average; its y is the pelvis's y smoothed over ``LATERAL_WINDOW``.
Hands are always on the handles, there are no scripted events (``events`` = 0).

Marker trials (``walk_from_trial``):

* hip joint centres from the pelvis markers (Harrington, in ``mocap``); knee and ankle joint centres from the
  lateral epicondyle / malleolus markers moved medially (along the hip-to-hip axis, horizontal) by
  ``KNEE_HALF_WIDTH`` / ``ANKLE_HALF_WIDTH`` of body height (half of typical knee and ankle widths, so the
  LRF's shank ellipse is centred on the tibia, not on the skin marker);
* heel and toe from the markers; the ball (metatarsal heads) at 0.75 of the way from heel to toe (the
  walker's foot: heel -0.25, ball 0.50, toe 0.75 foot lengths from the ankle);
* shoulders from acromion markers when the file has them, trunk direction from their midpoint over the
  pelvis; neck and nose placed on that trunk axis with Winter's heights (``profiles.Body``). Without shoulder
  markers (lower-limb marker sets, e.g. Plug-in-Gait lower body) the trunk is taken upright over the pelvis,
  turned with the hips (``KinematicWalk.cycle`` then says so);
* the CoM is ``gaitstats.segmental_com`` of those points (Winter's segment table);
* contacts: the file's events (force plates, C3D events) where they exist, completed by kinematic detection
  (Zeni et al. 2008, ``gaitstats.detect_contacts``) for the strikes and offs they lack (``trial_contacts``);
* every trajectory is low-passed at ``CUTOFF`` Hz (zero lag) and resampled onto the walker's 10 ms grid.

Joint-angle files (``walk_from_angles``): the gait2392 chain of ``kinematics`` is driven by the file's angles
with segment lengths from ``height``; a file holding one periodic gait cycle (first and last rows alike) is
repeated to at least ``REPEAT_DURATION`` s. The pelvis's horizontal path is the file's ``pelvis_tx``/``tz``
when it has them and they travel; otherwise, and for the height always, the body follows its loaded foot
(the walker's anchor: the load-weighted stance foot's contact point stays still), with contacts from Zeni's
method on the pelvis-relative feet.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaitstab_ros.sim import gaitstats
from gaitstab_ros.sim import kinematics as kin
from gaitstab_ros.sim.gait_walker import DT, KinematicWalk, _smooth, _toe_joint, anchor_pelvis
from gaitstab_ros.sim.mocap import JointAngleTrial, LandmarkTrial, MocapError, load_trial
from gaitstab_ros.sim.profiles import Body, Subject, get_profile, make_subject
from gaitstab_ros.sim.walker import Strike

LEFT, RIGHT = 0, 1
SIDES = ("left", "right")
PROFILE = "healthy"          # the profile a recorded subject is filed under (no scripted events)
DISTANCE_PROFILE = "stumbling"  # the sample bag's profile: its usual CoM -> LRF distance is used
DEFAULT_MASS = 70.0          # [kg] when the file does not say
CUTOFF = 8.0                 # [Hz] low-pass of the marker trajectories
FOLLOW_WINDOW = 1.2          # [s] the rollator's x: the CoM's x averaged over about a stride
LATERAL_WINDOW = 2.0         # [s] the rollator's y: the pelvis's y averaged
KNEE_HALF_WIDTH = 0.029      # [body heights] lateral knee marker -> knee joint centre (knee width ~0.058 H)
ANKLE_HALF_WIDTH = 0.020     # [body heights] lateral malleolus marker -> ankle joint centre (~0.040 H)
REPEAT_DURATION = 10.0       # [s] a one-cycle joint-angle file is repeated to at least this long
PERIODIC_DEG = 8.0           # [deg] a joint-angle file whose first and last rows differ less is one cycle
MIN_DURATION = 1.0           # [s] shortest walk a session is made from
MATCH_WINDOW = 0.15          # [s] a detected contact this close to one of the file's is the same contact
LEG_ANGLES = ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle")


# ----------------------------------------------------------------------------------------------------------
# Contacts
# ----------------------------------------------------------------------------------------------------------
def trial_contacts(trial: LandmarkTrial) -> list[tuple[float, str, str]]:
    """The trial's foot contacts ``(t, side, 'strike'|'off')``: its own events (force plates, C3D events)
    completed by kinematic detection (``gaitstats.detect_contacts``) for every strike or off the file does not
    have within ``MATCH_WINDOW`` s (force plates see only the steps that land on them)."""
    own = sorted(trial.events)
    out = list(own)
    for e in gaitstats.detect_contacts(trial):
        if not any(o[1:] == e[1:] and abs(o[0] - e[0]) < MATCH_WINDOW for o in own):
            out.append(e)
    return sorted(out)


def contact_series(contacts, t: np.ndarray) -> np.ndarray:
    """Foot contact (N, 2) [left, right] on the times ``t`` from contact events: down from a strike to the next
    off; before a foot's first event it is in the state that event ends (down before an off), after its last
    in the state that event begins."""
    out = np.zeros((len(t), 2), dtype=bool)
    for k, side in enumerate(SIDES):
        ev = sorted((te, kind) for te, s, kind in contacts if s == side)
        if not ev:
            continue
        state = np.full(len(t), ev[0][1] == "off")
        for te, kind in ev:
            state[t >= te] = kind == "strike"
        out[:, k] = state
    return out


def strikes_from_contact(contact: np.ndarray, t: np.ndarray) -> list[Strike]:
    """Heel strikes with the double support that follows each (until the other foot lifts), and one before the
    walk's start that gives its first samples their phase (so ``phase_at`` is right from t = 0)."""
    n = len(t)
    out: list[Strike] = []
    for side in (LEFT, RIGHT):
        on = np.flatnonzero(contact[1:, side] & ~contact[:-1, side]) + 1
        for i in on:
            j = i
            while j < n and contact[j, 1 - side]:
                j += 1
            out.append(Strike(side, float(t[i]), float(t[min(j, n - 1)] - t[i])))
    c0 = contact[0]
    t_pre = float(t[0]) - 10.0
    if c0[LEFT] and c0[RIGHT]:
        # double support: named after the leading foot, the one that stays down longer
        lift = [int(np.argmax(~contact[:, k])) if (~contact[:, k]).any() else n for k in (LEFT, RIGHT)]
        lead = LEFT if lift[LEFT] > lift[RIGHT] else RIGHT
        other_lift = lift[1 - lead]
        out.append(Strike(lead, t_pre, float(t[min(other_lift, n - 1)]) - t_pre))
    else:
        out.append(Strike(LEFT if c0[LEFT] or not c0[RIGHT] else RIGHT, t_pre, 0.0))
    out.sort(key=lambda s: s.t)
    return out


# ----------------------------------------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------------------------------------
def _fill_nan(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """NaN samples of (N, 3) filled by linear interpolation (held at the ends)."""
    x = np.array(x, dtype=float)
    for j in range(x.shape[1]):
        ok = np.isfinite(x[:, j])
        if not ok.all() and ok.any():
            x[~ok, j] = np.interp(t[~ok], t[ok], x[ok, j])
    return x


def _grid(t_end: float) -> np.ndarray:
    return np.round(DT * np.arange(int(np.floor(t_end / DT + 1e-9)) + 1), 9)


def _resample(x: np.ndarray, t: np.ndarray, tg: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(tg, t, x[:, j]) for j in range(x.shape[1])])


def _follow(x: np.ndarray, width_s: float) -> np.ndarray:
    """Moving average over ``width_s`` s, the ends padded by point reflection (a steady trend is kept)."""
    n = max(int(round(width_s / DT)), 1)
    n = min(n, len(x) - 1)
    if n <= 1:
        return x.copy()
    pad = np.concatenate([2 * x[0] - x[n:0:-1], x, 2 * x[-1] - x[-2:-n - 2:-1]])
    return np.convolve(pad, np.ones(n) / n, mode="same")[n:-n]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def _upper_body(world: dict, body: Body, shoulders: bool) -> tuple[np.ndarray, np.ndarray]:
    """Adds ``neck``, ``nose`` (and, without shoulder markers, ``shoulder_*``) to ``world``; returns the trunk
    pitch and roll (N,) [rad] from the trunk's up axis."""
    pelvis = world["pelvis"]
    n = len(pelvis)
    hips = world["hip_left"] - world["hip_right"]
    if shoulders:
        sh_mid = (world["shoulder_left"] + world["shoulder_right"]) / 2
        up = _unit(sh_mid - pelvis)
        lat = world["shoulder_left"] - world["shoulder_right"]
    else:
        up = np.tile([0.0, 0.0, 1.0], (n, 1))
        lat = hips * np.array([1.0, 1.0, 0.0])
        sh_mid = pelvis + (body.shoulder_height - body.leg_length) * up
    lat = _unit(lat - np.sum(lat * up, axis=1, keepdims=True) * up)
    fwd = np.cross(lat, up)
    if not shoulders:
        world["shoulder_left"] = sh_mid + (body.shoulder_width / 2) * lat
        world["shoulder_right"] = sh_mid - (body.shoulder_width / 2) * lat
    world["neck"] = sh_mid + (body.neck_height - body.shoulder_height) * up
    world["nose"] = world["neck"] + (body.nose_height - body.neck_height) * up + 0.09 * body.height / 1.65 * fwd
    return np.arctan2(up[:, 0], up[:, 2]), np.arctan2(up[:, 1], up[:, 2])


def _assemble(subject: Subject, t: np.ndarray, world: dict, com3: np.ndarray, pitch, roll, contact: np.ndarray,
              laser_x: float, distance: float, name: str) -> KinematicWalk:
    """The ``KinematicWalk`` of a real walk: the rollator following at the rollator geometry, hands on, no events."""
    n = len(t)
    if n * DT < MIN_DURATION:
        raise MocapError(f"{name}: {n * DT:.2f} s of walking, at least {MIN_DURATION} s are needed")
    if not (contact[:, 0].any() and contact[:, 1].any()) or (contact.all(axis=1).all()):
        raise MocapError(f"{name}: no foot contacts found for both feet: not a walking trial")
    com_vel = np.gradient(com3[:, :2], DT, axis=0)
    rx = _follow(com3[:, 0], FOLLOW_WINDOW) - laser_x + distance
    ry = _follow(world["pelvis"][:, 1], LATERAL_WINDOW)
    rv = np.gradient(rx, DT)
    return KinematicWalk(subject, t, world, com3, com_vel, np.asarray(pitch, float), np.asarray(roll, float),
                         np.column_stack([rx, ry]), rv, np.ones(n, bool), np.zeros(n, np.uint8), contact,
                         strikes_from_contact(contact, t), name)


# ----------------------------------------------------------------------------------------------------------
# Marker trials
# ----------------------------------------------------------------------------------------------------------
def walk_from_trial(trial: LandmarkTrial, subject: Subject, laser_x: float = -0.25,
                    distance: float | None = None) -> KinematicWalk:
    """A marker trial (walk frame) as a ``KinematicWalk`` of ``subject`` (see the module docstring)."""
    distance = get_profile(DISTANCE_PROFILE).distance if distance is None else distance
    where = Path(trial.source).name if trial.source else trial.name
    body = subject.body
    need = [f"{nm}_{s}" for nm in ("hip", "knee", "ankle", "heel", "toe") for s in SIDES]
    missing = [k for k in need if k not in trial.points]
    if missing:
        raise MocapError(f"{where}: missing landmarks: {', '.join(missing)}")
    contacts = trial_contacts(trial)
    t = trial.t
    rate = trial.rate
    pts = {k: gaitstats.lowpass(_fill_nan(v, t), rate, CUTOFF) for k, v in trial.points.items()}
    tg = _grid(float(t[-1]))
    pts = {k: _resample(v, t, tg) for k, v in pts.items()}
    world = {}
    medial = _unit((pts["hip_right"] - pts["hip_left"]) * np.array([1.0, 1.0, 0.0]))  # left -> right
    for side, sign in (("left", 1.0), ("right", -1.0)):
        world[f"hip_{side}"] = pts[f"hip_{side}"]
        world[f"knee_{side}"] = pts[f"knee_{side}"] + sign * KNEE_HALF_WIDTH * body.height * medial
        world[f"ankle_{side}"] = pts[f"ankle_{side}"] + sign * ANKLE_HALF_WIDTH * body.height * medial
        heel, toe = pts[f"heel_{side}"], pts[f"toe_{side}"]
        world[f"heel_{side}"], world[f"toe_{side}"] = heel, toe
        world[f"ball_{side}"] = heel + 0.75 * (toe - heel)
    world["pelvis"] = (world["hip_left"] + world["hip_right"]) / 2
    shoulders = "shoulder_left" in pts and "shoulder_right" in pts
    if shoulders:
        world["shoulder_left"], world["shoulder_right"] = pts["shoulder_left"], pts["shoulder_right"]
    pitch, roll = _upper_body(world, body, shoulders)
    com_trial = LandmarkTrial(trial.name, tg, {k: world[k] for k in world if k != "nose"}, height=body.height)
    com3 = gaitstats.segmental_com(com_trial)
    contact = contact_series(contacts, tg)
    name = f"mocap:{where}" + ("" if shoulders else " (no shoulder markers: trunk upright over the pelvis)")
    return _assemble(subject, tg, world, com3, pitch, roll, contact, laser_x, distance, name)


# ----------------------------------------------------------------------------------------------------------
# Joint-angle files
# ----------------------------------------------------------------------------------------------------------
def walk_from_angles(trial: JointAngleTrial, subject: Subject, laser_x: float = -0.25,
                     distance: float | None = None, repeat_to: float = REPEAT_DURATION) -> KinematicWalk:
    """An OpenSim joint-angle trial as a ``KinematicWalk`` of ``subject`` (see the module docstring)."""
    distance = get_profile(DISTANCE_PROFILE).distance if distance is None else distance
    body = subject.body
    need = [f"{a}_{s}" for a in LEG_ANGLES for s in ("l", "r")]
    missing = [a for a in need if a not in trial.angles]
    if missing:
        raise MocapError(f"{trial.name}: missing joint angles: {', '.join(missing)} (OpenSim gait2392 names)")
    t = trial.t - trial.t[0]
    period = float(t[-1])
    if period <= 0:
        raise MocapError(f"{trial.name}: its times do not increase")
    seam = max(abs(float(np.degrees(trial.angles[a][-1] - trial.angles[a][0]))) for a in need)
    periodic = seam < PERIODIC_DEG and period < 3.0
    if periodic:
        cycles = max(1, int(np.ceil(repeat_to / period)))
        tg = _grid(cycles * period)

        def series(v):  # the seam's mismatch spread over the cycle, so the repeats join smoothly
            v = np.asarray(v, float)
            v = v - (v[-1] - v[0]) * t / period
            return np.interp(tg, t[:-1], v[:-1], period=period)
    else:
        cycles = 1
        tg = _grid(period)

        def series(v):
            return np.interp(tg, t, np.asarray(v, float))
    a = {k: series(trial.angles[k]) if k in trial.angles else np.zeros(len(tg))
         for k in (*need, "pelvis_tilt", "pelvis_list", "pelvis_rotation",
                   "lumbar_extension", "lumbar_bending", "lumbar_rotation")}
    rp = kin.pelvis_rotation(a["pelvis_tilt"], a["pelvis_list"], a["pelvis_rotation"])
    legs = [kin.leg_points(body, rp, s, *(a[f"{nm}_{s}"] for nm in LEG_ANGLES), subject.profile.toe_out)
            for s in ("l", "r")]
    pts = {f"{nm}_{side}": getattr(leg, nm).copy() for side, leg in zip(SIDES, legs)
           for nm in ("hip", "knee", "ankle", "heel", "ball", "toe")}
    for side in SIDES:
        _toe_joint(pts[f"ball_{side}"], pts[f"toe_{side}"], pts[f"heel_{side}"], body.foot_length)
    rel = LandmarkTrial(trial.name, tg, {**pts, "pelvis": np.zeros((len(tg), 3))}, height=body.height)
    contacts = gaitstats.detect_contacts(rel)
    contact = contact_series(contacts, tg)
    # the body follows its loaded foot (as the walker's)
    anchored = anchor_pelvis(pts, contact, tg)
    xy, z = anchored[:, :2], anchored[:, 2]
    tx, tz = trial.translations.get("pelvis_tx"), trial.translations.get("pelvis_tz")
    source = "anchored on the stance foot"
    if tx is not None and float(np.ptp(tx)) > 0.3:
        x = np.interp(tg, t, tx - tx[0]) if not periodic else \
            np.interp(tg, t[:-1], (tx - tx[0])[:-1] - (tx[-1] - tx[0]) * t[:-1] / period, period=period) \
            + (tx[-1] - tx[0]) * tg / period
        y = -np.interp(tg, t, tz - tz[0]) if tz is not None and not periodic else np.zeros(len(tg))
        xy = np.column_stack([x, y])
        source = "pelvis_tx/tz of the file"
    pelvis = np.column_stack([xy, z])
    pelvis[:, 1] -= _smooth(_smooth(pelvis[:, 1], 6.0), 6.0)  # the user keeps to the corridor's middle
    world = {k: v + pelvis for k, v in pts.items()}
    world["pelvis"] = pelvis
    axes = kin.trunk_axes(rp, a["lumbar_extension"], a["lumbar_bending"], a["lumbar_rotation"])
    up, lat = axes[..., 2], axes[..., 1]
    sh_mid = pelvis + (body.shoulder_height - body.leg_length) * up
    world["shoulder_left"] = sh_mid + (body.shoulder_width / 2) * lat
    world["shoulder_right"] = sh_mid - (body.shoulder_width / 2) * lat
    pitch, roll = _upper_body(world, body, True)
    legs_w = tuple(kin.LegPoints(*(world[f"{nm}_{side}"] for nm in ("hip", "knee", "ankle", "heel", "ball", "toe")))
                   for side in SIDES)
    com3 = kin.segmental_com(body, pelvis, sh_mid, legs_w)
    name = f"mocap:{trial.name} (joint angles, {cycles} cycle{'s' if cycles > 1 else ''}, pelvis {source})"
    return _assemble(subject, tg, world, com3, pitch, roll, contact, laser_x, distance, name)


# ----------------------------------------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------------------------------------
def subject_id(path) -> str:
    """A bag-name-safe subject id from a file name (``kineticstoolkit_walk.c3d.zip`` -> ``kineticstoolkit_walk``)."""
    name = Path(path).name
    for suf in (".zip", ".c3d", ".trc", ".mot", ".sto"):
        if name.lower().endswith(suf):
            name = name[: -len(suf)]
    return re.sub(r"[^0-9A-Za-z_-]+", "_", name).strip("_") or "mocap"


def load_walk(path, height: float | None = None, laser_x: float = -0.25, distance: float | None = None,
              mass: float | None = None) -> tuple[KinematicWalk, dict]:
    """The walk of a recording (.trc, .c3d, .zip, .mot, .sto) and what was taken from where (for the manifest).

    ``height`` [m] overrides the file's; a marker file without one gets it from its leg length
    (``gaitstats.body_height``); a joint-angle file needs it. Raises ``MocapError`` (one line, naming the file
    and what is missing) for files it cannot use.
    """
    path = Path(path)
    if not path.is_file():
        raise MocapError(f"{path}: no such file")
    if height is not None and not 0.5 < height < 2.5:
        raise MocapError(f"height {height} m is not a body height (0.5-2.5 m)")
    trial = load_trial(path, height)
    sid = subject_id(path)
    if isinstance(trial, JointAngleTrial):
        if height is None:
            raise MocapError(f"{path.name}: a joint-angle file has no body height: give one (--height H, metres)")
        subject = make_subject(sid, PROFILE, height, mass or DEFAULT_MASS)
        walk = walk_from_angles(trial, subject, laser_x, distance)
        info = {"kind": "joint angles", "height_from": "given"}
    else:
        h = height if height is not None else trial.height
        h_from = "given" if height is not None else "file" if trial.height else "leg length"
        if h is None:
            h = gaitstats.body_height(trial)
        subject = make_subject(sid, PROFILE, float(h), mass or trial.mass or DEFAULT_MASS)
        walk = walk_from_trial(trial, subject, laser_x, distance)
        info = {"kind": "markers", "height_from": h_from, "file_events": len(trial.events)}
    info.update(source=str(path), walk=walk.cycle, duration=float(walk.t[-1]), height=subject.body.height,
                mass=subject.body.mass, distance=float(get_profile(DISTANCE_PROFILE).distance if distance is None
                                                       else distance),
                mean_speed=float((walk.com3[-1, 0] - walk.com3[0, 0]) / walk.t[-1]))
    return walk, info


def simulate_mocap(path, out, height: float | None = None, seed: int = 0, setup=None, progress=None, loaded=None):
    """Write the bag of a recording's walk to ``out/<id>_healthy/`` and ``out/manifest.json``; returns the
    manifest (the normal ``simulate`` manifest plus a ``mocap`` entry describing the source) and the session's
    summary (its ground-truth arrays in ``summary._gt``). ``loaded``: ``load_walk``'s answer when the caller
    already has it (made with the same setup's laser position)."""
    import json

    from gaitstab_ros.sim.dataset import MANIFEST, bag_name, make_manifest
    from gaitstab_ros.sim.session import SensorSetup, simulate_session

    setup = SensorSetup() if setup is None else setup
    walk, info = load_walk(path, height, laser_x=setup.rollator.laser.x) if loaded is None else loaded
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    subj = walk.subject
    s = simulate_session(subj, float(walk.t[-1]), seed, out / bag_name(subj), setup, progress, walk=walk)
    s.bag = bag_name(subj)
    manifest = make_manifest([s], seed, setup)
    manifest["generator"] = "gaitstab simulate --from-mocap"
    manifest["mocap"] = info
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
    return manifest, s
