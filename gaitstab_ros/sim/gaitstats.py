"""Gait statistics of a ``LandmarkTrial`` (real recordings, or simulated walks converted to one).

Everything here reads only the trial's fields (``t``, ``points``, ``height``, ``events``), in its walk frame
(x forward, y left, z up, floor z = 0; metres, seconds). Velocities come from positions low-passed with a
2nd-order Butterworth filter at 6 Hz run forwards and backwards (``lowpass``: zero lag, 4th-order
roll-off), the usual cut-off for walking kinematics (Winter 2009, Ch. 3).

* ``foot_contacts``: the file's own events, else detected (``detect_contacts``, Zeni et al. 2008).
* ``phases``: the four gait phases (``GaitPhase``) per time, and which times the contacts cover.
* ``segmental_com``: whole-body CoM from Winter's segment table.
* ``margin_series`` / ``gait_statistics``: CoM-BoS margins (``gaitstab_ros.gait.margins``) and the
  summary numbers used to compare the simulator with real walkers.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt, find_peaks

from gaitstab_ros.sim.kinematics import COM_HAT_FROM_HIP as COM_HAT
from gaitstab_ros.sim.kinematics import COM_SHANK, COM_THIGH, MASS_FOOT, MASS_HAT, MASS_SHANK, MASS_THIGH
from gaitstab_ros.sim.mocap import LandmarkTrial
from gaitstab_ros.sim.profiles import Body
from gaitstab_ros.gait import margins
from gaitstab_ros.types import GaitPhase

PHASE_UNKNOWN = 255  # phase value of times not covered by known contacts
SIDES = ("left", "right")
CUTOFF = 6.0  # [Hz] low-pass before differentiating
SHANK_HEIGHT = 0.35  # [m] height of the shank point the laser sees
# Winter 2009: body proportions (Fig. 4.1, as ``profiles.Body`` of unit height) and segment masses and CoM
# shares (Table 4.1, the same constants as the walker's ``kinematics``: the HAT's CoM 0.626 of the way up from
# the hips). Foot: lateral malleolus -> head of metatarsal II, CoM half-way.
_UNIT = Body(1.0)
FOOT_WIDTH_RATIO = _UNIT.foot_width  # foot breadth / body height
SHOULDER_RATIO, TROCHANTER_RATIO = _UNIT.shoulder_height, _UNIT.leg_length
THIGH_RATIO, SHANK_RATIO = _UNIT.thigh_length, _UNIT.shank_length
COM_FOOT = 0.5

# phase that starts with each contact event, and the event that must follow for the phase to be known
_PHASE_AFTER = {("left", "strike"): GaitPhase.LEFT_DOUBLE_SUPPORT, ("right", "off"): GaitPhase.LEFT_STANCE_RIGHT_SWING,
                ("right", "strike"): GaitPhase.RIGHT_DOUBLE_SUPPORT, ("left", "off"): GaitPhase.RIGHT_STANCE_LEFT_SWING}
_NEXT = {("left", "strike"): ("right", "off"), ("right", "off"): ("right", "strike"),
         ("right", "strike"): ("left", "off"), ("left", "off"): ("left", "strike")}
# phases in which each foot is on the ground
_STANCE = {"left": (0, 1, 2), "right": (2, 3, 0)}


# ----------------------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------------------
def lowpass(x: np.ndarray, rate: float, cutoff: float = CUTOFF) -> np.ndarray:
    """Zero-lag Butterworth low-pass along axis 0; unchanged when too short, too coarse or not finite."""
    x = np.asarray(x, dtype=float)
    if rate <= 2.5 * cutoff or len(x) < 16 or not np.all(np.isfinite(x)):
        return x
    b, a = butter(2, cutoff / (rate / 2.0))
    return filtfilt(b, a, x, axis=0, padlen=min(len(x) - 1, 3 * max(len(a), len(b))))


def _velocity(trial: LandmarkTrial, x: np.ndarray) -> np.ndarray:
    return np.gradient(lowpass(x, trial.rate), trial.t, axis=0)


def _at(trial: LandmarkTrial, name: str, t: float) -> np.ndarray:
    p = trial.points[name]
    return np.array([np.interp(t, trial.t, p[:, k]) for k in range(3)])


def body_height(trial: LandmarkTrial) -> float:
    """``trial.height``, or else an estimate [m] from the median hip-knee plus knee-ankle length over
    Winter's thigh + shank share of body height (0.245 + 0.246)."""
    if trial.height:
        return float(trial.height)
    p = trial.points
    legs = [np.linalg.norm(p[f"hip_{s}"] - p[f"knee_{s}"], axis=1)
            + np.linalg.norm(p[f"knee_{s}"] - p[f"ankle_{s}"], axis=1) for s in SIDES]
    return float(np.nanmedian(np.concatenate(legs))) / (THIGH_RATIO + SHANK_RATIO)


# ----------------------------------------------------------------------------------------------------------
# contacts and phases
# ----------------------------------------------------------------------------------------------------------
def _peak_times(trial: LandmarkTrial, signal: np.ndarray, min_gap: float, prominence: float) -> list[float]:
    """Times of the local maxima of ``signal`` (sub-sample, by a parabola through the three samples)."""
    t = trial.t
    idx, _ = find_peaks(signal, distance=max(1, int(min_gap * trial.rate)), prominence=prominence)
    out = []
    for i in idx:
        y0, y1, y2 = signal[i - 1], signal[i], signal[i + 1]
        den = y0 - 2 * y1 + y2
        d = 0.5 * (y0 - y2) / den if den < 0 else 0.0
        out.append(float(np.interp(i + np.clip(d, -0.5, 0.5), np.arange(len(t)), t)))
    return out


def detect_contacts(trial: LandmarkTrial, min_stride: float = 0.5,
                    prominence: float = 0.02) -> list[tuple[float, str, str]]:
    """Foot strikes and offs from kinematics, with the coordinate method of Zeni, Richards & Higginson 2008
    (Gait & Posture 27:710-714): a heel strike when the heel is furthest ahead of the pelvis, a toe off
    when the toe is furthest behind it (forward positions relative to the pelvis centre, low-passed).
    Extremes closer than ``min_stride`` [s] on the same foot, or less prominent than ``prominence`` [m],
    are ignored. Threshold-free, so it also works for slow, short-stepping gait. Against force-plate events
    the heel strikes come early (35-41 ms on the 0.9 m/s kineticstoolkit trial, up to 20 ms at 1.27 m/s on
    the Rajagopal trial), toe offs within 35 ms."""
    px = trial.points["pelvis"][:, 0]
    out = []
    for s in SIDES:
        heel = lowpass(trial.points[f"heel_{s}"][:, 0] - px, trial.rate)
        toe = lowpass(trial.points[f"toe_{s}"][:, 0] - px, trial.rate)
        out += [(te, s, "strike") for te in _peak_times(trial, heel, min_stride, prominence)]
        out += [(te, s, "off") for te in _peak_times(trial, -toe, min_stride, prominence)]
    return sorted(out)


def foot_contacts(trial: LandmarkTrial) -> list[tuple[float, str, str]]:
    """``trial.events`` when the file gave them, else ``detect_contacts(trial)``; sorted by time."""
    return sorted(trial.events) if trial.events else detect_contacts(trial)


def _intervals(contacts) -> list[tuple[float, float, int]]:
    """(start, end, phase) between consecutive contacts that follow the normal order (L strike -> R off ->
    R strike -> L off -> L strike); an out-of-order pair (a missed or extra event) leaves its span unknown."""
    ev = sorted(contacts)
    return [(a[0], b[0], int(_PHASE_AFTER[a[1:]])) for a, b in zip(ev[:-1], ev[1:]) if _NEXT[a[1:]] == b[1:]]


def phases(trial: LandmarkTrial, t=None, contacts=None) -> tuple[np.ndarray, np.ndarray]:
    """(phase, covered) at times ``t`` [s] (default ``trial.t``): ``GaitPhase`` values as uint8 and a boolean
    mask of the times inside a span bounded by two known, consecutive contacts. Uncovered times (before
    the first and after the last contact, or around a missing one) have phase ``PHASE_UNKNOWN``."""
    t = np.asarray(trial.t if t is None else t, dtype=float)
    contacts = foot_contacts(trial) if contacts is None else contacts
    phase = np.full(t.shape, PHASE_UNKNOWN, dtype=np.uint8)
    for a, b, ph in _intervals(contacts):
        phase[(t >= a) & (t < b)] = ph
    return phase, phase != PHASE_UNKNOWN


def _strides(contacts) -> list[tuple[float, float]]:
    """(start, end) of each stride: a heel strike to the same heel's next strike."""
    strikes = sorted((t, s) for t, s, k in contacts if k == "strike")
    out = []
    for i, (t0, s0) in enumerate(strikes):
        t1 = next((t for t, s in strikes[i + 1:] if s == s0), None)
        if t1 is not None:
            out.append((t0, t1))
    return out


def _steps(contacts) -> list[tuple[float, str, float, str, float]]:
    """(t0, side0, t1, side1, double support) of each step: a heel strike to the other heel's next strike.
    Its double support runs from t0 to the other foot's toe off; NaN when that off is not known."""
    ev = sorted(contacts)
    strikes = [(t, s) for t, s, k in ev if k == "strike"]
    out = []
    for (t0, s0), (t1, s1) in zip(strikes[:-1], strikes[1:]):
        if s0 == s1:
            continue
        off = [t for t, s, k in ev if k == "off" and s == s1 and t0 < t < t1]
        out.append((t0, s0, t1, s1, off[0] - t0 if len(off) == 1 else float("nan")))
    return out


# ----------------------------------------------------------------------------------------------------------
# centre of mass
# ----------------------------------------------------------------------------------------------------------
def segmental_com(trial: LandmarkTrial, mass: float | None = None) -> np.ndarray:
    """Whole-body CoM (N, 3) [m] in the trial's frame, from Winter 2009 Table 4.1 (see the constants).

    Thighs from the hip joint centres to the knee markers, shanks from the knee to the ankle markers (lateral
    markers: the side offsets cancel between the legs), feet half-way from the ankle to the toe marker (Winter's
    lateral malleolus to metatarsal II head). HAT at 0.626 of the way from the hip-centre midpoint to the
    shoulder-marker midpoint (acromion markers, a few cm above the glenohumeral joints, so slightly high);
    without shoulder markers it is placed straight above the hip midpoint by 0.626 * (0.818 - 0.530) * H,
    the trochanter-to-shoulder height of Winter's Fig. 4.1, with H from ``body_height``. ``mass`` [kg] does not
    change the location (the fractions sum to 1); it is accepted for symmetry with the sim's API.
    """
    p = trial.points
    hip_mid = (p["hip_left"] + p["hip_right"]) / 2
    if "shoulder_left" in p and "shoulder_right" in p:
        hat = hip_mid + COM_HAT * ((p["shoulder_left"] + p["shoulder_right"]) / 2 - hip_mid)
    else:
        hat = hip_mid + np.array([0.0, 0.0, COM_HAT * (SHOULDER_RATIO - TROCHANTER_RATIO) * body_height(trial)])
    com = MASS_HAT * hat
    for s in SIDES:
        hip, knee, ankle, toe = p[f"hip_{s}"], p[f"knee_{s}"], p[f"ankle_{s}"], p[f"toe_{s}"]
        com = com + MASS_THIGH * (hip + COM_THIGH * (knee - hip))
        com = com + MASS_SHANK * (knee + COM_SHANK * (ankle - knee))
        com = com + MASS_FOOT * (ankle + COM_FOOT * (toe - ankle))
    return com / (MASS_HAT + 2 * (MASS_THIGH + MASS_SHANK + MASS_FOOT))


# ----------------------------------------------------------------------------------------------------------
# base of support and margins
# ----------------------------------------------------------------------------------------------------------
def foot_widths(trial: LandmarkTrial) -> dict[str, float]:
    """Foot width [m] per side: the median horizontal distance of the MT5 marker from the heel-toe marker line
    while the foot is flat (heel and toe within 2 cm of their lowest), else 0.055 x body height (Winter's foot
    breadth). Not doubled: toe markers sit on the big toe or the 2nd metatarsal head, medial of the middle
    of the foot (on the Rajagopal trial the MT5 distance, 9 cm, is close to 0.055 H = 10 cm)."""
    out = {}
    for s in SIDES:
        p = trial.points
        if f"mt5_{s}" not in p:
            out[s] = FOOT_WIDTH_RATIO * body_height(trial)
            continue
        h, to, m = p[f"heel_{s}"], p[f"toe_{s}"], p[f"mt5_{s}"]
        flat = (h[:, 2] < np.nanpercentile(h[:, 2], 5) + 0.02) & (to[:, 2] < np.nanpercentile(to[:, 2], 5) + 0.02)
        ax = (to - h)[:, :2]
        d = np.abs(ax[:, 0] * (m - h)[:, 1] - ax[:, 1] * (m - h)[:, 0]) / np.linalg.norm(ax, axis=1)
        d = d[flat & np.isfinite(d)]
        out[s] = float(np.median(d)) if len(d) else FOOT_WIDTH_RATIO * body_height(trial)
    return out


def _foot_rect(trial: LandmarkTrial, side: str, i: int, width: float) -> np.ndarray:
    """Rectangle (4, 2) from the heel to the toe marker of one foot at frame i, ``width`` wide."""
    h, to = trial.points[f"heel_{side}"][i, :2], trial.points[f"toe_{side}"][i, :2]
    d = to - h
    return margins.foot_polygon((h + to) / 2, float(np.arctan2(d[1], d[0])), float(np.hypot(*d)), width)


def margin_series(trial: LandmarkTrial, com: np.ndarray | None = None, *, contacts=None,
                  com_height: float | None = None, widths: dict[str, float] | None = None) -> dict:
    """Per-frame signed CoM-BoS and XCoM-BoS distances [m] (positive inside), with the phases.

    BoS: in double support the convex hull of both feet, in single support the stance foot; each foot a
    rectangle from its heel to its toe marker, ``widths`` wide (default ``foot_widths``). XCoM (Hof et al.
    2005) = c + v / omega0, omega0 = sqrt(g / l), l = ``com_height`` or the mean CoM height over valid frames.
    Returns ``t``, ``phase`` (uint8), ``margin``, ``xcom_margin``, ``valid`` (covered by known contacts, finite
    CoM) and the ``com_height`` used; invalid frames have NaN margins.
    """
    com = segmental_com(trial) if com is None else np.asarray(com, dtype=float)
    contacts = foot_contacts(trial) if contacts is None else contacts
    widths = foot_widths(trial) if widths is None else widths
    phase, covered = phases(trial, trial.t, contacts)
    valid = covered & np.all(np.isfinite(com), axis=1)
    l_pend = float(np.nanmean(com[valid, 2])) if com_height is None and valid.any() else com_height
    vel = _velocity(trial, com)
    xcom = margins.extrapolated_com(com[:, :2], vel[:, :2], l_pend) if l_pend else np.full((len(com), 2), np.nan)
    m = np.full(len(com), np.nan)
    xm = np.full(len(com), np.nan)
    idx = np.flatnonzero(valid)
    if len(idx):
        polys = []
        for i in idx:
            ph = GaitPhase(int(phase[i]))
            feet = SIDES if ph.is_double_support else \
                ("left",) if ph == GaitPhase.LEFT_STANCE_RIGHT_SWING else ("right",)
            rects = [_foot_rect(trial, s, i, widths[s]) for s in feet]
            polys.append(margins.convex_hull(np.vstack(rects)) if len(rects) > 1 else rects[0])
        padded = margins.pad_polygons(polys)
        m[idx] = margins.signed_distance_batch(com[idx, :2], padded)
        xm[idx] = margins.signed_distance_batch(xcom[idx], padded)
    return {"t": trial.t, "phase": phase, "margin": m, "xcom_margin": xm, "valid": valid, "com_height": l_pend}


# ----------------------------------------------------------------------------------------------------------
# summary
# ----------------------------------------------------------------------------------------------------------
def _mean(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if len(x) else float("nan")


def _min(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.min(x)) if len(x) else float("nan")


def shank_point(trial: LandmarkTrial, side: str, height: float = SHANK_HEIGHT) -> np.ndarray:
    """(N, 3) point of the knee-ankle marker line at ``height`` [m] above the floor (extrapolated beyond the
    markers when needed)."""
    k, a = trial.points[f"knee_{side}"], trial.points[f"ankle_{side}"]
    s = (height - a[:, 2]) / (k[:, 2] - a[:, 2])
    return a + s[:, None] * (k - a)


def gait_statistics(trial: LandmarkTrial, com: np.ndarray | None = None, com_height: float | None = None,
                    shank_height: float = SHANK_HEIGHT) -> dict[str, float]:
    """Summary gait statistics of a trial (floats; NaN where the trial does not allow one).

    * ``speed`` [m/s]: pelvis forward displacement over the time covered by known contacts.
    * ``cadence`` [steps/min], ``step_length`` [m] (forward distance of the heels, each at its own strike,
      over consecutive opposite strikes), ``step_width_heel`` [m] (their lateral distance),
      ``step_width_centre`` [m] (the same for the foot centres, mean of heel and toe, at the strikes),
      ``n_steps``.
    * ``double_support`` [% of the gait cycle, both double supports]: total double-support time over total
      step time, over the steps whose double support is known (each step, a heel strike to the other heel's
      strike, begins with one double support, which lasts until the other foot's toe off).
    * ``com_sway_lateral`` [m]: peak-to-peak CoM y within each stride (heel strike to the same heel's next
      strike) after removing its linear trend, mean over strides.
    * ``margin_ds_min/mean``, ``margin_ss_min/mean``, ``xcom_margin_ss_min`` [m]: see ``margin_series``.
    * ``shank_speed_ds_leading/trailing`` [m/s]: horizontal speed of the shank point at ``shank_height``
      (``shank_point``) averaged over double-support frames, for the leg whose heel started the double
      support (leading) and the other one.
    * ``shank_lean_deg``: mean absolute angle of the knee-ankle line from vertical in the sagittal (x-z) plane
      over each leg's stance frames; ``shank_lean_midstance_deg`` the signed mean (knee ahead of ankle > 0) at
      the middle of each single support.
    * ``peak_foot_speed`` [m/s]: largest horizontal heel or toe speed over the covered frames.
    """
    contacts = foot_contacts(trial)
    t, p = trial.t, trial.points
    com = segmental_com(trial) if com is None else np.asarray(com, dtype=float)
    ms = margin_series(trial, com, contacts=contacts, com_height=com_height)
    phase, valid = ms["phase"], ms["valid"]
    covered = phase != PHASE_UNKNOWN
    out: dict[str, float] = {}

    if covered.any():
        ta, tb = t[covered][0], t[covered][-1]
        out["speed"] = float((_at(trial, "pelvis", tb)[0] - _at(trial, "pelvis", ta)[0]) / (tb - ta))
    else:
        out["speed"] = float("nan")

    steps = _steps(contacts)
    dts, lengths, w_heel, w_centre = [], [], [], []
    for t0, s0, t1, s1, _ in steps:
        h0, h1 = _at(trial, f"heel_{s0}", t0), _at(trial, f"heel_{s1}", t1)
        c0 = (h0 + _at(trial, f"toe_{s0}", t0)) / 2
        c1 = (h1 + _at(trial, f"toe_{s1}", t1)) / 2
        dts.append(t1 - t0)
        lengths.append(h1[0] - h0[0])
        w_heel.append(abs(h1[1] - h0[1]))
        w_centre.append(abs(c1[1] - c0[1]))
    out["cadence"] = 60.0 / _mean(dts) if dts else float("nan")
    out["step_length"] = _mean(lengths)
    out["step_width_heel"], out["step_width_centre"] = _mean(w_heel), _mean(w_centre)
    out["n_steps"] = float(len(steps))

    known = [(t1 - t0, ds) for t0, _, t1, _, ds in steps if np.isfinite(ds)]
    out["double_support"] = 100.0 * sum(d for _, d in known) / sum(T for T, _ in known) if known else float("nan")
    sway = []
    for t0, t1 in _strides(contacts):
        sel = (t >= t0) & (t <= t1)
        if sel.sum() >= 3:
            y = com[sel, 1]
            sway.append(np.ptp(y - np.polyval(np.polyfit(t[sel], y, 1), t[sel])))
    out["com_sway_lateral"] = _mean(sway)

    ds = valid & margins.is_double_support(phase)
    ss = valid & ~margins.is_double_support(phase)
    out["margin_ds_min"], out["margin_ds_mean"] = _min(ms["margin"][ds]), _mean(ms["margin"][ds])
    out["margin_ss_min"], out["margin_ss_mean"] = _min(ms["margin"][ss]), _mean(ms["margin"][ss])
    out["xcom_margin_ss_min"] = _min(ms["xcom_margin"][ss])
    out["xcom_margin_ds_min"] = _min(ms["xcom_margin"][ds])
    out["com_height"] = float(ms["com_height"]) if ms["com_height"] else float("nan")

    speed = {s: np.hypot(*_velocity(trial, shank_point(trial, s, shank_height))[:, :2].T) for s in SIDES}
    lead, trail = [], []
    for ph, leader, follower in ((GaitPhase.LEFT_DOUBLE_SUPPORT, "left", "right"),
                                 (GaitPhase.RIGHT_DOUBLE_SUPPORT, "right", "left")):
        sel = phase == ph
        lead.append(speed[leader][sel])
        trail.append(speed[follower][sel])
    out["shank_speed_ds_leading"] = _mean(np.concatenate(lead))
    out["shank_speed_ds_trailing"] = _mean(np.concatenate(trail))

    lean_all, lean_mid = [], []
    for s in SIDES:
        d = p[f"knee_{s}"] - p[f"ankle_{s}"]
        ang = np.degrees(np.arctan2(d[:, 0], d[:, 2]))
        lean_all.append(np.abs(ang[np.isin(phase, _STANCE[s])]))
        single = GaitPhase.LEFT_STANCE_RIGHT_SWING if s == "left" else GaitPhase.RIGHT_STANCE_LEFT_SWING
        for a, b, ph in _intervals(contacts):
            if ph == single:
                lean_mid.append(np.interp((a + b) / 2, t, ang))
    out["shank_lean_deg"] = _mean(np.concatenate(lean_all))
    out["shank_lean_midstance_deg"] = _mean(lean_mid)

    foot = [np.hypot(*_velocity(trial, p[f"{m}_{s}"])[:, :2].T) for m in ("heel", "toe") for s in SIDES]
    out["peak_foot_speed"] = float(np.max([f[covered].max() for f in foot])) if covered.any() else float("nan")
    return out
