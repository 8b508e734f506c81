"""The walker from real gait: a person stepping behind a rollator, driven by real joint-angle gait cycles.

Status (issue 13, in progress): this walker is complete and tested on its own (``tests/unit/test_gait_walker.py``)
and its gait is compared with the shared real trials (``scripts/sim_realism_table.py``); the sessions, the
sample walk and the shipped model still use the LIPM walker of ``walker.py`` until the sensor models, the
labels and everything downstream have been moved over and re-run on it.

Model (world frame ``odom``: x along the corridor, y left, z up; the rollator drives along +x):

* **Legs from real gait.** Each leg is a kinematic chain (pelvis, thigh, shank, foot; Winter's segment
  lengths from body height, ``kinematics``) driven by a real gait cycle of joint angles (``gait_cycles``:
  OpenSim's unimpaired ``normal`` cycle or one of the crouch cycles, or a blend of two). The cycle is
  time-warped per stride (cadence, its variability, the double-support share of the profile), its sagittal
  amplitudes are scaled per stride (step length) and its hip adduction is offset per step (step width); no
  foot is ever placed freely.
* **The body follows its feet.** The pelvis moves so that the loaded foot's lowest point (heel, ball or toe)
  stays where it touches the floor: in single support the stance foot does not slide at all; in double
  support the load passes from the trailing to the leading foot. So the hip–ankle distance never exceeds
  thigh + shank, the CoM height follows the legs, and the shanks at any height move as the real leg's do.
* **Trunk and CoM.** The trunk carries the cycle's pelvis and lumbar angles plus the profile's stoop and the
  events' pitch and roll; the CoM is Winter's segmental CoM of the chain (``kinematics.segmental_com``).
* **Rollator.** Pushed along by the hands at the user's usual distance (a smooth follower of the CoM: the
  rollator does not pull the body, the body's own gait moves it); it coasts to a stop when released and
  stops when the user falls onto it.
* **Events** (Poisson rates per minute, ``_schedule_events``):
  - *stumble*: the swing foot is caught (stall 0.12–0.25 s, foot fixed on the floor, knee by inverse
    kinematics), the trunk pitches forward, the support leg rolls on over its forefoot; then a quick
    recovery step of bounded length and speed (``RECOVERY_*``, after the trip-recovery literature) and, for a
    share ``fall_share`` of them, a fall;
  - *lurch*: a sideways loss of balance: the stance hip and the trunk are pushed sideways for 0.3–0.5 s,
    the next step is a wide side step (or a fall);
  - *freeze*: steps in place with small quick oscillations while the rollator goes on, the trunk bending
    towards the handles;
  - *release*: hands off the handles, hesitant short steps, the rollator coasts away, re-grasp;
  - *fall* (after a failed recovery): both feet stay where they are, knees buckle and the trunk folds onto
    the handles (0.8 s), the user rests on the rollator, then stands up (1.5 s) and walks on. Marked in
    ``events`` with ``EVENT_FALL``: the labels stay Fall Risk over the whole fall.

Safe and Fall Risk frames are *not* chosen here: apart from falls they follow from where the CoM goes
relative to the feet (``gaitstab_ros.gait.margins``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

from gaitstab_ros.sim import kinematics as kin
from gaitstab_ros.sim.gait_cycles import fourier_eval, gait_cycle
from gaitstab_ros.sim.profiles import Body, GaitProfile, Subject
from gaitstab_ros.sim.body import two_link_knee
from gaitstab_ros.sim.walker import (EVENT_FREEZE, EVENT_LURCH, EVENT_RELEASE, EVENT_STUMBLE, SampledWalk, Strike,
                                     _Event, schedule_events)

DT = 0.01  # [s] sampling step of the walk

EVENT_FALL = 16
EVENT_NAMES = {EVENT_STUMBLE: "stumble", EVENT_FREEZE: "freeze", EVENT_RELEASE: "release", EVENT_LURCH: "lurch",
               EVENT_FALL: "fall"}


@dataclass(frozen=True)
class KinematicGait:
    """What the walker from real gait needs beyond a ``GaitProfile``: the real cycle behind the legs and the
    sizes of the events.

    ``cycle`` names the real joint-angle gait cycle (``gait_cycles``), optionally blended with
    ``cycle_blend_with`` by ``cycle_blend`` in [0, 1] (a milder crouch); ``knee_flexion_gain`` scales the swing
    knee flexion (foot clearance); ``trunk_lean`` [rad] is a forward stoop on top of the cycle's own;
    ``trip_pitch`` and ``lurch_size`` scale the trunk's pitch in a trip and the sideways push of a lurch;
    ``fall_share`` of the trips and lurches end in a fall onto the rollator; ``step_width`` [m] and
    ``double_support`` override the profile's where given.
    """

    cycle: str = "normal"
    cycle_blend_with: str = "normal"
    cycle_blend: float = 0.0
    knee_flexion_gain: float = 1.0
    trunk_lean: float = 0.0
    trip_pitch: float = 1.0
    lurch_size: float = 1.0
    fall_share: float = 0.0
    step_width: float | None = None
    double_support: float | None = None


# Each profile's legs come from a real gait cycle: unimpaired gait for the healthy walker and for walkers whose
# problem is balance control rather than the leg pattern; blends with OpenSim's crouch cycles (flexed knees and
# hips, low clearance) for the stooped, shuffling and stumbling walkers. (crouch1 and crouch4 are not used:
# their left-leg contact timing cannot be recovered from the kinematics at adult proportions.)
KINEMATIC_GAITS: dict[str, KinematicGait] = {
    "healthy": KinematicGait(step_width=0.12, double_support=0.27),
    "shuffling": KinematicGait(cycle_blend_with="crouch2", cycle_blend=0.35, knee_flexion_gain=0.6,
                               trunk_lean=0.15, fall_share=0.1),
    "high_variability": KinematicGait(step_width=0.13, fall_share=0.15),
    "lateral_sway": KinematicGait(step_width=0.16, lurch_size=1.2, fall_share=0.2),
    "forward_lean": KinematicGait(cycle_blend_with="crouch2", cycle_blend=0.4, trunk_lean=0.10,
                                  knee_flexion_gain=0.8, trip_pitch=1.2, fall_share=0.25),
    "freezing": KinematicGait(cycle_blend_with="crouch2", cycle_blend=0.3, knee_flexion_gain=0.8, trunk_lean=0.08),
    "stumbling": KinematicGait(cycle_blend_with="crouch3", cycle_blend=0.4, trip_pitch=1.3, fall_share=0.3),
    "letting_go": KinematicGait(),
}

LEFT, RIGHT = 0, 1
SIDES = ("l", "r")           # index LEFT, RIGHT -> OpenSim suffix
POINTS = ("hip", "knee", "ankle", "heel", "ball", "toe")

# Trip recovery, after the trip-recovery literature (Eng, Winter & Patla 1994, Exp Brain Res 102:339-349;
# Pavol et al. 2001, J Gerontol A 56:M428-M437; Pijnappels, Bobbert & van Dieen 2005, J Biomech 38:627-634):
# the recovery foot lands 0.3-0.5 s after trip onset, with a step up to about one leg length; older adults
# who fall take shorter, later recovery steps with more trunk flexion. (Values as ranges; the papers' tables
# could not be re-checked here.)
RECOVERY_TIME = (0.25, 0.38)       # [s] swing of the recovery step after the stall
RECOVERY_MAX_STEP = 1.0            # [leg lengths] longest recovery step (a bound the tests check)
FOOT_SPEED_LIMIT = 4.5             # [m/s] peak foot speed a swing may reach (real peaks 3-5 m/s)
FALL_COLLAPSE, FALL_STAND = 0.8, 1.5   # [s]
FREEZE_TIP = (4.0, 12.0)           # [deg] forward tip of both legs at the end of a freeze
LURCH_ADDUCTION = (10.0, 18.0)     # [deg] stance-hip adduction of a lateral loss of balance
FALL_REST = (2.0, 4.0)             # [s] resting on the rollator
MIN_CLEARANCE = 0.012              # [m] at 1.65 m body height; real minimum toe clearance is 1-2 cm


@dataclass
class KinematicWalk(SampledWalk):
    """The walker's output, sampled every ``DT`` s in ``odom`` (metres, seconds, radians).

    ``points[name]`` (N, 3) for ``{hip,knee,ankle,heel,ball,toe}_{left,right}``, ``pelvis`` (hip-centre
    midpoint), ``neck``, ``nose``, ``shoulder_{left,right}``; ``com3`` (N, 3) the segmental CoM; ``contact``
    (N, 2) bool per [left, right] foot; ``trunk_pitch`` / ``trunk_roll`` (N,) [rad, + forward / + to the
    left]. Evaluate at other times with the ``*_at`` methods (sensor stamps are not on the grid).
    """

    subject: Subject
    t: np.ndarray
    points: dict
    com3: np.ndarray
    com_vel: np.ndarray          # (N, 2) [m/s] over the floor
    trunk_pitch: np.ndarray
    trunk_roll: np.ndarray
    rollator: np.ndarray         # (N, 2) base_link origin in odom (heading 0)
    rollator_vel: np.ndarray     # (N,) forward speed [m/s]
    hands_on: np.ndarray         # (N,) bool
    events: np.ndarray           # (N,) bit mask of EVENT_*
    contact: np.ndarray          # (N, 2) bool
    strikes: list = field(default_factory=list)
    cycle: str = ""

    @property
    def com(self) -> np.ndarray:
        return self.com3[:, :2]

    @property
    def com_height(self) -> float:
        """Mean CoM height [m]: the inverted-pendulum length for Hof's XCoM."""
        return float(np.mean(self.com3[:, 2]))

    def point_at(self, name: str, t) -> np.ndarray:
        return self._interp(self.points[name], t)

    def com3_at(self, t) -> np.ndarray:
        return self._interp(self.com3, t)

    def trunk_pitch_at(self, t) -> np.ndarray:
        return self._interp(self.trunk_pitch, t)

    def contact_at(self, t) -> np.ndarray:
        return self._nearest(self.contact, t)

    def foot_at(self, side: int, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One foot at ``t``: centre (M, 2) [m] (midway heel-toe), heading (M,) [rad], sole lift (M,) [m]."""
        s = ("left", "right")[side]
        heel, ball, toe = (self.point_at(f"{p}_{s}", t) for p in ("heel", "ball", "toe"))
        centre = (heel[:, :2] + toe[:, :2]) / 2
        heading = np.arctan2(toe[:, 1] - heel[:, 1], toe[:, 0] - heel[:, 0])
        lift = np.maximum(np.minimum(np.minimum(heel[:, 2], ball[:, 2]), toe[:, 2]), 0.0)
        return centre, heading, lift


# ----------------------------------------------------------------------------------------------------------
# Events
# ----------------------------------------------------------------------------------------------------------
def _schedule_events(p: GaitProfile, kg: KinematicGait, t_start: float, t_end: float,
                     rng: np.random.Generator) -> list[_Event]:
    """The walk's events (``walker.schedule_events``): lurches of 0.3-0.5 s, at least 2 s apart, 8 s after a
    fall, a share ``kg.fall_share`` of trips and lurches ending in a fall."""
    return schedule_events(p, t_start, t_end, rng, lurch_duration=(0.3, 0.5), gap=2.0, fall_share=kg.fall_share,
                           fall_gap=8.0)


def _backward_runs(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where a periodic coordinate (one cycle of samples) starts and stops decreasing: (starts, stops)."""
    back = np.gradient(np.unwrap(x)) < 0
    return np.flatnonzero(back & ~np.roll(back, 1)), np.flatnonzero(~back & np.roll(back, 1))


# ----------------------------------------------------------------------------------------------------------
# The gait cycle of a profile
# ----------------------------------------------------------------------------------------------------------
class _Cycle:
    """The profile's gait cycle (a blend of two real cycles) with its contact timing and natural step."""

    def __init__(self, p: GaitProfile, body: Body, kg: KinematicGait):
        a = gait_cycle(kg.cycle)
        b = gait_cycle(kg.cycle_blend_with) if kg.cycle_blend > 0 else a
        w = kg.cycle_blend
        self.coef = {k: (1 - w) * a.coef[k] + w * b.coef[k] for k in a.coef}
        self.name = kg.cycle if w == 0 else f"{kg.cycle}+{w:.2f}*{kg.cycle_blend_with}"
        self.body, self.p = body, p
        phi = np.linspace(0.0, 1.0, 400, endpoint=False)
        legs = self.legs(phi, phi, 1.0, (0.0, 0.0))
        # stance: from when the heel starts moving backwards relative to the pelvis (it has stopped on the floor)
        # to when the toe stops doing so (it leaves the floor): a foot on the floor moves back at the pelvis's
        # speed. (The ankle would keep the foot down through the heel rise, well after the real toe-off.)
        stance_phase = []
        m = len(phi)
        for leg in legs:
            on_h, _ = _backward_runs(leg.heel[:, 0])
            _, off_t = _backward_runs(leg.toe[:, 0])
            # the longest backward run of the heel starts the stance; the first toe lift after it that leaves at
            # least a third of the cycle ends it
            best = (0, 0, 0)
            for o1 in on_h:
                later = [((o2 - o1) % m, o2) for o2 in off_t if (o2 - o1) % m > 0]
                if later:
                    d, o2 = min(later)
                    cands = sorted(x for x in later if x[0] > m // 3)
                    if cands:
                        d, o2 = cands[0]
                    if d > best[0]:
                        best = (d, o1, o2)
            stance_phase.append((phi[best[1]], phi[best[2]]))
        (l_on, l_off), (r_on, r_off) = stance_phase
        # express contacts relative to the right heel strike of the cycle
        self.r_on, self.r_off, self.l_on, self.l_off = r_on, r_off, l_on, l_off
        # natural step length and width of the cycle at this body (heels at the strikes)
        hs_r = legs[RIGHT].heel[int(round(r_on * len(phi))) % len(phi)]
        lft_at_r = legs[LEFT].heel[int(round(r_on * len(phi))) % len(phi)]
        hs_l = legs[LEFT].heel[int(round(l_on * len(phi))) % len(phi)]
        rgt_at_l = legs[RIGHT].heel[int(round(l_on * len(phi))) % len(phi)]
        self.step_length = 0.5 * ((hs_r[0] - lft_at_r[0]) + (hs_l[0] - rgt_at_l[0]))
        self.step_width = 0.5 * ((lft_at_r[1] - hs_r[1]) + (hs_l[1] - rgt_at_l[1]))
        # double support in the cycle's phase: after the right strike until the left toe-off, and after the
        # left strike until the right toe-off
        self.ds_r = (l_off - r_on) % 1.0
        self.ds_l = (r_off - l_on) % 1.0
        self.l_hs = (l_on - r_on) % 1.0

    def angle(self, name: str, phi: np.ndarray) -> np.ndarray:
        return fourier_eval(self.coef[name], phi)

    def legs(self, phi_l: np.ndarray, phi_r: np.ndarray, amp, add_off, flex_off=(0.0, 0.0), knee_gain=1.0,
             extra=None) -> tuple[kin.LegPoints, kin.LegPoints]:
        """Both legs relative to the pelvis origin at phases ``phi_l``/``phi_r`` [cycles] with the sagittal
        amplitude factor ``amp`` (scalar or (N,)), hip adduction offsets ``add_off`` [rad] per leg (+ moves
        the foot outwards), hip flexion offsets and a knee-flexion gain."""
        body, p = self.body, self.p
        amp = np.broadcast_to(np.asarray(amp, float), np.shape(phi_r))
        rp = self.pelvis(phi_r, amp)
        out = []
        for side, phi in ((LEFT, phi_l), (RIGHT, phi_r)):
            s = SIDES[side]
            flex = self._scaled(f"hip_flexion_{s}", phi, amp) + np.asarray(flex_off[side])
            add = self.angle(f"hip_adduction_{s}", phi) - np.asarray(add_off[side])
            rot = self.angle(f"hip_rotation_{s}", phi)
            kg = np.sqrt(amp) * knee_gain
            knee = self._scaled(f"knee_angle_{s}", phi, kg)
            ankle = self._scaled(f"ankle_angle_{s}", phi, amp)
            if extra is not None:
                flex = flex + extra.get(f"flex_{s}", 0.0)
                add = add + extra.get(f"add_{s}", 0.0)
                knee = knee + extra.get(f"knee_{s}", 0.0)
            out.append(kin.leg_points(body, rp, s, flex, add, rot, knee, ankle, p.toe_out))
        return out[LEFT], out[RIGHT]

    def pelvis(self, phi: np.ndarray, amp) -> np.ndarray:
        """Pelvis orientation (N, 3, 3) at the (right-leg) phases ``phi``, its swings scaled by ``amp``."""
        return kin.pelvis_rotation(self._scaled("pelvis_tilt", phi, amp), self.angle("pelvis_list", phi) * amp,
                                   self.angle("pelvis_rotation", phi) * amp)

    def _scaled(self, name: str, phi, gain) -> np.ndarray:
        m = self.coef[name][0]
        return m + np.asarray(gain) * (self.angle(name, phi) - m)

    def warp(self, u: np.ndarray, ds_share: float) -> np.ndarray:
        """Cycle phase [cycles] of the clock phase ``u`` (fractional part used) that gives the double supports
        a share ``ds_share`` of the stride (monotone C1 warp through the contact events)."""
        d = ds_share / 2
        a, b = self.ds_r, self.l_hs
        c = (self.l_hs + self.ds_l)
        knots_u = np.array([0.0, d, 0.5, 0.5 + d, 1.0])
        knots_p = np.array([0.0, a, b, c, 1.0])
        f = PchipInterpolator(knots_u, knots_p)
        frac = u - np.floor(u)
        return self.r_on + f(frac)


# ----------------------------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------------------------
@lru_cache(maxsize=256)
def _calibrated_amplitude(p: GaitProfile, body: Body, kg: KinematicGait) -> float:
    """The sagittal amplitude factor that gives the profile's step length (and so its speed at its cadence).

    The step length is not proportional to the amplitude (the pelvis rotation, the time warp and the foot roll
    add their own), so the first guess from the cycle's natural step is corrected on short quiet walks of
    this body (no variability, no events): the secant of two walks.
    """
    quiet = replace(p, cv_step_length=0.0, cv_step_time=0.0, sd_step_width=0.0, stumble_rate=0.0, freeze_rate=0.0,
                    release_rate=0.0, lurch_rate=0.0)
    cyc = _Cycle(quiet, body, kg)
    want = p.speed

    def speed(a: float) -> float:
        w = _Walk(Subject("calibration", quiet, body), 8.0, np.random.default_rng(0), 2.0, 0.5, -0.25, amp=a, kg=kg,
                  heading=0.0)
        tr = w.run()
        d = tr.com[-100] - tr.com[100]
        return float(np.hypot(d[0], d[1]) / (tr.t[-100] - tr.t[100]))

    a0 = p.step_length / cyc.step_length
    s0 = speed(a0)
    a1 = a0 * want / s0
    s1 = speed(a1)
    if abs(s1 - s0) < 1e-6:
        return a1
    return float(max(0.05, a1 + (want - s1) * (a1 - a0) / (s1 - s0)))


def _progression_heading(pelvis: np.ndarray, t: np.ndarray) -> float:
    """The direction [rad] in which a walk whose feet point along x progresses (least-squares slopes of the
    pelvis's x and y over time).

    A real cycle's left and right legs differ (the crouch cycles most: hip rotation with a flexed knee moves
    the stance foot sideways under the pelvis), so a walk driven by it progresses at an angle to x (up to
    13 cm/s sideways at 0.6 m/s for the crouch blends). The walker turns the whole walk by minus this angle, so
    that it progresses along the corridor with its stance feet still, instead of steering it back by sliding
    them.
    """
    tc = t - t.mean()
    d = float(np.dot(tc, tc))
    vx = float(np.dot(tc, pelvis[:, 0])) / d
    vy = float(np.dot(tc, pelvis[:, 1])) / d
    return math.atan2(vy, vx) if vx > 1e-6 else 0.0


def _smooth(x: np.ndarray, width_s: float) -> np.ndarray:
    """Moving average over ``width_s`` seconds (edges held), for the per-stride parameter series."""
    n = max(int(round(width_s / DT)), 1)
    if n <= 1:
        return x
    k = np.ones(n) / n
    pad = np.concatenate([np.full(n, x[0]), x, np.full(n, x[-1])])
    return np.convolve(pad, k, mode="same")[n:-n]


def _bump(t: np.ndarray, t0: float, rise: float, hold: float, fall: float) -> np.ndarray:
    """0 -> 1 over ``rise`` s from ``t0`` (smoothstep), held for ``hold`` s, back to 0 over ``fall`` s."""
    u1 = np.clip((t - t0) / max(rise, 1e-6), 0.0, 1.0)
    u2 = np.clip((t - (t0 + rise + hold)) / max(fall, 1e-6), 0.0, 1.0)
    s = lambda u: u * u * (3 - 2 * u)  # noqa: E731
    return s(u1) * (1.0 - s(u2))


def simulate_walk(subject: Subject, duration: float, rng: np.random.Generator, warmup: float = 4.0,
                  tail: float = 2.0, laser_x: float = -0.25, gait: KinematicGait | None = None) -> KinematicWalk:
    """Simulate ``duration`` s of walking after ``warmup`` s (cut off: t starts at 0).

    ``laser_x`` [m] is the LRF's x in base_link: the user keeps the profile's ``distance`` (CoM to LRF) from it.
    The trajectory covers [0, duration + tail]; the same subject, duration and generator state give the
    same walk.
    """
    kg = gait if gait is not None else KINEMATIC_GAITS.get(subject.profile.name, KinematicGait())
    return _Walk(subject, duration, rng, warmup, tail, laser_x, kg=kg).run()


class _Walk:
    def __init__(self, subject: Subject, duration: float, rng: np.random.Generator, warmup: float, tail: float,
                 laser_x: float, amp: float | None = None, kg: KinematicGait = KinematicGait(),
                 heading: float | None = None):
        p = subject.profile
        self.kg = kg
        self.s, self.b = subject, subject.body
        self.p = replace(p, step_width=p.step_width if kg.step_width is None else kg.step_width,
                         double_support=p.double_support if kg.double_support is None else kg.double_support)
        self.rng = rng
        self.t0 = -warmup
        self.n = int(round((duration + tail - self.t0) / DT)) + 1
        self.t = np.round(self.t0 + DT * np.arange(self.n), 9)
        self.cyc = _Cycle(self.p, self.b, kg)
        self.events = _schedule_events(self.p, kg, 1.0, max(1.0, duration - 3.0), rng)
        self.laser_x = laser_x
        self.amp = amp
        self.heading = heading  # None: the walk's own progression (_progression_heading); 0 in calibration walks

    # -- the stride clock and per-stride parameters -------------------------------------------------------
    def _clock(self):
        """Clock phase u(t) [strides] (integer = right heel strike of the clock), per-sample amplitude factor,
        hip adduction and flexion offsets (N, 2) [rad], and the freeze / release event bits; sets the freeze and
        release envelopes ``self.freeze`` / ``self.release``."""
        p, rng, n, t = self.p, self.rng, self.n, self.t
        cyc = self.cyc
        amp0 = self.amp if self.amp is not None else _calibrated_amplitude(p, self.b, self.kg)
        add0 = (p.step_width - cyc.step_width) / 2 / self.b.leg_length
        T0 = 2 * p.step_time
        amp = np.empty(n)
        add = np.empty((n, 2))
        flex = np.empty((n, 2))
        u, k_cur = 0.0, None
        T_k = T0
        a_k = amp0
        ad_k = [add0, add0]
        fl_k = [0.0, 0.0]
        ev = np.zeros(n, dtype=np.uint8)
        freeze = np.zeros(n)
        release = np.zeros(n)
        for e in self.events:
            if e.kind == EVENT_FREEZE:
                freeze = np.maximum(freeze, _bump(t, e.t0, 0.3, e.duration - 0.3, 0.5))
                ev[(t >= e.t0) & (t < e.t0 + e.duration + 0.5)] |= EVENT_FREEZE
            elif e.kind == EVENT_RELEASE:
                release = np.maximum(release, _bump(t, e.t0, 0.2, e.duration - 0.2, 0.8))
                ev[(t >= e.t0) & (t < e.t0 + e.duration + 0.8)] |= EVENT_RELEASE
        self.freeze, self.release = freeze, release
        us = np.empty(n)
        for i in range(n):
            k = int(math.floor(u))
            if k != k_cur:  # a new stride: draw its parameters
                k_cur = k
                T_k = T0 * (1.0 + p.cv_step_time * rng.standard_normal())
                a_k = amp0 * (1.0 + p.cv_step_length * rng.standard_normal())
                w = [p.sd_step_width * rng.standard_normal() / 2 / self.b.leg_length for _ in range(2)]
                ad_k = [add0 + w[0], add0 + w[1]]
                fl_k = [math.radians(1.0) * rng.standard_normal() for _ in range(2)]
            f = freeze[i]
            # a freeze: quick small steps in place; a release: hesitant, shorter, slower steps
            T_i = T_k * (1.0 - 0.45 * f) * (1.0 + 0.25 * release[i])
            amp[i] = a_k * (1.0 - 0.88 * f) * (1.0 - 0.35 * release[i])
            add[i] = ad_k
            flex[i] = fl_k
            us[i] = u
            u += DT * (1.0 / T_i)
        return us, _smooth(amp, 0.25), np.column_stack([_smooth(add[:, 0], 0.3), _smooth(add[:, 1], 0.3)]), \
            np.column_stack([_smooth(flex[:, 0], 0.3), _smooth(flex[:, 1], 0.3)]), ev

    def run(self) -> KinematicWalk:
        p, b, t, n, cyc = self.p, self.b, self.t, self.n, self.cyc
        u, amp, add, flex, ev = self._clock()
        phi = cyc.warp(u, p.double_support)
        tl = {"phi_l": phi.copy(), "phi_r": phi.copy(), "amp": amp, "add_l": add[:, 0], "add_r": add[:, 1],
              "flex_l": flex[:, 0], "flex_r": flex[:, 1], "freeze": self.freeze, "release": self.release,
              "ev": ev, "pitch": np.full(n, self.kg.trunk_lean), "roll": np.zeros(n),
              "force_swing_l": np.zeros(n, bool), "force_swing_r": np.zeros(n, bool), "fall": np.zeros(n, bool)}
        for k in ("flex", "add", "knee"):
            for s in SIDES:
                tl[f"x{k}_{s}"] = np.zeros(n)
        trips, falls = [], []
        for e in self.events:
            t_fall = None
            if e.kind == EVENT_LURCH:
                t_fall = self._lurch(e, t, tl)
            elif e.kind == EVENT_STUMBLE:
                trip = self._trip_plan(e, t, tl)
                if trip is not None:
                    trips.append(trip)
                    t_fall = t[trip["i_land"]] if e.fall else None
            if t_fall is not None:
                f = self._fall_plan(t_fall, t, tl)
                if f is not None:
                    falls.append(f)
        # freeze: the trunk bends towards the handles and the body tips forward over the forefeet as the hands
        # go on with the rollator (the forward lean of freezing of gait that precedes its falls); release: upright
        for e in self.events:
            if e.kind == EVENT_FREEZE:
                tip = math.radians(self.rng.uniform(*FREEZE_TIP)) * _bump(t, e.t0, 0.6 * e.duration, 0.4 * e.duration, 0.5)
                tl["xflex_l"] -= tip
                tl["xflex_r"] -= tip
        tl["pitch"] = tl["pitch"] + math.radians(28.0) * tl["freeze"] - math.radians(6.0) * tl["release"]
        contact = self._contacts(tl)
        extra = {f"{k}_{s}": tl[f"x{k}_{s}"] for k in ("flex", "add", "knee") for s in SIDES}
        phi_l, phi_r, amp = tl["phi_l"], tl["phi_r"], tl["amp"]
        legs = cyc.legs(phi_l, phi_r, amp, (tl["add_l"], tl["add_r"]), (tl["flex_l"], tl["flex_r"]),
                        knee_gain=self.kg.knee_flexion_gain, extra=extra)
        pts = {f"{name}_{side}": getattr(leg, name).copy() for side, leg in (("left", legs[0]), ("right", legs[1]))
               for name in POINTS}
        for side in ("left", "right"):
            _toe_joint(pts[f"ball_{side}"], pts[f"toe_{side}"], pts[f"heel_{side}"], b.foot_length)
        pelvis = self._anchor(pts, contact, t)
        world = {k: v + pelvis for k, v in pts.items()}
        world["pelvis"] = pelvis.copy()
        self._fix_feet(world, contact)
        for tr in trips:
            self._trip_swing(tr, world, t)
        for f in falls:
            self._fall_pose(f, world, tl, t)
        heading = self.heading if self.heading is not None else _progression_heading(world["pelvis"], t)
        if heading != 0.0:
            _turn(world, -heading)
        if self.heading is None:
            self._lane_keep(world, contact)
        pelvis = world["pelvis"]
        # trunk: pelvis tilt + lumbar angles of the cycle, the profile's stoop and the events
        rp = cyc.pelvis(phi_r, amp)
        ext = cyc._scaled("lumbar_extension", phi_r, amp) - tl["pitch"]
        bend = cyc.angle("lumbar_bending", phi_r) * amp - tl["roll"]
        axes = kin.trunk_axes(rp, ext, bend, cyc.angle("lumbar_rotation", phi_r) * amp)
        if heading != 0.0:
            axes = _turn_rows(axes, -heading)
        fwd, lat, up = axes[..., 0], axes[..., 1], axes[..., 2]
        hat = b.shoulder_height - b.leg_length
        world["neck"] = pelvis + (b.neck_height - b.leg_length) * up
        sh_mid = pelvis + hat * up
        world["shoulder_left"] = sh_mid + (b.shoulder_width / 2) * lat
        world["shoulder_right"] = sh_mid - (b.shoulder_width / 2) * lat
        world["nose"] = world["neck"] + (b.nose_height - b.neck_height) * up + 0.09 * b.height / 1.65 * fwd
        pitch = np.arctan2(up[:, 0], up[:, 2])
        roll = np.arctan2(up[:, 1], up[:, 2])
        legs_w = tuple(kin.LegPoints(*(world[f"{nm}_{side}"] for nm in POINTS)) for side in ("left", "right"))
        com3 = kin.segmental_com(b, pelvis, sh_mid, legs_w)
        com_vel = np.gradient(com3[:, :2], DT, axis=0)
        ev = tl["ev"]
        rollator, rv, hands = self._rollator(com3, world, t, ev, tl)
        strikes = _strikes(contact, t)
        keep = t >= 0.0
        cut = lambda a: a[keep]  # noqa: E731
        before = [i for i, s in enumerate(strikes) if s.t < 0.0]
        strikes = strikes[before[-1]:] if before else strikes  # from the strike the cut walk starts in
        return KinematicWalk(self.s, t[keep], {k: cut(v) for k, v in world.items()}, cut(com3), cut(com_vel),
                              cut(pitch), cut(roll), cut(rollator), cut(rv), cut(hands), cut(ev), cut(contact),
                              strikes, cyc.name)

    def _contacts(self, tl: dict) -> np.ndarray:
        """Foot contacts (N, 2) [left, right] from each leg's cycle phase, with the events' overrides."""
        cyc = self.cyc
        out = []
        for side, (on, off) in ((LEFT, (cyc.l_on, cyc.l_off)), (RIGHT, (cyc.r_on, cyc.r_off))):
            s = SIDES[side]
            c = ((tl[f"phi_{s}"] - on) % 1.0) < ((off - on) % 1.0)
            c &= ~tl[f"force_swing_{s}"]
            c |= tl["fall"]
            out.append(c)
        return np.column_stack(out)

    @staticmethod
    def _remap(tl: dict, src: np.ndarray, start: int) -> None:
        """Re-time every per-sample series from sample ``start`` on: sample i takes the value at ``src[i]``."""
        for v in tl.values():
            v[start:] = v[src[start:]]

    # -- the body follows the loaded foot -------------------------------------------------------------
    def _anchor(self, pts: dict, contact: np.ndarray, t: np.ndarray) -> np.ndarray:
        return anchor_pelvis(pts, contact, t)

    def _fix_feet(self, world: dict, contact: np.ndarray) -> None:
        """Make the contacts exact: a stance foot does not slide and stands on the floor; a swing foot stays
        above it. The scaled, time-warped cycle leaves small mismatches in double support (both feet cannot
        both be the anchor); they are taken out of the foot and ankle (the knee follows by inverse
        kinematics), and handed back over the following swing so the next step lands where the cycle puts it.
        """
        b = self.b
        n = len(self.t)
        reach = 0.997 * (b.thigh_length + b.shank_length)
        for k, side in enumerate(("left", "right")):
            names = [f"{nm}_{side}" for nm in ("ankle", "heel", "ball", "toe")]
            c = contact[:, k]
            _hold_stance_heading(world, names, c)
            low, vel = _contact_point(np.stack([world[f"{nm}_{side}"] for nm in ("heel", "ball", "toe")], axis=1))
            corr = np.zeros((n, 3))
            on = np.flatnonzero(c & ~np.r_[False, c[:-1]])
            off = np.flatnonzero(~c & np.r_[False, c[:-1]])
            for a in on:
                e = off[off > a]
                e = int(e[0]) if len(e) else n
                drift = np.cumsum(np.vstack([np.zeros((1, 2)), (vel[a + 1:e, :2] + vel[a:e - 1, :2]) / 2 * DT]), axis=0)
                corr[a:e, :2] = -drift
                corr[a:e, 2] = -low[a:e, 2]
                # hand the offset back over the swing that follows (until the next contact)
                nxt = on[on > e]
                stop = int(nxt[0]) if len(nxt) else n
                if e < n and stop > e:
                    s = (np.arange(e, stop) - e + 1) / (stop - e + 1)
                    corr[e:stop, :2] = corr[e - 1, :2] * (1 - s * s * (3 - 2 * s))[:, None]
            for nm in names:
                world[nm] += corr
            # a swing foot clears the floor by at least MIN_CLEARANCE at mid-swing (a toe that drags is a trip,
            # which is an event of its own): lift it where the scaled cycle would not
            lowest = np.minimum.reduce([world[f"{nm}_{side}"][:, 2] for nm in ("heel", "ball", "toe")])
            prog = _swing_progress(c)
            need = MIN_CLEARANCE * b.height / 1.65 * np.sin(np.pi * prog)
            under = _smooth(np.where(~c, np.maximum(need - lowest, 0.0), 0.0), 0.06)
            under[c] = 0.0
            for nm in names:
                world[nm][:, 2] += under
            # the knee follows; an ankle the leg cannot reach is brought within reach
            hip, ankle = world[f"hip_{side}"], world[f"ankle_{side}"]
            d = ankle - hip
            dn = np.linalg.norm(d, axis=1)
            far = dn > reach
            if far.any():
                fix = d * (np.minimum(1.0, reach / np.maximum(dn, 1e-9)) - 1.0)[:, None]
                for nm in names:
                    world[nm] += np.where(far[:, None], fix, 0.0)
            moved = np.any(np.abs(corr) > 1e-9, axis=1) | (under > 0) | far
            if moved.any():
                knee_dir = world[f"knee_{side}"][moved] - (hip[moved] + ankle[moved]) / 2
                world[f"knee_{side}"][moved] = _knee_ik(hip[moved], world[f"ankle_{side}"][moved], b, knee_dir,
                                                       keep_z=True)

    def _lane_keep(self, world: dict, contact: np.ndarray) -> None:
        """Remove the slow lateral drift of the walk (the user steers along the corridor's middle).

        The drift (a 6 s moving average of the pelvis, twice; events such as freezes walk sideways) is taken out
        of the body at once, but out of each foot only while it swings: a stance foot keeps the shift it had when
        it landed, and the swing moves it smoothly to the shift at its next landing. So no stance foot slides;
        the hip moves sideways over its stance foot by the drift of one stance (a few cm at most), the knee
        follows by inverse kinematics.
        """
        b = self.b
        drift = _smooth(_smooth(world["pelvis"][:, 1], 6.0), 6.0)
        feet = {side: [f"{nm}_{side}" for nm in ("ankle", "heel", "ball", "toe")] for side in ("left", "right")}
        knees = {f"knee_{side}" for side in ("left", "right")}
        foot_names = {nm for v in feet.values() for nm in v}
        for k, v in world.items():
            if k not in foot_names and k not in knees:
                v[:, 1] -= drift
        for k, side in enumerate(("left", "right")):
            c = contact[:, k]
            shift = _held_in_stance(drift, c)
            knee_dir = world[f"knee_{side}"] - (world[f"hip_{side}"] + drift[:, None] * [0, 1, 0]
                                                 + world[f"ankle_{side}"]) / 2
            for nm in feet[side]:
                world[nm][:, 1] -= shift
            world[f"knee_{side}"] = _knee_ik(world[f"hip_{side}"], world[f"ankle_{side}"], b, knee_dir, keep_z=True)

    # -- events ---------------------------------------------------------------------------------------
    def _lurch(self, e: _Event, t, tl) -> float | None:
        """Sideways loss of balance: the stance hip is pushed sideways (adduction of the stance leg moves the
        pelvis over and past its foot) and the trunk rolls; the other leg lands as a wide side step."""
        i0 = int(np.searchsorted(t, e.t0))
        if i0 >= len(t) - 1:
            return None
        c = self._contacts(tl)
        while i0 < len(t) - 1 and c[i0].sum() != 1:  # the push comes in single support
            i0 += 1
        side = LEFT if c[i0, LEFT] else RIGHT
        sgn = e.sign
        t0 = t[i0]
        push = _bump(t, t0, 0.15, e.duration - 0.15, 0.6)
        size = math.radians(self.rng.uniform(*LURCH_ADDUCTION) * self.kg.lurch_size)
        s, o = SIDES[side], SIDES[1 - side]
        # adduction of the right (stance) leg moves the pelvis to +y; the left leg's mirror image to -y
        tl[f"xadd_{s}"] += (sgn if side == RIGHT else -sgn) * size * push
        tl["roll"] += sgn * 1.5 * size * push
        step = _bump(t, t0 + 0.1, 0.3, e.duration + 0.4, 0.8)
        tl[f"xadd_{o}"] += (-sgn if side == RIGHT else sgn) * 0.6 * size * step
        tl["ev"][(t >= t0) & (t < t0 + e.duration + 0.6)] |= EVENT_LURCH
        return t0 + e.duration if e.fall else None

    def _trip_plan(self, e: _Event, t, tl):
        """A trip: find the swing it catches; re-time the walk around the stall and the recovery step.

        From the catch the support leg rolls on over its forefoot (its clock slows as it nears the push-off it
        cannot take while the other foot is caught); the caught leg is replaced by the recovery swing
        (``_trip_swing``) and lands at its own heel-strike pose; after landing the support leg's lead over
        the normal timing fades out within a stride.
        """
        n = len(t)
        c = self._contacts(tl)
        i = int(np.searchsorted(t, e.t0))
        while i < n - 1 and c[i].sum() != 1:
            i += 1
        if i >= n - 100:
            return None
        stance = LEFT if c[i, LEFT] else RIGHT
        swing = 1 - stance
        j = i
        while j < n - 1 and not c[j, swing]:
            j += 1
        if j - i < 10 or j >= n - 60:
            return None
        i_c = i + max(int(0.25 * (j - i)), 1)
        stall = e.duration
        # the recovery swing is a minimum-jerk path (peak speed 1.875 x its mean): long enough that the foot,
        # which has up to a stride to travel plus what the body went on during the stall, stays below
        # FOOT_SPEED_LIMIT
        travel = 2.0 * self.p.step_length + self.p.speed * e.duration
        rec = max(self.rng.uniform(*RECOVERY_TIME), 1.875 * travel / FOOT_SPEED_LIMIT)
        i_free = i_c + int(round(stall / DT))
        i_land = i_free + int(round(rec / DT))
        if i_land >= n - 60 or i_land <= j:
            return None
        cyc = self.cyc
        ss, sw = SIDES[stance], SIDES[swing]
        on, off = (cyc.l_on, cyc.l_off) if stance == LEFT else (cyc.r_on, cyc.r_off)
        stance_len = (off - on) % 1.0
        ph = tl[f"phi_{ss}"]
        base = np.floor(ph[i_c] - on)
        ph0 = on + base + ((ph[i_c] - on) % 1.0)
        cap = on + base + stance_len - 0.02
        rate = ((ph[i_c + 1] - ph[i_c]) % 1.0) / DT
        room = max(cap - ph0, 1e-3)
        dt_w = t[i_c:i_land + 1] - t[i_c]
        roll_on = ph0 + room * (1.0 - np.exp(-rate * dt_w / room))
        # re-time: the catch-to-landing window stretches the original catch-to-strike window; later samples
        # are the original ones delayed by (i_land - j)
        src = np.arange(n)
        w = np.arange(i_c, i_land + 1)
        src[i_c:i_land + 1] = np.round(i_c + (w - i_c) * (j - i_c) / (i_land - i_c)).astype(int)
        src[i_land + 1:] = np.clip(np.arange(i_land + 1, n) - (i_land - j), 0, n - 1)
        self._remap(tl, src, i_c)
        lead = roll_on[-1] - tl[f"phi_{ss}"][i_land]
        tl[f"phi_{ss}"][i_c:i_land + 1] = roll_on
        fade = np.clip(1.0 - (t[i_land + 1:] - t[i_land]) / (4 * self.p.step_time), 0.0, 1.0)
        tl[f"phi_{ss}"][i_land + 1:] += lead * fade * fade * (3 - 2 * fade)
        tl[f"force_swing_{sw}"][i_c:i_land] = True
        tl["ev"][max(i_c - 5, 0):min(i_land + 40, n)] |= EVENT_STUMBLE
        size = math.radians(self.rng.uniform(12.0, 22.0)) * self.kg.trip_pitch
        tl["pitch"] += size * _bump(t, t[i_c], (t[i_land] - t[i_c]) + 0.05, 0.1, 0.9)
        # the body keeps its forward momentum: the support leg tips forward over its forefoot as a whole
        # (the heel rises, the hip goes ahead of the foot) until the recovery foot lands, then straightens
        tip = math.radians(self.rng.uniform(8.0, 14.0)) * self.kg.trip_pitch
        tl[f"xflex_{ss}"] -= tip * _bump(t, t[i_c], t[i_land] - t[i_c], 0.0, 0.5)
        return {"swing": swing, "i_c": i_c, "i_free": i_free, "i_land": i_land}

    def _trip_swing(self, tr: dict, world: dict, t: np.ndarray) -> None:
        """The caught foot: fixed on the floor during the stall, then a quick recovery swing to where the leg's
        own kinematics put it at landing; the knee by inverse kinematics, the hip–ankle distance kept within
        reach (a stall that would over-stretch the leg drags the foot along: it is pulled free)."""
        b = self.b
        side = ("left", "right")[tr["swing"]]
        i_c, i_free, i_land = tr["i_c"], tr["i_free"], tr["i_land"]
        foot = ("ankle", "heel", "ball", "toe")
        caught = {nm: world[f"{nm}_{side}"][i_c].copy() for nm in foot}
        land = {nm: world[f"{nm}_{side}"][i_land].copy() for nm in foot}
        hip = world[f"hip_{side}"]
        reach = b.thigh_length + b.shank_length
        # a recovery swing that would exceed FOOT_SPEED_LIMIT (minimum jerk: peak 1.875 x mean) starts earlier,
        # shortening the stall
        dist = max(float(np.hypot(*(land[nm][:2] - caught[nm][:2]))) for nm in foot)
        need = int(math.ceil(1.875 * dist / FOOT_SPEED_LIMIT / DT))
        if i_land - i_free < need:
            i_free = max(i_c + 3, i_land - need)
        m = i_land - i_free
        s = np.linspace(0.0, 1.0, m + 1)
        sm = s ** 3 * (10 - 15 * s + 6 * s * s)
        lift = 0.07 * b.height / 1.65 * np.sin(np.pi * s)
        for nm in foot:
            arr = world[f"{nm}_{side}"]
            arr[i_c:i_free] = caught[nm]
            path = caught[nm][None, :] + sm[:, None] * (land[nm] - caught[nm])[None, :]
            path[:, 2] += lift
            arr[i_free:i_land + 1] = path
        seg = slice(i_c, i_land + 1)
        a = world[f"ankle_{side}"][seg]
        d = a - hip[seg]
        dn = np.linalg.norm(d, axis=1)
        lim = 0.985 * reach
        if np.any(dn > lim):
            shift = d * (np.minimum(1.0, lim / np.maximum(dn, 1e-9)) - 1.0)[:, None]
            for nm in foot:
                world[f"{nm}_{side}"][seg] += shift
        world[f"knee_{side}"][seg] = _knee_ik(hip[seg], world[f"ankle_{side}"][seg], b,
                                             world[f"toe_{side}"][seg] - world[f"heel_{side}"][seg])

    def _fall_plan(self, t_fall: float, t, tl) -> dict | None:
        """A fall at ``t_fall``: the walk stops (every series held) for the collapse, the rest on the rollator
        and the standing up; the rest of the walk is delayed by that long."""
        n = len(t)
        i0 = int(np.searchsorted(t, t_fall))
        if i0 >= n - 10:
            return None
        rest = self.rng.uniform(*FALL_REST)
        total = int(round((FALL_COLLAPSE + rest + FALL_STAND) / DT))
        i_end = min(i0 + total, n)
        src = np.arange(n)
        src[i0:i_end] = i0
        src[i_end:] = np.arange(i_end, n) - total
        self._remap(tl, src, i0)
        tl["fall"][i0:i_end] = True
        tl["ev"][i0:i_end] |= EVENT_FALL
        tl["freeze"][i0:i_end] = 0.0
        tl["release"][i0:i_end] = 0.0
        env = _bump(t, t[i0], FALL_COLLAPSE, rest, FALL_STAND)
        tl["pitch"] += math.radians(50.0) * env
        return {"i0": i0, "i_end": i_end, "env": env}

    def _fall_pose(self, f: dict, world: dict, tl: dict, t) -> None:
        """The collapse: feet stay, the pelvis sinks and goes forward over them, knees by inverse kinematics."""
        b = self.b
        seg = slice(f["i0"], f["i_end"])
        env = f["env"][seg]
        drop = 0.20 * b.leg_length * env
        fwd = 0.10 * b.height / 1.65 * env
        for nm in ("pelvis", "hip_left", "hip_right"):
            world[nm][seg, 0] += fwd
            world[nm][seg, 2] -= drop
        for side in ("left", "right"):
            world[f"knee_{side}"][seg] = _knee_ik(world[f"hip_{side}"][seg], world[f"ankle_{side}"][seg], b,
                                                 world[f"toe_{side}"][seg] - world[f"heel_{side}"][seg])

    # -- the rollator ---------------------------------------------------------------------------------
    def _rollator(self, com3: np.ndarray, world: dict, t: np.ndarray, ev: np.ndarray, tl: dict):
        """base_link origin (N, 2) in odom, forward speed (N,), hands on (N,)."""
        p = self.p
        n = len(t)
        target = com3[:, 0] - self.laser_x + p.distance  # the LRF stays ``distance`` ahead of the CoM
        hands = tl["release"] < 0.5
        x = np.empty(n)
        v = np.empty(n)
        x[0], v[0] = target[0], p.speed
        tau = 0.35
        fall = (ev & EVENT_FALL) > 0
        for i in range(1, n):
            if fall[i]:
                v[i] = 0.0  # braked under the user's weight
            elif hands[i]:
                # pushed towards the usual distance: a smooth follower (critically damped)
                a = (target[i] - x[i - 1]) / tau ** 2 - 2.0 * v[i - 1] / tau + 2.0 * ((target[i] - target[i - 1]) / DT) / tau
                v[i] = max(v[i - 1] + a * DT, 0.0)
            else:
                v[i] = v[i - 1] * (1.0 - DT / 1.5)  # coasting away
            x[i] = x[i - 1] + v[i] * DT
        y = _smooth(world["pelvis"][:, 1], 3.0)
        v = np.gradient(x, DT)
        return np.column_stack([x, y]), v, hands


def _turn(world: dict, angle: float) -> None:
    """Turn every point series (N, 3) of ``world`` by ``angle`` [rad] about the odom z axis, in place."""
    c, s = math.cos(angle), math.sin(angle)
    for v in world.values():
        x = v[:, 0].copy()
        v[:, 0] = c * x - s * v[:, 1]
        v[:, 1] = s * x + c * v[:, 1]


def _turn_rows(axes: np.ndarray, angle: float) -> np.ndarray:
    """Frames (N, 3, 3) whose columns are axes in odom, turned by ``angle`` [rad] about z."""
    c, s = math.cos(angle), math.sin(angle)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.einsum("ij,njk->nik", rz, axes)


def anchor_pelvis(pts: dict, contact: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Pelvis trajectory (N, 3) in odom that keeps the loaded foot's floor contact still: ``pts`` holds each
    leg's ``{heel,ball,toe}_{left,right}`` (N, 3) relative to the pelvis, ``contact`` (N, 2) the feet's
    contacts. The load is 1 on a single stance foot and passes from the trailing to the leading foot over a
    double support (``_load_share``); the pelvis moves against the loaded contact point's velocity."""
    low, vel = [], []
    for side in ("left", "right"):
        p, v = _contact_point(np.stack([pts[f"{nm}_{side}"] for nm in ("heel", "ball", "toe")], axis=1))
        low.append(p)
        vel.append(v)
    w = _load_share(contact, t)
    v = -(w[:, :1] * vel[0][:, :2] + w[:, 1:] * vel[1][:, :2])
    xy = np.cumsum(np.vstack([np.zeros((1, 2)), (v[1:] + v[:-1]) / 2 * DT]), axis=0)
    z = -(w[:, 0] * low[0][:, 2] + w[:, 1] * low[1][:, 2])
    return np.column_stack([xy, z])


def _knee_ik(hip: np.ndarray, ankle: np.ndarray, body: Body, foot_dir: np.ndarray, keep_z: bool = False) -> np.ndarray:
    """Knee (M, 3) between hip and ankle, bending towards ``foot_dir`` (its horizontal part unless ``keep_z``)."""
    f = np.array(foot_dir, dtype=float)
    if not keep_z:
        f[:, 2] = 0.0
    f /= np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-9)
    return two_link_knee(hip, ankle, body.thigh_length, body.shank_length, f)


def _toe_joint(ball: np.ndarray, toe: np.ndarray, heel: np.ndarray, foot_length: float) -> None:
    """The toes bend at the ball (metatarsophalangeal joint): when the heel rises past the point where the rigid
    foot's toe tip would dip below the ball, the toes stay level (in place, arrays (N, 3) in any frame with
    z up), so push-off rolls on the ball instead of pressing the toe tip through the floor."""
    dip = toe[:, 2] < ball[:, 2]
    if dip.any():
        fwd = toe[dip, :2] - heel[dip, :2]
        fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
        toe[dip, :2] = ball[dip, :2] + (kin.FOOT_TOE - kin.FOOT_BALL) * foot_length * fwd
        toe[dip, 2] = ball[dip, 2]


def _hold_stance_heading(world: dict, names: list[str], c: np.ndarray) -> None:
    """A stance foot keeps the heading it landed with: the yaw the chain gives it during the stance (hip
    rotation and adduction under a loaded forefoot would pivot the heel over the floor) is turned back about
    its contact point, and handed back over the following swing. ``names``: ankle, heel, ball, toe series."""
    ankle, heel, ball, toe = (world[nm] for nm in names)
    n = len(c)
    h = np.unwrap(np.arctan2(toe[:, 1] - heel[:, 1], toe[:, 0] - heel[:, 0]))
    turn = np.zeros(n)
    on = np.flatnonzero(c & ~np.r_[False, c[:-1]])
    off = np.flatnonzero(~c & np.r_[False, c[:-1]])
    for a in on:
        e = off[off > a]
        e = int(e[0]) if len(e) else n
        turn[a:e] = -(h[a:e] - h[a])
        nxt = on[on > e]
        stop = int(nxt[0]) if len(nxt) else n
        if e < n and stop > e:
            s = (np.arange(e, stop) - e + 1) / (stop - e + 1)
            turn[e:stop] = turn[e - 1] * (1 - s * s * (3 - 2 * s))
    if not np.any(np.abs(turn) > 1e-9):
        return
    pivot, _ = _contact_point(np.stack([heel, ball, toe], axis=1))
    cs, sn = np.cos(turn), np.sin(turn)
    for arr in (ankle, heel, ball, toe):
        dx, dy = arr[:, 0] - pivot[:, 0], arr[:, 1] - pivot[:, 1]
        arr[:, 0] = pivot[:, 0] + cs * dx - sn * dy
        arr[:, 1] = pivot[:, 1] + sn * dx + cs * dy


def _held_in_stance(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``x`` (N,) as a foot with contacts ``c`` (N,) carries it: held at its landing value through each stance,
    moving smoothly (smoothstep) over each swing to the value at the next landing."""
    n = len(x)
    out = x.copy()
    on = np.flatnonzero(c & ~np.r_[False, c[:-1]])
    off = np.flatnonzero(~c & np.r_[False, c[:-1]])
    for a in on:
        e = off[off > a]
        e = int(e[0]) if len(e) else n
        out[a:e] = x[a]
    for a in off:
        nxt = on[on > a]
        e = int(nxt[0]) if len(nxt) else n
        target = x[e] if e < n else x[n - 1]
        s = (np.arange(a, e) - a + 1) / (e - a + 1)
        out[a:e] = out[a - 1] + (target - out[a - 1]) * s * s * (3 - 2 * s)
    return out


def _swing_progress(c: np.ndarray) -> np.ndarray:
    """Progress in [0, 1] through each swing (samples without contact), 0 in stance."""
    out = np.zeros(len(c))
    off = np.flatnonzero(~c & np.r_[True, c[:-1]])
    for a in off:
        e = a
        while e < len(c) and not c[e]:
            e += 1
        out[a:e] = (np.arange(a, e) - a + 0.5) / max(e - a, 1)
    return out


def _contact_point(cand: np.ndarray, sigma: float = 0.003) -> tuple[np.ndarray, np.ndarray]:
    """The foot's floor contact (N, 3) and its velocity from its heel, ball and toe points (N, 3, 3).

    The points nearest the floor carry the weight (exp(-height / ``sigma``) relative to the lowest): a foot
    rolling from heel to ball to toe hands over smoothly, and a foot flat on its forefoot is held by both
    ball and toe rather than flickering between them.
    """
    z = cand[:, :, 2]
    w = np.exp(-(z - z.min(axis=1, keepdims=True)) / sigma)
    w /= w.sum(axis=1, keepdims=True)
    vel = np.gradient(cand, DT, axis=0)
    return np.einsum("nk,nkj->nj", w, cand), np.einsum("nk,nkj->nj", w, vel)


def _load_share(contact: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Share of the body's load (N, 2) on [left, right]: 1 on a lone stance foot; in a double support it passes
    from the foot that was loaded to the one that struck, smoothly over the double support; with no contact
    (never in a walk) the last load is held."""
    n = len(t)
    w = np.zeros((n, 2))
    both = contact[:, 0] & contact[:, 1]
    i = 0
    last = np.array([0.5, 0.5])
    while i < n:
        if both[i]:
            j = i
            while j < n and both[j]:
                j += 1
            prev = contact[i - 1] if i > 0 else np.array([True, False])
            lead = 1 if prev[0] else 0  # the right foot leads unless only it was down before
            m = j - i
            s = (np.arange(m) + 0.5) / m
            s = s * s * (3 - 2 * s)
            w[i:j, lead] = s
            w[i:j, 1 - lead] = 1 - s
            i = j
            last = w[j - 1]
            continue
        if contact[i, 0]:
            w[i] = (1.0, 0.0)
        elif contact[i, 1]:
            w[i] = (0.0, 1.0)
        else:
            w[i] = last
        last = w[i]
        i += 1
    return w


def _strikes(contact: np.ndarray, t: np.ndarray) -> list[Strike]:
    """Heel strikes (a foot's contact begins) with the double support that follows (until the other lifts)."""
    out: list[Strike] = []
    n = len(t)
    for side in (LEFT, RIGHT):
        on = np.flatnonzero(contact[1:, side] & ~contact[:-1, side]) + 1
        for i in on:
            j = i
            other = 1 - side
            while j < n and contact[j, other]:
                j += 1
            out.append(Strike(side, float(t[i]), float(t[j] - t[i]) if j < n else float(t[-1] - t[i])))
    out.sort(key=lambda s: s.t)
    if not out:
        out = [Strike(LEFT, float(t[0]), 0.0)]
    return out
