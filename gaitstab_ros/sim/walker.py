"""The walker: a person stepping behind a rollator, with CoM dynamics coupled to foot placement.

Model (world frame ``odom``: x along the corridor, y left, z up; the rollator drives along +x):

* **CoM**: linear inverted pendulum (LIPM) of length l = CoM height, c'' = w^2 (c - p) + a, w = sqrt(g/l), with
  p the centre of pressure (CoP) and a the sum of the handles' support, slow random trunk sway and the
  accelerations of pathological events. Integrated exactly over each 10 ms step (piecewise-constant p, a).
* **CoP**: rolls from heel to forefoot of the stance foot in single support and moves from the trailing
  forefoot to the leading heel during each double support.
* **Foot placement**: when a foot lifts off, the walker predicts Hof's extrapolated CoM (XCoM,
  the divergent component of the LIPM) at the planned heel strike and places the foot at a constant offset
  from it (Hof 2008's foot-placement rule), plus step-to-step noise. The offsets adapt slowly so that the
  habitual step length and width of the profile come out; ``placement_gain`` scales the corrective part
  (under-stepping when < 1). Steps are limited in length and width, and a clipped step is followed by a
  quicker one.
* **Rollator**: driven forward by the user at the intended speed, keeping the usual distance; while the
  hands are on the handles they pull the CoM towards its usual place relative to the rollator
  (spring–damper, stiffening beyond 12 cm: the user braces on the handles) and carry a forward lean.
* **Events** (Poisson, from the profile's rates): stumble (the swing foot catches for 0.1–0.25 s and lands
  short, the body pitches forward), freeze (steps in place while the upper body and rollator go on),
  release of the handles (a push backwards, hesitant steps, the rollator coasts away), lateral lurch.

Safe and Fall Risk frames are *not* chosen here: they follow from where the CoM goes relative to the feet
(``gaitstab_ros.stability.margins``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gaitstab_ros.sim.profiles import Subject
from gaitstab_ros.types import GaitPhase

GRAVITY = 9.81
DT = 0.01  # [s] integration step of the walker

EVENT_STUMBLE = 1
EVENT_FREEZE = 2
EVENT_RELEASE = 4
EVENT_LURCH = 8
EVENT_NAMES = {EVENT_STUMBLE: "stumble", EVENT_FREEZE: "freeze", EVENT_RELEASE: "release", EVENT_LURCH: "lurch"}

LEFT, RIGHT = 0, 1
_SIDE_SIGN = (1.0, -1.0)  # lateral sign of each foot: left +y, right -y

# The arms on the handles hold the body beyond this distance [m] from its usual place relative to the
# rollator, with this stiffness [1/s^2] and damping [1/s]
TETHER_SLACK = 0.25
TETHER_STIFFNESS = 40.0
TETHER_DAMPING = 6.0

# The user keeps to the middle of the corridor (odom y = 0): each lateral foot-placement aim moves by this
# share of the feet's lateral offset from it, at most LANE_MAX_SHIFT [m]. Without it the lateral position was
# a random walk and the rollator strayed up to 0.95 m from the middle, through pillars and into the walls.
LANE_GAIN = 0.1
LANE_MAX_SHIFT = 0.03

# Without the handles, beyond this CoM-CoP distance [m] the user grabs them again
GRAB_DISTANCE = 0.45
# A freeze ends when the CoM is this far [m] ahead of the leading foot
FREEZE_BREAK = 0.45

# CoP positions along the foot's long axis, as fractions of the foot length from its centre
_COP_HEEL, _COP_TOE = -0.30, 0.35


@dataclass
class Placement:
    """One foot contact: where the foot stands [m, rad] and when [s] it lands and lifts."""

    x: float
    y: float
    heading: float
    t_on: float
    t_off: float = math.inf
    clearance: float = 0.1       # peak ankle lift of the swing that brings the foot here [m]
    stall_start: float = math.inf  # a trip froze the swing that brings the foot here from this time [s]
    stall: float = 0.0             # ... for this long [s]


@dataclass
class Strike:
    """One heel strike of the step schedule: which foot, when, and how long the double support lasts [s]."""

    side: int
    t: float
    ds: float


class SampledWalk:
    """What every walk offers its sensors: signals sampled every ``DT`` s on ``t``, evaluated at other times
    (sensor stamps are not on the grid), and the ground-truth gait phase from its ``strikes``.

    A subclass provides ``t``, ``com``, ``com_vel``, ``rollator``, ``rollator_vel``, ``hands_on``, ``events``
    and ``strikes``.
    """

    def _interp(self, arr: np.ndarray, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if arr.ndim == 1:
            return np.interp(t, self.t, arr)
        return np.stack([np.interp(t, self.t, arr[:, j]) for j in range(arr.shape[1])], axis=-1)

    def _nearest(self, arr: np.ndarray, t) -> np.ndarray:
        idx = np.clip(np.searchsorted(self.t, np.atleast_1d(t) - DT / 2), 0, len(self.t) - 1)
        return arr[idx]

    def com_at(self, t) -> np.ndarray:
        return self._interp(self.com, t)

    def com_vel_at(self, t) -> np.ndarray:
        return self._interp(self.com_vel, t)

    def rollator_at(self, t) -> np.ndarray:
        return self._interp(self.rollator, t)

    def rollator_vel_at(self, t) -> np.ndarray:
        return self._interp(self.rollator_vel, t)

    def hands_on_at(self, t) -> np.ndarray:
        return self._nearest(self.hands_on, t)

    def events_at(self, t) -> np.ndarray:
        return self._nearest(self.events, t)

    def phase_at(self, t) -> np.ndarray:
        """Ground-truth ``GaitPhase`` values (uint8) at times ``t`` from the contact schedule.

        A double support is named after the foot whose heel strike began it.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ts = np.array([s.t for s in self.strikes])
        i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1)
        side = np.array([s.side for s in self.strikes])[i]
        ds = (t - ts[i]) < np.array([s.ds for s in self.strikes])[i]
        phase = np.where(side == LEFT,
                         np.where(ds, GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.LEFT_STANCE_RIGHT_SWING),
                         np.where(ds, GaitPhase.RIGHT_DOUBLE_SUPPORT, GaitPhase.RIGHT_STANCE_LEFT_SWING))
        return phase.astype(np.uint8)


@dataclass
class WalkTrajectory(SampledWalk):
    """The walker's output: CoM, rollator and event samples every ``DT`` s, and the feet's contacts.

    Sampled arrays have one row per time in ``t`` (world frame ``odom``). Evaluate anything at other times
    with the ``*_at`` methods (sensor stamps are not on the grid).
    """

    subject: Subject
    t: np.ndarray                # (N,) [s]
    com: np.ndarray              # (N, 2) CoM projection [m]
    com_vel: np.ndarray          # (N, 2) [m/s]
    rollator: np.ndarray         # (N, 2) base_link origin in odom [m] (the rollator keeps heading 0)
    rollator_vel: np.ndarray     # (N,) forward speed [m/s]
    hands_on: np.ndarray         # (N,) bool
    lean: np.ndarray             # (N,) forward offset of the CoM carried by the handles [m]
    events: np.ndarray           # (N,) bit mask of EVENT_*
    placements: tuple[list[Placement], list[Placement]] = field(default_factory=lambda: ([], []))
    strikes: list[Strike] = field(default_factory=list)

    @property
    def omega(self) -> float:
        return math.sqrt(GRAVITY / self.subject.body.com_height)

    # -- sampled signals at arbitrary times (the rest: SampledWalk) -------------------------------------
    def lean_at(self, t) -> np.ndarray:
        return self._interp(self.lean, t)

    # -- feet -----------------------------------------------------------------------------------------
    def foot_at(self, side: int, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One foot at times ``t``: centre (M, 2) [m], heading (M,) [rad], sole lift (M,) [m], in stance (M,).

        In swing the foot follows a minimum-jerk path between its contacts, lifted by ``clearance`` sin(pi s).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pl = self.placements[side]
        t_on = np.array([p.t_on for p in pl])
        t_off = np.array([p.t_off for p in pl])
        xyh = np.array([[p.x, p.y, p.heading] for p in pl])
        i = np.clip(np.searchsorted(t_on, t, side="right") - 1, 0, len(pl) - 1)
        j = np.minimum(i + 1, len(pl) - 1)
        stance = (t < t_off[i]) | (j == i)
        # swing progress in [0, 1], with a trip's stall cut out of the clock
        start, end = t_off[i], t_on[j]
        stall0 = np.array([p.stall_start for p in pl])[j]
        stall = np.array([p.stall for p in pl])[j]
        moving = (t - start) - np.clip(t - stall0, 0.0, stall)
        dur = np.maximum(end - start - stall, 1e-6)
        s = np.clip(np.where(stance, 0.0, moving / dur), 0.0, 1.0)
        sh = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # minimum jerk
        a, b = xyh[i], xyh[j]
        dh = (b[:, 2] - a[:, 2] + math.pi) % (2 * math.pi) - math.pi
        centre = a[:, :2] + sh[:, None] * (b[:, :2] - a[:, :2])
        heading = a[:, 2] + sh * dh
        clearance = np.array([p.clearance for p in pl])[j]
        lift = np.where(stance, 0.0, clearance * np.sin(np.pi * s))
        return centre, heading, lift, stance

    def heel_rise_at(self, side: int, t) -> np.ndarray:
        """Heel lift [m] of a stance foot in its last double support (push-off), 0 otherwise."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pl = self.placements[side]
        t_off = np.array([p.t_off for p in pl])
        t_on = np.array([p.t_on for p in pl])
        i = np.clip(np.searchsorted(t_on, t, side="right") - 1, 0, len(pl) - 1)
        lead = 0.18  # [s] the heel rises over the last part of stance
        u = np.clip((t - (t_off[i] - lead)) / lead, 0.0, 1.0)
        return np.where(t < t_off[i], 0.05 * u, 0.0)


# ----------------------------------------------------------------------------------------------------------
# Event schedule
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Event:
    kind: int
    t0: float
    duration: float
    sign: float = 1.0
    fall: bool = False   # (walker from real gait) the event ends in a fall


def schedule_events(p, t_start: float, t_end: float, rng: np.random.Generator,
                    lurch_duration: tuple[float, float] = (0.25, 0.4), gap: float = 1.5,
                    fall_share: float | None = None, fall_gap: float | None = None) -> list[_Event]:
    """Non-overlapping events from the profile's Poisson rates, at least ``gap`` s apart.

    With ``fall_share`` (the walker from real gait) each stumble and lurch also draws whether it ends in a
    fall, and a fall keeps the next event ``fall_gap`` s away; without it no such draw is made (the random
    stream of this walker is unchanged).
    """
    kinds = [(EVENT_STUMBLE, p.stumble_rate, (0.12, 0.25)), (EVENT_FREEZE, p.freeze_rate, p.freeze_duration),
             (EVENT_RELEASE, p.release_rate, p.release_duration), (EVENT_LURCH, p.lurch_rate, lurch_duration)]
    cand: list[_Event] = []
    for kind, rate, (dmin, dmax) in kinds:
        if rate <= 0:
            continue
        n = rng.poisson(rate * (t_end - t_start) / 60.0)
        for t0 in np.sort(rng.uniform(t_start, t_end, size=n)):
            fall = fall_share is not None and kind in (EVENT_STUMBLE, EVENT_LURCH) and rng.random() < fall_share
            cand.append(_Event(kind, float(t0), float(rng.uniform(dmin, dmax)), float(rng.choice([-1.0, 1.0])),
                               bool(fall)))
    cand.sort(key=lambda e: e.t0)
    out: list[_Event] = []
    busy_until = -math.inf
    for e in cand:
        if e.t0 >= busy_until:
            out.append(e)
            busy_until = e.t0 + e.duration + (fall_gap if e.fall else gap)
    return out


# ----------------------------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------------------------
def _xcom_after(xi0, p0, p1, duration: float, w: float):
    """XCoM after ``duration`` with the CoP moving linearly from p0 to p1 (xi' = w (xi - p)); scalars or arrays."""
    e = math.exp(w * duration)
    pdot = (p1 - p0) / max(duration, 1e-6)
    return p1 + (xi0 - p0) * e - pdot * (e - 1.0) / w


def steady_orbit(L: float, W: float, T: float, D: float, foot_length: float, w: float,
                 toe_out: float = 0.0) -> dict[str, float]:
    """The periodic LIPM orbit of steady gait (steps of length L, width W, time T, double support D).

    In each step the CoP moves from the trailing forefoot to the leading heel during double support, then
    from heel to forefoot (feet turned out by ``toe_out``). The XCoM maps are linear, so the orbit has a
    closed form (sagittal: repeats one step ahead; lateral: mirrored between feet W apart). Returns the
    XCoM at a left heel strike with the left foot at (0, W/2) (``xi_x``, ``xi_y``) and the XCoM relative to
    the stance foot at the end of its double support, ``b_x`` forward and ``b_y`` outward [m]: the aim of
    ``_place_foot``.
    """
    ch, sh = math.cos(toe_out), math.sin(toe_out)
    hx, tx = _COP_HEEL * foot_length * ch, _COP_TOE * foot_length * ch
    hy, ty = _COP_HEEL * foot_length * sh, _COP_TOE * foot_length * sh  # outward shifts of heel / toe
    S = T - D

    def xi_end(xi0, p0, p1, p2, p3):
        return _xcom_after(_xcom_after(xi0, p0, p1, D, w), p2, p3, S, w)

    beta = xi_end(0.0, -L + tx, hx, hx, tx)
    alpha = xi_end(1.0, -L + tx, hx, hx, tx) - beta
    e = (L - beta) / (alpha - 1.0)  # xi(T) = L + e: the orbit repeats one step ahead
    # lateral, left stance foot at +W/2, trailing right foot at -W/2 (its toe turned out to -y)
    yl_h, yl_t, yr_t = W / 2 + hy, W / 2 + ty, -W / 2 - ty
    by = xi_end(0.0, yr_t, yl_h, yl_h, yl_t)
    ay = xi_end(1.0, yr_t, yl_h, yl_h, yl_t) - by
    z = -by / (ay + 1.0)  # xi_y(T) = -xi_y(0): mirror image on the other foot
    b_x = _xcom_after(e, -L + tx, hx, D, w)
    b_y = _xcom_after(z, yr_t, yl_h, D, w) - W / 2
    return {"xi_x": float(e), "xi_y": float(z), "b_x": float(b_x), "b_y": float(b_y)}


def _place_foot(xi_strike: float, toe: float, b: float, heel_offset: float, D: float, w: float) -> float:
    """Foot position (one axis) that puts the XCoM at ``b`` from it when the next double support ends.

    The XCoM is ``xi_strike`` at heel strike; during the double support (``D`` s) the CoP moves from the
    stance foot's forefoot ``toe`` to the new foot's heel (new foot + ``heel_offset``). Solving the linear
    XCoM map for the new foot makes the rule dead-beat: whatever the XCoM at heel strike, it is back at
    ``b`` from the new foot once the weight has moved onto it (Hof 2008's constant-offset rule, applied to
    the end of the weight transfer).
    """
    E = math.exp(w * D)
    kappa = (E - 1.0) / (w * D)
    return (heel_offset * (1.0 - kappa) + (xi_strike - toe) * E + toe * kappa - b) / kappa


def _xcom_for_foot(foot: float, toe: float, b: float, heel_offset: float, D: float, w: float) -> float:
    """Inverse of ``_place_foot``: the heel-strike XCoM for which ``foot`` is the right place."""
    E = math.exp(w * D)
    kappa = (E - 1.0) / (w * D)
    return (kappa * foot + b - heel_offset * (1.0 - kappa) - toe * kappa) / E + toe


def _tether_pull(dx: float, dy: float, vx_rel: float, vy_rel: float) -> tuple[float, float]:
    """Acceleration [m/s^2] of the arms on the handles on a CoM ``dx``, ``dy`` [m] from its usual place relative
    to the rollator, moving at ``vx_rel``, ``vy_rel`` [m/s] relative to it: a stiff, damped tether beyond
    ``TETHER_SLACK``, nothing within it."""
    fx = fy = 0.0
    if abs(dx) > TETHER_SLACK:
        fx = -TETHER_STIFFNESS * (dx - math.copysign(TETHER_SLACK, dx)) - TETHER_DAMPING * vx_rel
    if abs(dy) > TETHER_SLACK:
        fy = -TETHER_STIFFNESS * (dy - math.copysign(TETHER_SLACK, dy)) - TETHER_DAMPING * vy_rel
    return fx, fy


def _lipm_advance(c: float, v: float, e: float, w: float, ch: float, sh: float) -> tuple[float, float]:
    """Exact LIPM step of one axis: CoM ``c`` and velocity ``v`` about the fixed point ``e`` (the CoP shifted by
    the other accelerations, ``p - a / w^2``); ``ch``, ``sh`` are cosh and sinh of ``w`` times the step."""
    d = c - e
    return e + d * ch + v * sh / w, d * w * sh + v * ch


class _Walker:
    """The integration loop of ``simulate_walk`` (scalar Python for speed: 100 state updates per second)."""

    def __init__(self, subject: Subject, rng: np.random.Generator, t0: float, laser_x: float):
        self.s = subject
        self.p = p = subject.profile
        self.rng = rng
        b = subject.body
        self.fl, self.fw = b.foot_length, b.foot_width
        self.T_nom, self.L_nom, self.W_nom = p.step_time, p.step_length, p.step_width
        self.L_max, self.L_min = 1.0 * b.leg_length, -0.3
        self.W_min, self.W_max = 0.6 * b.foot_width, 0.5
        self.com_rel = laser_x - p.distance  # usual CoM x in base_link [m]
        w_free = math.sqrt(GRAVITY / b.com_height)
        # weight carried by the arms on the handles does not topple the body: a slower pendulum.
        # Keys: "held" (hands on the handles), "free" (hands off).
        D_nom = p.double_support * self.T_nom
        self.aims = {}
        for held, share in (("held", p.arm_support), ("free", 0.0)):
            w = w_free * math.sqrt(1.0 - share)
            orb = steady_orbit(self.L_nom, self.W_nom, self.T_nom, D_nom, self.fl, w, p.toe_out)
            b_a = steady_orbit(self.L_nom + 0.1, self.W_nom, self.T_nom, D_nom, self.fl, w, p.toe_out)["b_x"]
            b1 = (b_a - orb["b_x"]) / 0.1  # the sagittal aim is linear in the step length: b0 + b1 L
            self.aims[held] = (w, orb["b_x"] - b1 * self.L_nom, b1, orb["b_y"], orb)
        # start on the orbit: left heel strike at (0, W/2), moving at the nominal speed, hands on
        w, *_, orb = self.aims["held"]
        h_l, h_r = p.toe_out, -p.toe_out
        self.heading = (h_l, h_r)
        xl, yl = 0.0, self.W_nom / 2
        self.placements = ([Placement(xl, yl, h_l, t0, clearance=p.foot_clearance)],
                           [Placement(xl - self.L_nom, -yl, h_r, t0 - self.T_nom, clearance=p.foot_clearance)])
        self.hands_on = True
        self.grip = "held"
        self.lean = p.lean
        xi_x, xi_y = xl + orb["xi_x"] + self.lean, orb["xi_y"]
        self.vx, self.vy = p.speed, 0.0
        self.cx, self.cy = xi_x - self.vx / w, xi_y - self.vy / w
        self.strikes = [Strike(RIGHT, t0 - self.T_nom, D_nom), Strike(LEFT, t0, D_nom)]
        self.stance, self.t_hs, self.T_cur, self.ds_cur = LEFT, t0, self.T_nom, D_nom
        self.planned = False
        self.next_T, self.next_D = self.T_nom, D_nom
        self.target = (xi_x + self.L_nom, -xi_y)  # XCoM wanted at the next heel strike
        self.quick_next = False
        self.rx, self.ry = self.cx - self.com_rel, 0.0  # rollator (base_link origin) in odom
        self.rv = p.speed
        self.regrasp_from = math.inf
        self.trip_push_until = -math.inf
        self.pending_trip: _Event | None = None
        self.freeze_broken = False
        self.tether_offset = 0.0

    # -- helpers --------------------------------------------------------------------------------------
    def _cop(self, pl: Placement, frac: float) -> tuple[float, float]:
        """A point on a foot's long axis, ``frac`` foot lengths from its centre, shifted by the lean."""
        return (pl.x + math.cos(pl.heading) * frac * self.fl + self.lean,
                pl.y + math.sin(pl.heading) * frac * self.fl)

    def _predict_xcom(self, T: float, hx: float, hy: float, tx: float, ty: float, w: float) -> tuple[float, float]:
        """XCoM [m, odom] after ``T`` s of single support, the CoP rolling from (hx, hy) to (tx, ty), with the
        handles' tether acting as in ``step`` (the rollator keeps its speed).

        The swing is planned with this look-ahead while the hands are on the handles: a walker that ignored
        the tether aimed its steps at where the body would have fallen, not where the arms held it, so
        after a trip it took 0.9 m lunges, then backward steps, for five or more steps; braced on the
        handles the recovery takes two or three. Forces the walker cannot foresee (sway, pushes) are not
        in it.
        """
        cx, cy, vx, vy, rx = self.cx, self.cy, self.vx, self.vy, self.rx
        n = max(int(round(T / DT)), 1)
        h = T / n
        ch, sh = math.cosh(w * h), math.sinh(w * h)
        for k in range(n):
            u = (k + 0.5) / n
            px, py = hx + u * (tx - hx), hy + u * (ty - hy)
            rx += self.rv * h
            fx, fy = _tether_pull(cx - (rx + self.com_rel + self.tether_offset), cy - self.ry, vx - self.rv, vy)
            cx, vx = _lipm_advance(cx, vx, px - fx / (w * w), w, ch, sh)
            cy, vy = _lipm_advance(cy, vy, py - fy / (w * w), w, ch, sh)
        return cx + vx / w, cy + vy / w

    def _plan_swing(self, t: float, v_user: float, freezing: bool, releasing: bool, ax: float, ay: float) -> None:
        """Lift-off of the swing foot: choose where and when it lands (Hof's XCoM foot-placement rule).

        The plan uses the LIPM and, with the hands on the handles, their tether (``_predict_xcom``): pushes
        and sway that come later are corrected by the ankle and by the next step (planning with the
        accelerations felt at lift-off made the steps needlessly irregular).
        """
        p, rng = self.p, self.rng
        w, b0, b1, b_y, _ = self.aims[self.grip]
        sx = sy = 0.0
        swing = 1 - self.stance
        stance_pl = self.placements[self.stance][-1]
        self.placements[swing][-1].t_off = t
        T_swing = max(self.t_hs + self.T_cur - t, 0.05)
        T_next = self.T_nom * (1.0 + p.cv_step_time * rng.standard_normal())
        T_next = min(max(T_next, 0.5 * self.T_nom), 1.5 * self.T_nom)
        if self.quick_next:
            T_next = min(T_next, 0.6 * self.T_nom)  # a recovery step after a clipped one comes sooner
        if freezing:
            T_next = 0.45 * self.T_nom
        D = (0.5 if freezing else p.double_support) * T_next
        hx, hy = self._cop(stance_pl, _COP_HEEL)
        tx, ty = self._cop(stance_pl, _COP_TOE)
        hx, hy, tx, ty = hx - sx, hy - sy, tx - sx, ty - sy
        if self.hands_on:  # the arms on the handles brace the body: plan with their pull
            xi_x, xi_y = self._predict_xcom(T_swing, hx, hy, tx, ty, w)
        else:
            xi_x = _xcom_after(self.cx + self.vx / w, hx, tx, T_swing, w)
            xi_y = _xcom_after(self.cy + self.vy / w, hy, ty, T_swing, w)
        s = _SIDE_SIGN[swing]
        h_new = self.heading[swing]
        heel = _COP_HEEL * self.fl * math.cos(h_new) + self.lean - sx
        heel_y = _COP_HEEL * self.fl * math.sin(h_new) - sy
        L_want = v_user * self.T_nom
        # aim of steady gait at the intended step length; the lean shifts every CoP (see _cop), and with
        # it the whole orbit, so the aim moves with it
        b_x = b0 + b1 * L_want + self.lean
        rule_L = _place_foot(xi_x, tx, b_x, heel, D, w) - stance_pl.x
        # keep to the lane: steer by where the feet are (the CoM sways from side to side within each step)
        lane = 0.5 * (stance_pl.y + self.placements[swing][-1].y)
        b_lat = s * b_y - min(max(LANE_GAIN * lane, -LANE_MAX_SHIFT), LANE_MAX_SHIFT)
        rule_W = s * (_place_foot(xi_y, ty, b_lat, heel_y, D, w) - stance_pl.y)
        L = L_want + p.placement_gain * (rule_L - L_want) + self.L_nom * p.cv_step_length * rng.standard_normal()
        W = self.W_nom + p.placement_gain * (rule_W - self.W_nom) + p.sd_step_width * rng.standard_normal()
        clearance, stall0, stall = p.foot_clearance, math.inf, 0.0
        if freezing:  # steps in place, quick and shallow: the feet no longer follow the CoM
            L, W, clearance = 0.03 * rng.standard_normal(), self.W_nom, 0.02
        elif releasing:
            L *= 0.6  # hesitant steps without the handles
        if self.pending_trip is not None and not freezing:
            # the swing foot catches: it stalls, lands short and late; the body pitches forward
            stall = self.pending_trip.duration
            stall0 = t + 0.35 * T_swing
            self.trip_push_until = stall0 + stall + 0.1
            prev_x = self.placements[swing][-1].x - stance_pl.x
            L = prev_x + rng.uniform(0.3, 0.6) * (L - prev_x)
            clearance *= 0.6
            self.pending_trip = None
        clipped = not (self.L_min <= L <= self.L_max and self.W_min <= W <= self.W_max)
        L = min(max(L, self.L_min), self.L_max)
        W = min(max(W, self.W_min), self.W_max)
        land = self.t_hs + self.T_cur + stall
        new = Placement(stance_pl.x + L, stance_pl.y + s * W, self.heading[swing], land,
                        clearance=clearance, stall_start=stall0, stall=stall)
        self.placements[swing].append(new)
        # the XCoM at heel strike that suits where the foot actually lands: the ankle works towards it
        self.target = (_xcom_for_foot(new.x, tx, b_x, heel, D, w),
                       _xcom_for_foot(new.y, ty, b_lat, heel_y, D, w))
        self.quick_next = clipped
        self.next_T, self.next_D = T_next, D
        self.planned = True

    # -- one time step --------------------------------------------------------------------------------
    def step(self, t: float, active: _Event | None, ou: list) -> tuple:
        p = self.p
        if active is None or active.kind != EVENT_FREEZE:
            self.freeze_broken = False
        elif self.freeze_broken:
            active = None
        freezing = active is not None and active.kind == EVENT_FREEZE
        releasing = active is not None and active.kind == EVENT_RELEASE
        flags = active.kind if active is not None else 0
        if self.pending_trip is not None or t < self.trip_push_until:
            flags |= EVENT_STUMBLE

        # intended speed and the rollator
        dev_x = (self.rx + self.com_rel) - self.cx  # > 0: the rollator is further ahead than usual
        if freezing:
            v_push, v_user = p.speed * math.exp(-(t - active.t0) / 0.8), 0.0
        elif releasing:
            v_push, v_user = 0.0, 0.5 * p.speed
        else:
            v_push, v_user = p.speed, p.speed + min(max(0.8 * dev_x, -0.3), 0.4)
        if not self.hands_on and t >= self.regrasp_from and (abs(dev_x) < 0.15 or t > self.regrasp_from + 4.0):
            self.hands_on, self.regrasp_from = True, math.inf
        if self.hands_on:
            # the user pushes the rollator at the intended speed, keeping the usual distance (not while frozen)
            keep = 0.0 if freezing else min(max(-dev_x, -0.3), 0.5)
            self.rv += (v_push + keep - self.rv) * DT / 0.3
        else:
            self.rv -= self.rv * DT / 2.0  # coasting to a stop
        self.rv = max(self.rv, 0.0)
        self.rx += self.rv * DT
        self.ry += (self.cy - self.ry) * DT / 3.0  # the user steers the rollator along
        self.lean = p.lean if self.hands_on else 0.0
        self.grip = "held" if self.hands_on else "free"
        w = self.aims[self.grip][0]

        # accelerations other than gravity about the CoP: trunk sway, events, bracing on the handles
        ax, ay = ou[0] * p.ap_force, ou[1] * p.sway_force
        tx_ = ty_ = 0.0  # the tether's pull (the swing plan looks ahead with it: _predict_xcom)
        if self.hands_on:
            # far from its usual place the body is held by the arms on the rollator: a stiff, damped tether
            # beyond TETHER_SLACK
            self.tether_offset -= self.tether_offset * DT / 2.0
            tx_, ty_ = _tether_pull(self.cx - (self.rx + self.com_rel + self.tether_offset), self.cy - self.ry,
                                    self.vx - self.rv, self.vy)
        if t < self.trip_push_until:
            ax += p.stumble_push
        if active is not None and active.kind == EVENT_LURCH:
            ay += active.sign * p.lurch_push
        if releasing and t - active.t0 < 0.4:
            ax -= p.release_push

        # step schedule: lift-off (plan the landing), heel strike
        if not self.planned and t >= self.t_hs + self.ds_cur:
            self._plan_swing(t, v_user, freezing, releasing, ax, ay)
        swing = 1 - self.stance
        if self.planned and t >= self.placements[swing][-1].t_on:
            self.t_hs = self.placements[swing][-1].t_on
            self.stance = swing
            self.T_cur, self.ds_cur = self.next_T, self.next_D
            self.strikes.append(Strike(self.stance, self.t_hs, self.ds_cur))
            self.planned = False

        # centre of pressure (with the lean carried by the handles, see _cop)
        lead = self.placements[self.stance][-1]
        if not self.planned:  # double support: from the trailing forefoot to the leading heel
            trail = self.placements[1 - self.stance][-1]
            u = min(max((t + 0.5 * DT - self.t_hs) / max(self.ds_cur, 1e-6), 0.0), 1.0)
            ax0, ay0 = self._cop(trail, _COP_TOE)
            bx0, by0 = self._cop(lead, _COP_HEEL)
            px, py = ax0 + u * (bx0 - ax0), ay0 + u * (by0 - ay0)
        else:  # single support: heel-to-toe roll, shifted by the ankle towards the XCoM target
            t_on = self.placements[swing][-1].t_on
            rem = max(t_on - t, 1e-3)
            dur = max(t_on - (self.t_hs + self.ds_cur), 1e-3)
            u = min(max(1.0 - (rem - 0.5 * DT) / dur, 0.0), 1.0)
            frac = _COP_HEEL + (_COP_TOE - _COP_HEEL) * u
            px, py = self._cop(lead, frac)
            tx, ty = self._cop(lead, _COP_TOE)
            E = math.exp(w * rem) - 1.0
            sx, sy = ax / (w * w), ay / (w * w)  # the ankle reacts to what the body feels now
            dxw = (_xcom_after(self.cx + self.vx / w, px - sx, tx - sx, rem, w) - self.target[0]) / E
            dyw = (_xcom_after(self.cy + self.vy / w, py - sy, ty - sy, rem, w) - self.target[1]) / E
            c, s = math.cos(lead.heading), math.sin(lead.heading)
            along, across = c * dxw + s * dyw, -s * dxw + c * dyw
            reach = p.ankle_control * (0.4 if releasing else 1.0)  # unsure without the handles
            along = min(max(along, (-0.45 * reach - frac) * self.fl), (0.45 * reach - frac) * self.fl)
            across = min(max(across, -0.4 * reach * self.fw), 0.4 * reach * self.fw)
            px += c * along - s * across
            py += s * along + c * across

        # far off balance without the handles, the user grabs them again if they are within reach
        if not self.hands_on and math.hypot(self.cx - px, self.cy - py) > GRAB_DISTANCE:
            self.hands_on, self.regrasp_from = True, math.inf
            self.tether_offset = self.cx - (self.rx + self.com_rel)  # held where caught, not yanked
        # a freeze cannot outlast the body running ahead of the feet: the user has to step
        if freezing and self.cx - lead.x > FREEZE_BREAK:
            self.freeze_broken = True

        rec = (self.cx, self.cy, self.vx, self.vy, self.rx, self.ry, self.rv, self.hands_on, self.lean, flags)
        # exact LIPM update with the CoP and accelerations held over DT
        ch, sh = math.cosh(w * DT), math.sinh(w * DT)
        self.cx, self.vx = _lipm_advance(self.cx, self.vx, px - (ax + tx_) / (w * w), w, ch, sh)
        self.cy, self.vy = _lipm_advance(self.cy, self.vy, py - (ay + ty_) / (w * w), w, ch, sh)
        return rec


def simulate_walk(subject: Subject, duration: float, rng: np.random.Generator, warmup: float = 4.0,
                  tail: float = 2.0, laser_x: float = -0.25) -> WalkTrajectory:
    """Simulate ``duration`` s of walking after ``warmup`` s that settle the gait (cut off: t starts at 0).

    ``laser_x`` [m] is the LRF's x in base_link: the user keeps the profile's ``distance`` from it.
    The trajectory covers [0, duration + tail] so that sensors can look slightly ahead at the end.
    The same subject, duration and generator state give the same walk.
    """
    t0 = -warmup
    n = int(round((duration + tail - t0) / DT)) + 1
    events = schedule_events(subject.profile, 1.0, max(1.0, duration - 2.0), rng)
    wk = _Walker(subject, rng, t0, laser_x)
    noise = rng.standard_normal((n, 2)).tolist()  # Python floats: the loop's scalar arithmetic stays in float
    ou_gain = math.sqrt(2.0 * DT / 0.5)  # unit-variance Ornstein-Uhlenbeck process, 0.5 s correlation
    ou = [0.0, 0.0]
    rows = []
    ev_i = 0
    active: _Event | None = None
    for k in range(n):
        t = t0 + k * DT
        if active is not None and t >= active.t0 + active.duration:
            if active.kind == EVENT_RELEASE:
                wk.regrasp_from = t
            active = None
        while ev_i < len(events) and t >= events[ev_i].t0:
            e = events[ev_i]
            ev_i += 1
            if e.kind == EVENT_STUMBLE:
                wk.pending_trip = e
            else:
                active = e
                if e.kind == EVENT_RELEASE:
                    wk.hands_on = False
        ou[0] += -ou[0] * DT / 0.5 + ou_gain * noise[k][0]
        ou[1] += -ou[1] * DT / 0.5 + ou_gain * noise[k][1]
        rows.append(wk.step(t, active, ou))
    arr = np.array(rows, dtype=float)
    t = np.round(t0 + DT * np.arange(n), 9)
    keep = t >= 0.0
    arr, t = arr[keep], t[keep]
    return WalkTrajectory(subject, t, arr[:, 0:2], arr[:, 2:4], arr[:, 4:6], arr[:, 6],
                          arr[:, 7].astype(bool), arr[:, 8], arr[:, 9].astype(np.uint8),
                          wk.placements, wk.strikes)
