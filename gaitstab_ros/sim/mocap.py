"""Readers for real gait recordings: OpenSim joint angles (.mot/.sto), marker trials (.trc, .c3d, zipped .c3d).

Units and frames (REP-103): metres, seconds, radians. A marker trial comes back as a ``LandmarkTrial`` in the
*walk frame*: x the direction of progression, y left, z up, z = 0 at the floor as seen by the foot markers
(see ``walk_frame``), x = y = 0 at the pelvis's first position. Marker names of both common schemes are
understood (Rajagopal/OpenSim ``R.Knee`` style and Vicon Plug-in-Gait ``RKNE`` style, case-insensitive, with
an optional ``Subject:`` prefix) and mapped to standard landmark names (``LANDMARKS``).

Hip joint centres are estimated from the pelvis markers with the regression of Harrington et al. 2007
(J Biomech 40:595-602), which predicted the hip centre best of the published regressions in their MRI
validation: from the ASIS midpoint, in the pelvis frame (x anterior, y superior, z lateral),
x = -0.24 PD - 9.9 mm, y = -0.30 PW - 10.9 mm, z = +-(0.33 PW + 7.3 mm), with PW the inter-ASIS distance and
PD the distance from the ASIS midpoint to the PSIS midpoint (or sacral marker).

Only numpy here; ezc3d is imported inside ``read_c3d``.
"""

from __future__ import annotations

import re
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class MocapError(ValueError):
    """A recording that cannot be read or lacks what the analysis needs (the message names the file)."""


# ----------------------------------------------------------------------------------------------------------
# Trials
# ----------------------------------------------------------------------------------------------------------
@dataclass
class JointAngleTrial:
    """Joint angles of an OpenSim motion file: ``t`` [s] as in the file, ``angles`` [rad] keyed by the OpenSim
    coordinate names (``hip_flexion_r`` ...), ``translations`` [m] (``pelvis_tx/ty/tz``) when present."""

    name: str
    t: np.ndarray
    angles: dict[str, np.ndarray]
    translations: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class LandmarkTrial:
    """Landmark trajectories in the walk frame (x forward, y left, z up, floor z = 0), ``t`` [s] from 0.

    ``points`` maps standard landmark names (``LANDMARKS``) to (N, 3) arrays [m]; ``height`` [m] and ``mass``
    [kg] of the subject when known; ``events`` the file's own foot contacts as ``(t, 'left'|'right',
    'strike'|'off')`` on the same clock as ``t``; ``source`` where it came from.
    """

    name: str
    t: np.ndarray
    points: dict[str, np.ndarray]
    height: float | None = None
    mass: float | None = None
    events: list[tuple[float, str, str]] = field(default_factory=list)
    source: str = ""

    @property
    def rate(self) -> float:
        """Sampling rate [Hz] (from the median time step)."""
        return 1.0 / float(np.median(np.diff(self.t)))


# ----------------------------------------------------------------------------------------------------------
# Marker names
# ----------------------------------------------------------------------------------------------------------
# Marker stems per bilateral landmark: Plug-in-Gait first, then Rajagopal/OpenSim and other common spellings.
_STEMS = {
    "asis": ("ASI", "ASIS"),
    "psis": ("PSI", "PSIS"),
    "knee": ("KNE", "Knee", "LatKnee", "KneeLat", "LFE"),
    "ankle": ("ANK", "Ankle", "LatAnkle", "AnkleLat", "LMAL"),
    "heel": ("HEE", "Heel", "HEL", "CAL"),
    "toe": ("TOE", "Toe", "Toes", "MT2"),
    "mt5": ("MT5", "5MT", "MH5", "VMH"),
    "shoulder": ("SHO", "Shoulder", "ACR", "Acromion"),
}
_SINGLE = {"sacrum": ("SACR", "S2", "Sacrum", "SAC"), "vertex": ("Vertex", "TopHead", "HeadTop", "VERT")}
REQUIRED_LEGS = ("knee", "ankle", "heel", "toe")
OPTIONAL = ("mt5", "shoulder")
LANDMARKS = tuple(f"{s}_{side}" for s in ("asis", "psis", "hip", "knee", "ankle", "heel", "toe", "mt5", "shoulder")
                  for side in ("left", "right")) + ("sacrum", "pelvis", "vertex")

MAX_GAP = 0.1  # [s] longest gap filled by linear interpolation
SNAP_DEG = 3.0  # [deg] a progression direction this close to a lab axis is taken to be that axis


def _norm(label: str) -> str:
    """Comparable form of a marker label: no subject prefix, no separators, lower case."""
    return re.sub(r"[^0-9a-z]", "", label.split(":")[-1].lower())


def _candidates(landmark: str) -> list[str]:
    """Display names of the markers accepted for a landmark (``knee_left`` -> LKNE, L.Knee, ...)."""
    if landmark in _SINGLE:
        return list(_SINGLE[landmark])
    stem, side = landmark.rsplit("_", 1)
    p = side[0].upper()
    return [f"{p}{s}" if s.isupper() else f"{p}.{s}" for s in _STEMS[stem]]


def _match(labels: list[str], landmark: str) -> int | None:
    """Index of the first label that names ``landmark`` (also ``Left``/``Right`` prefixes, side suffixes)."""
    index = {}
    for i, lab in enumerate(labels):
        index.setdefault(_norm(lab), i)
    if landmark in _SINGLE:
        forms = [_norm(s) for s in _SINGLE[landmark]]
    else:
        stem, side = landmark.rsplit("_", 1)
        forms = [f"{pre}{_norm(s)}" for s in _STEMS[stem] for pre in (side[0], side)]
        forms += [f"{_norm(s)}{suf}" for s in _STEMS[stem] for suf in (side[0], side)]
    for f in forms:
        if f in index:
            return index[f]
    return None


# ----------------------------------------------------------------------------------------------------------
# Markers -> landmarks (shared by the TRC and C3D readers)
# ----------------------------------------------------------------------------------------------------------
def _missing_rows(x: np.ndarray) -> np.ndarray:
    """Frames where a marker is absent: NaN, or exactly (0, 0, 0), which C3D and TRC writers use for gaps."""
    return ~np.all(np.isfinite(x), axis=1) | np.all(x == 0.0, axis=1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    x = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(x))
    return list(zip(edges[::2], edges[1::2]))


def _fill(x: np.ndarray, max_frames: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Linearly interpolate interior gaps of at most ``max_frames`` samples; the other gaps stay NaN."""
    x = np.array(x, dtype=float)
    miss = _missing_rows(x)
    x[miss] = np.nan
    left = []
    for a, b in _runs(miss):
        if a == 0 or b == len(x) or b - a > max_frames:
            left.append((a, b))
            continue
        w = (np.arange(a, b) - (a - 1)) / (b - (a - 1))
        x[a:b] = x[a - 1] + w[:, None] * (x[b] - x[a - 1])
    return x, left


def trial_from_markers(name: str, t: np.ndarray, labels: list[str], xyz: np.ndarray, *, height: float | None = None,
                       mass: float | None = None, events=(), source: str = "") -> LandmarkTrial:
    """A ``LandmarkTrial`` from raw markers ``xyz`` (N, M, 3) [m] in any right-handed lab frame.

    Finds the landmarks among ``labels``, trims leading and trailing frames in which a required marker is
    missing, fills gaps up to ``MAX_GAP`` by linear interpolation (longer gaps of a required marker raise
    ``MocapError``; an optional landmark missing in more than half the frames is dropped, its other gaps
    stay NaN), turns everything into the walk frame (``walk_frame``) and adds the hip joint centres and the
    pelvis centre. ``t`` [s] is shifted to start at 0 after trimming, and ``events`` (same clock as ``t``)
    with it.
    """
    where = Path(source).name if source else name  # for the messages
    t = np.asarray(t, dtype=float)
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 3 or xyz.shape[0] != len(t) or xyz.shape[1] != len(labels) or xyz.shape[2] != 3:
        raise MocapError(f"{where}: marker array {xyz.shape} does not match {len(t)} frames x {len(labels)} markers")
    found = {lm: _match(labels, lm) for lm in
             [f"{s}_{side}" for s in ("asis", "psis", *REQUIRED_LEGS, *OPTIONAL) for side in ("left", "right")]
             + ["sacrum", "vertex"]}
    posterior = ["psis_left", "psis_right"] if found["psis_left"] is not None and found["psis_right"] is not None \
        else ["sacrum"]
    legs = [f"{s}_{side}" for s in REQUIRED_LEGS for side in ("left", "right")]
    required = ["asis_left", "asis_right", *posterior, *legs]
    missing = [lm for lm in required if found[lm] is None]
    if missing:
        what = "; ".join(f"{lm} (any of {', '.join(_candidates(lm))})" for lm in missing)
        if "sacrum" in missing:
            what += " — or psis_left and psis_right instead of sacrum"
        raise MocapError(f"{where}: missing landmarks: {what}. Marker names are matched case-insensitively, "
                         f"ignoring '.', '_', '-', spaces and a 'Subject:' prefix; the file has {sorted(labels)}")
    raw = {lm: xyz[:, i, :] for lm, i in found.items() if i is not None
           and (lm in required or not lm.startswith(("psis", "sacrum")))}

    # trim the ends where a required marker is not yet (or no longer) seen
    ok = np.all([~_missing_rows(raw[lm]) for lm in required], axis=0)
    if ok.sum() < 3:
        raise MocapError(f"{where}: fewer than 3 frames with all required markers")
    first, last = int(np.argmax(ok)), len(ok) - int(np.argmax(ok[::-1]))
    t0 = t[first]
    t = t[first:last] - t0
    dt = float(np.median(np.diff(t)))
    max_frames = int(np.floor(MAX_GAP / dt + 1e-9))
    pts = {}
    for lm, x in raw.items():
        filled, gaps = _fill(x[first:last], max_frames)
        if gaps and lm in required:
            a, b = gaps[0]
            raise MocapError(f"{where}: landmark {lm} (marker {labels[found[lm]]}) is missing for {(b - a) * dt:.2f} s "
                             f"from t = {t[a]:.2f} s, longer than the {MAX_GAP} s that are interpolated")
        if np.isnan(filled[:, 0]).mean() > 0.5:
            continue
        pts[lm] = filled
    pts = to_walk_frame(pts, where)
    pts.update(hip_centres(pts))
    pelvis = [pts["asis_left"], pts["asis_right"]] + [pts[p] for p in posterior]
    pts["pelvis"] = np.mean(pelvis, axis=0)
    ev = sorted((float(te - t0), side, kind) for te, side, kind in events if t0 - 1e-9 <= te <= t0 + t[-1] + 1e-9)
    return LandmarkTrial(name=name, t=t, points=pts, height=height, mass=mass, events=ev, source=source)


# ----------------------------------------------------------------------------------------------------------
# Frame
# ----------------------------------------------------------------------------------------------------------
def _pelvis_markers(points: dict) -> np.ndarray:
    keys = [k for k in ("asis_left", "asis_right", "psis_left", "psis_right", "sacrum") if k in points]
    return np.nanmean([points[k] for k in keys], axis=0)


def walk_frame(points: dict[str, np.ndarray], name: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` (3, 3) and origin ``o`` (3,) with ``p_walk = (p_lab - o) @ R.T`` (rows of R: walk x, y, z).

    * z: of the six signed lab axes, the one along which the pelvis stands highest above the heel and toe
      markers and varies least (largest mean minus standard deviation of the height difference).
    * x: the principal direction of the pelvis path in the horizontal plane, pointing the way it went;
      when the pelvis moves less than 0.3 m (a static trial, a treadmill) the direction the feet point
      (heel -> toe). Snapped to the nearest lab axis when within ``SNAP_DEG`` of it (walkways are laid along
      a lab axis, and the pelvis's lateral sway tilts the principal direction by a few tenths of a degree);
      a diagonal walk keeps its own direction.
    * y = z x x (right-handed, y left). If the left markers then lie at smaller y than the right ones, the
      recording is mirrored (left-handed lab frame, or swapped side labels): ``MocapError``.
    * z = 0 at the 2nd percentile of the heel and toe marker heights, with nothing taken off: the floor so
      defined lies at the markers' centres in stance, i.e. marker heights in this frame leave out the marker
      radius and the skin (and shoe) under the marker, 1-2 cm barefoot, up to 4-5 cm with shoes; heights
      above the true floor are that much larger. x = y = 0 at the pelvis's first position.
    """
    feet = np.concatenate([points[f"{s}_{side}"] for s in ("heel", "toe") for side in ("left", "right")])
    pelvis = _pelvis_markers(points)
    feet_mean = np.nanmean([points[f"{s}_{side}"] for s in ("heel", "toe") for side in ("left", "right")], axis=0)
    rel = pelvis - feet_mean
    best, up = -np.inf, None
    for k in range(3):
        for sign in (1.0, -1.0):
            h = sign * rel[:, k]
            score = np.nanmean(h) - np.nanstd(h)
            if score > best:
                best, up = score, sign * np.eye(3)[k]
    if best <= 0.2:
        raise MocapError(f"{name}: cannot find the vertical axis: the pelvis is nowhere well above the feet")
    hor = pelvis - np.outer(pelvis @ up, up)
    ok = np.all(np.isfinite(hor), axis=1)
    hor = hor[ok]
    travel = hor[-1] - hor[0]
    if np.linalg.norm(travel) >= 0.3:
        _, _, vt = np.linalg.svd(hor - hor.mean(axis=0), full_matrices=False)
        fwd = vt[0] * np.sign(vt[0] @ travel)
    else:
        fwd = sum(np.nanmean(points[f"toe_{s}"] - points[f"heel_{s}"], axis=0) for s in ("left", "right"))
    fwd = fwd - (fwd @ up) * up
    if np.linalg.norm(fwd) < 1e-6:
        raise MocapError(f"{name}: cannot find the direction of progression")
    x = fwd / np.linalg.norm(fwd)
    k = int(np.argmax(np.abs(x)))
    if abs(x[k]) > np.cos(np.radians(SNAP_DEG)):
        x = np.sign(x[k]) * np.eye(3)[k]
    y = np.cross(up, x)
    r = np.vstack([x, y, up])
    lefts = [points[k] @ y for k in points if k.endswith("_left") and k.replace("_left", "_right") in points]
    rights = [points[k.replace("_left", "_right")] @ y for k in points
              if k.endswith("_left") and k.replace("_left", "_right") in points]
    if np.nanmean(lefts) <= np.nanmean(rights):
        raise MocapError(f"{name}: with z up and x forward the left markers lie right of the right markers: the "
                         "recording is mirrored (left-handed lab frame) or its L/R labels are swapped")
    floor = np.nanpercentile(feet @ up, 2.0)
    o = hor[0] + floor * up
    return r, o


def to_walk_frame(points: dict[str, np.ndarray], name: str = "") -> dict[str, np.ndarray]:
    """``points`` (lab frame, metres) turned into the walk frame (``walk_frame``)."""
    r, o = walk_frame(points, name)
    return {k: (v - o) @ r.T for k, v in points.items()}


def hip_centres(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``hip_left``, ``hip_right`` (N, 3) from the ASIS and PSIS (or sacral) markers, Harrington et al. 2007.

    Pelvis frame (ISB): origin at the ASIS midpoint, z from left to right ASIS, x anterior (towards the ASIS
    midpoint from the PSIS midpoint, made perpendicular to z), y = z x x superior. Works in any frame.
    """
    al, ar = points["asis_left"], points["asis_right"]
    mps = (points["psis_left"] + points["psis_right"]) / 2 if "psis_left" in points else points["sacrum"]
    o = (al + ar) / 2
    pw = np.linalg.norm(ar - al, axis=1, keepdims=True)
    z = (ar - al) / pw
    a = o - mps
    pd = np.linalg.norm(a, axis=1, keepdims=True)
    x = a - np.sum(a * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    base = o + (-0.24 * pd - 0.0099) * x + (-0.30 * pw - 0.0109) * y
    lat = (0.33 * pw + 0.0073) * z
    return {"hip_left": base - lat, "hip_right": base + lat}


# ----------------------------------------------------------------------------------------------------------
# OpenSim motion files
# ----------------------------------------------------------------------------------------------------------
def _read_table(path: Path) -> tuple[str, dict[str, str], list[str], np.ndarray]:
    """(name, header key=values, column names, data (N, C)) of an OpenSim .mot/.sto file."""
    lines = path.read_text(errors="replace").splitlines()
    end = next((i for i, l in enumerate(lines) if l.strip().lower() == "endheader"), None)
    if end is None:
        raise MocapError(f"{path.name}: no 'endheader' line: not an OpenSim motion file")
    header = {}
    name = path.stem
    for i, l in enumerate(lines[:end]):
        l = l.strip()
        if "=" in l:
            k, v = l.split("=", 1)
            header[k.strip()] = v.strip()
        elif i == 0 and l:
            name = l
    body = [l.rstrip() for l in lines[end + 1:] if l.strip()]
    if not body:
        raise MocapError(f"{path.name}: no column names after 'endheader'")
    cols = [c.strip() for c in re.split(r"\t| +", body[0].strip())]
    if "time" not in cols:
        raise MocapError(f"{path.name}: no 'time' column (columns: {cols})")
    rows = []
    for n, l in enumerate(body[1:], start=end + 3):
        f = l.strip().split()
        if len(f) != len(cols):
            raise MocapError(f"{path.name}: line {n} has {len(f)} values, the header names {len(cols)} columns")
        try:
            rows.append([float(v) for v in f])
        except ValueError:
            raise MocapError(f"{path.name}: line {n} is not numeric: {l[:80]!r}") from None
    if len(rows) < 3:
        raise MocapError(f"{path.name}: {len(rows)} data rows, at least 3 are needed")
    return name, header, cols, np.array(rows)


def read_mot(path) -> JointAngleTrial:
    """An OpenSim ``.mot``/``.sto`` motion file as a ``JointAngleTrial``.

    With ``inDegrees=yes`` the rotational coordinates are converted to radians; columns named ``*_tx``,
    ``*_ty``, ``*_tz`` are translations [m] and are never converted. Other columns (forces in a ground
    reaction file, ``inDegrees=no``) land in ``angles`` unchanged.
    """
    path = Path(path)
    name, header, cols, data = _read_table(path)
    deg = header.get("inDegrees", "no").strip().lower() in ("yes", "true", "1")
    ti = cols.index("time")
    angles, trans = {}, {}
    for j, c in enumerate(cols):
        if j == ti:
            continue
        if c.endswith(("_tx", "_ty", "_tz")):
            trans[c] = data[:, j].copy()
        else:
            angles[c] = np.deg2rad(data[:, j]) if deg else data[:, j].copy()
    return JointAngleTrial(name=name, t=data[:, ti].copy(), angles=angles, translations=trans)


def grf_events(path, threshold: float = 20.0, min_gap: float = 0.05) -> list[tuple[float, str, str]]:
    """Foot strikes and offs from an OpenSim ground-reaction file (``ground_force_r_vy`` / ``_l_vy``, y up).

    A contact is the vertical force above ``threshold`` [N]; crossings are interpolated linearly between
    samples; on-off flickers shorter than ``min_gap`` [s] are ignored. Only contacts on force plates are seen.
    """
    path = Path(path)
    _, _, cols, data = _read_table(path)
    t = data[:, cols.index("time")]
    out = []
    for side, tag in (("right", "_r_"), ("left", "_l_")):
        col = next((c for c in cols if tag in c and c.endswith("vy")), None)
        if col is None:
            raise MocapError(f"{path.name}: no vertical force column for the {side} foot (*{tag}*vy)")
        f = data[:, cols.index(col)] - threshold
        on = f > 0
        idx = np.flatnonzero(on[1:] != on[:-1])
        last = -np.inf
        for i in idx:
            tc = t[i] + (t[i + 1] - t[i]) * f[i] / (f[i] - f[i + 1])
            if out and out[-1][1] == side and tc - last < min_gap:
                out.pop()  # a flicker: drop the pair
                last = -np.inf
                continue
            out.append((float(tc), side, "strike" if on[i + 1] else "off"))
            last = tc
    return sorted(out)


# ----------------------------------------------------------------------------------------------------------
# TRC
# ----------------------------------------------------------------------------------------------------------
_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


def _read_trc_markers(path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(t [s], marker labels, xyz (N, M, 3) [m]) of a TRC file, in its own lab frame."""
    lines = path.read_text(errors="replace").splitlines()
    if len(lines) < 6 or not lines[0].startswith("PathFileType"):
        raise MocapError(f"{path.name}: not a TRC file (no PathFileType header)")
    keys, vals = lines[1].split(), lines[2].split()
    if len(keys) != len(vals):
        raise MocapError(f"{path.name}: header keys {keys} do not match values {vals}")
    head = dict(zip(keys, vals))
    unit = head.get("Units", "mm").lower()
    if unit not in _UNITS:
        raise MocapError(f"{path.name}: unknown units {unit!r}")
    names = [n.strip() for n in lines[3].split("\t")[2:] if n.strip()]
    if not names:
        raise MocapError(f"{path.name}: no marker names on line 4")
    rows = []
    for n, l in enumerate(lines[5:], start=6):
        if not l.strip():
            continue
        f = l.rstrip("\r\n").split("\t")
        extra = [v for v in f[2 + 3 * len(names):] if v.strip()]
        if extra:
            raise MocapError(f"{path.name}: line {n} has more values than {len(names)} markers")
        f = f[: 2 + 3 * len(names)] + [""] * max(0, 2 + 3 * len(names) - len(f))
        try:
            rows.append([float(v) if v.strip() else np.nan for v in f])
        except ValueError:
            raise MocapError(f"{path.name}: line {n} is not numeric: {l[:80]!r}") from None
    if len(rows) < 3:
        raise MocapError(f"{path.name}: {len(rows)} frames, at least 3 are needed")
    d = np.array(rows)
    t = d[:, 1]
    if not np.all(np.isfinite(t)):
        rate = float(head.get("DataRate", "nan"))
        t = (d[:, 0] - d[0, 0]) / rate
    return t, names, d[:, 2:].reshape(len(d), len(names), 3) * _UNITS[unit]


def read_trc(path, height: float | None = None) -> LandmarkTrial:
    """A TRC marker file (any lab frame, mm/cm/m) as a ``LandmarkTrial`` in the walk frame."""
    path = Path(path)
    t, names, xyz = _read_trc_markers(path)
    return trial_from_markers(path.stem, t, names, xyz, height=height, source=str(path))


# ----------------------------------------------------------------------------------------------------------
# C3D
# ----------------------------------------------------------------------------------------------------------
def _param(params: dict, group: str, key: str):
    try:
        return params[group][key]["value"]
    except (KeyError, TypeError):
        return None


def _first_number(v) -> float | None:
    try:
        x = float(np.asarray(v, dtype=float).ravel()[0])
    except (TypeError, ValueError, IndexError):
        return None
    return x if np.isfinite(x) and x > 0 else None


def read_c3d(path_or_zip, height: float | None = None) -> LandmarkTrial:
    """A C3D file (or a zip holding one) as a ``LandmarkTrial`` in the walk frame.

    Events come from the EVENT group (``Foot Strike``/``Heel Strike`` and ``Foot Off``/``Toe Off`` with
    contexts ``Left``/``Right``; times are seconds on the capture clock, whose frame 1 is t = 0).
    Height and mass come from ``PROCESSING:Height`` [mm] / ``Bodymass`` [kg] (Vicon Nexus), or the SUBJECTS
    group, unless ``height`` [m] is given.
    """
    import ezc3d  # lazily: only this reader needs it

    path = Path(path_or_zip)
    if path.suffix.lower() == ".zip":
        with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(path) as z:
            inner = [n for n in z.namelist() if n.lower().endswith(".c3d")]
            if not inner:
                raise MocapError(f"{path.name}: no .c3d file in the zip")
            z.extract(inner[0], tmp)
            trial = read_c3d(Path(tmp) / inner[0], height)
        trial.source = f"{path}!{inner[0]}"
        return trial
    try:
        c = ezc3d.c3d(str(path))
    except Exception as e:  # ezc3d raises plain RuntimeError/IOError
        raise MocapError(f"{path.name}: cannot read C3D: {e}") from None
    p = c["parameters"]
    labels = list(_param(p, "POINT", "LABELS") or [])
    for extra in ("LABELS2", "LABELS3"):
        labels += list(_param(p, "POINT", extra) or [])
    units = str((_param(p, "POINT", "UNITS") or ["mm"])[0]).strip().lower()
    scale = _UNITS.get(units, 1e-3)
    pts = np.asarray(c["data"]["points"][:3], dtype=float)  # (3, M, N)
    labels = labels[: pts.shape[1]]
    rate = float(c["header"]["points"]["frame_rate"])
    first = int(c["header"]["points"]["first_frame"])  # 0-based index of the first stored frame
    n = pts.shape[2]
    t = (first + np.arange(n)) / rate
    xyz = np.transpose(pts, (2, 1, 0)) * scale
    res = c["data"].get("meta_points", {}).get("residuals")
    if res is not None:  # a negative residual marks an invalid sample
        xyz[np.transpose(np.asarray(res)[0] < 0)] = np.nan
    events = []
    times, ctx, labs = _param(p, "EVENT", "TIMES"), _param(p, "EVENT", "CONTEXTS"), _param(p, "EVENT", "LABELS")
    if times is not None and ctx is not None and labs is not None:
        times = np.asarray(times, dtype=float).reshape(2, -1)
        for (mins, secs), cx, lb in zip(times.T, ctx, labs):
            side = {"left": "left", "right": "right"}.get(str(cx).strip().lower())
            lb = str(lb).strip().lower()
            kind = {"foot strike": "strike", "heel strike": "strike", "foot off": "off", "toe off": "off"}.get(lb)
            if side and kind:
                events.append((60.0 * mins + secs, side, kind))
    if height is None:
        h = _first_number(_param(p, "PROCESSING", "Height")) or _first_number(_param(p, "SUBJECTS", "HEIGHT"))
        height = None if h is None else (h / 1000.0 if h > 3.0 else h)  # Nexus stores mm
    mass = _first_number(_param(p, "PROCESSING", "Bodymass")) or _first_number(_param(p, "SUBJECTS", "MASS"))
    return trial_from_markers(path.stem, t, labels, xyz, height=height, mass=mass, events=events, source=str(path))


# ----------------------------------------------------------------------------------------------------------
# Dispatch, static trials
# ----------------------------------------------------------------------------------------------------------
def load_trial(path, height: float | None = None) -> LandmarkTrial | JointAngleTrial:
    """Read ``path`` by suffix: .trc, .c3d, .zip -> ``LandmarkTrial``; .mot, .sto -> ``JointAngleTrial``."""
    path = Path(path)
    suf = path.suffix.lower()
    if suf == ".trc":
        return read_trc(path, height)
    if suf in (".c3d", ".zip"):
        return read_c3d(path, height)
    if suf in (".mot", ".sto"):
        return read_mot(path)
    raise MocapError(f"{path.name}: unknown recording type {suf!r} (expected .trc, .c3d, .zip, .mot, .sto)")


SHOULDER_HEIGHT_RATIO = 0.818  # acromion height / body height, Winter 2009 Fig. 4.1


def static_height(trc_path) -> float:
    """Body height [m] from a static standing TRC trial.

    The median height of a vertex marker (``Vertex``, ``TopHead`` ...) if the file has one; otherwise the
    median height of the shoulder (acromion) markers divided by 0.818 (Winter 2009, Fig. 4.1). Heights are
    taken in the walk frame, i.e. above the foot markers' level (``walk_frame``), which sits 1-2 cm above
    the true floor barefoot: this offsets roughly the acromion marker's own height above the bone.
    """
    path = Path(trc_path)
    trial = read_trc(path)
    if "vertex" in trial.points:
        return float(np.nanmedian(trial.points["vertex"][:, 2]))
    sh = [trial.points[k][:, 2] for k in ("shoulder_left", "shoulder_right") if k in trial.points]
    if not sh:
        names = [*_SINGLE["vertex"], *_candidates("shoulder_left"), *_candidates("shoulder_right")]
        raise MocapError(f"{path.name}: no vertex or shoulder marker (any of {', '.join(names)})")
    return float(np.nanmedian(np.concatenate(sh))) / SHOULDER_HEIGHT_RATIO


def shared_healthy_trials(real_dir) -> dict[str, LandmarkTrial]:
    """The real healthy walks of the project's shared recordings (``../shared/data/real``), with their best
    contacts: kineticstoolkit's Vicon walk (its own Foot Strike / Foot Off events) and OpenSim's Rajagopal walk
    (height from its static trial, contacts from its force plates)."""
    real_dir = Path(real_dir)
    k = read_c3d(real_dir / "kineticstoolkit_walk.c3d.zip")
    osim = real_dir / "opensim"
    r = read_trc(osim / "rajagopal_motion_capture_walk.trc", height=static_height(osim / "rajagopal_static_walk_1.trc"))
    r.events = grf_events(osim / "rajagopal_grf_walk.mot")
    return {"kineticstoolkit": k, "rajagopal": r}
