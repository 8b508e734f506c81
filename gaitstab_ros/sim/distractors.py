"""Other things with legs around the rollator: passers-by, a companion, people crossing, chairs and tables.

The ``busy`` scene option of the simulator (``SensorSetup.scene``). All of it is seen by the laser as the user's
legs are — circles at scan height — so it tests what keeps the leg tracker on the user:

- **passers-by** walk along the corridor against the rollator's direction, 0.6–1.0 m to its side;
- **crossers** cross the corridor behind the user, 0.5–1.0 m behind the user's legs (through the tracker's
  region of interest, and hidden behind the user's legs for a moment: the crossing case);
- a **companion** (in some sessions) walks beside the user for 10–20 s, 0.55–0.75 m to one side: a second
  person beside the user;
- **furniture**: chairs (four legs, 0.42 m square) and a table (four legs, 0.8 x 0.6 m) beside the rollator's
  path, their nearest legs 0.35–0.6 m from its centre line: leg-like objects that pass through the laser's
  view as the rollator moves.

People are modelled as simply as a distractor needs to be: the body moves at a constant velocity, the two legs
sit half a step width to either side and alternate stance (fixed on the floor) and swing (forward at about
twice the body speed), stride and cadence from the walking speed. Everything is in ``odom`` (m, s); ground
truth of who is who: person ``k`` is legs ``2k`` (its left) and ``2k + 1``, NaN while the person is not in the
scene; furniture legs are fixed in ``odom``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STANCE_SHARE = 0.6  # of a gait cycle with the foot on the floor
LEG_RADIUS = (0.045, 0.065)  # [m] shank (and trouser) radius at scan height
USER_LEGS_X = -0.75  # [m] where the user's legs are, x in base_link (the simulated walker's mean)


@dataclass(frozen=True)
class Person:
    """A person walking at constant velocity from ``start`` (odom, at ``t0``) until ``t1`` [s].

    ``follows_rollator``: ``start`` is an offset in base_link and the person moves with the rollator (a
    companion). ``kind``: passer, crosser or companion.
    """

    kind: str
    t0: float
    t1: float
    start: tuple[float, float]
    velocity: tuple[float, float]
    step_width: float
    leg_radius: float
    phase0: float
    follows_rollator: bool = False

    def legs(self, t: np.ndarray, rollator: np.ndarray, rollator_speed: np.ndarray) -> np.ndarray:
        """Leg centres (T, 2, 2) in odom [m] at times ``t`` (T,); NaN outside [t0, t1].

        ``rollator`` (T, 2): base_link origin in odom; ``rollator_speed`` (T,) [m/s] (a companion walks at it).
        """
        t = np.asarray(t, float)
        tau = t - self.t0
        if self.follows_rollator:
            body = rollator + np.asarray(self.start)
            speed = np.maximum(np.asarray(rollator_speed, float), 0.05)
            u = np.broadcast_to(np.array([1.0, 0.0]), body.shape)
            # distance walked since t0, for the gait phase
            walked = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
            walked = walked - np.interp(self.t0, t, walked)
        else:
            v = np.asarray(self.velocity, float)
            speed = np.full(len(t), float(np.hypot(*v)))
            body = np.asarray(self.start) + tau[:, None] * v
            u = np.broadcast_to(v / max(float(np.hypot(*v)), 1e-9), body.shape)
            walked = tau * speed
        n = np.stack([-u[:, 1], u[:, 0]], axis=1)  # the person's left
        stride = np.clip(0.6 + 0.5 * speed, 0.6, 1.5)  # [m] a stride lengthens with speed
        cycle = walked / stride + self.phase0
        out = np.empty((len(t), 2, 2))
        for k, side in enumerate((1.0, -1.0)):
            f = (cycle + 0.5 * k) % 1.0
            # along-track offset of the foot from the body: back through stance, forward in swing
            along = np.where(f < STANCE_SHARE, 0.5 - f / STANCE_SHARE, -0.5 + (f - STANCE_SHARE) / (1 - STANCE_SHARE))
            out[:, k] = body + (along * stride * 0.5)[:, None] * u + side * 0.5 * self.step_width * n
        out[(t < self.t0) | (t > self.t1)] = np.nan
        return out

    def as_dict(self) -> dict:
        return {"kind": self.kind, "t0": self.t0, "t1": self.t1, "start": list(self.start),
                "velocity": list(self.velocity), "step_width": self.step_width, "leg_radius": self.leg_radius,
                "follows_rollator": self.follows_rollator}


@dataclass(frozen=True)
class Distractors:
    """People (``Person``) and furniture legs (K, 3: x, y, radius in odom) of one session."""

    people: tuple[Person, ...] = ()
    furniture: tuple[tuple[float, float, float], ...] = ()

    @property
    def n_legs(self) -> int:
        return 2 * len(self.people)

    def people_legs(self, t: np.ndarray, rollator: np.ndarray, rollator_speed: np.ndarray) -> np.ndarray:
        """All people's leg centres (T, 2P, 2) in odom, NaN where a person is absent."""
        if not self.people:
            return np.zeros((len(t), 0, 2))
        return np.concatenate([p.legs(t, rollator, rollator_speed) for p in self.people], axis=1)

    def leg_radii(self) -> np.ndarray:
        return np.repeat([p.leg_radius for p in self.people], 2)

    def as_dict(self) -> dict:
        return {"people": [p.as_dict() for p in self.people], "furniture": [list(f) for f in self.furniture]}


def _furniture_piece(x: float, y_near: float, side: float, width: float, depth: float, radius: float
                     ) -> list[tuple[float, float, float]]:
    """Four legs of a chair or table whose nearest legs are ``y_near`` [m] from the corridor's centre line."""
    ys = (side * y_near, side * (y_near + depth))
    return [(x + dx, yy, radius) for dx in (0.0, width) for yy in ys]


def make_distractors(t_end: float, rollator: np.ndarray, t: np.ndarray, rng: np.random.Generator,
                     half_width: float = 1.25) -> Distractors:
    """A busy corridor for a session of ``t_end`` s whose rollator (odom, (T, 2)) moves along +x at times ``t``."""
    x0, x1 = float(rollator[0, 0]), float(rollator[-1, 0])
    mean_speed = max((x1 - x0) / max(t_end, 1e-9), 0.1)
    people: list[Person] = []
    # passers-by against the walking direction, starting ahead of the rollator
    tt = float(rng.uniform(1.0, 6.0))
    while tt < t_end:
        speed = float(rng.uniform(0.9, 1.4))
        side = float(rng.choice([-1.0, 1.0]))
        x_meet = float(np.interp(tt + 4.0, t, rollator[:, 0]))
        start = (x_meet + 4.0 * speed, side * float(rng.uniform(0.6, 1.0)))
        people.append(Person("passer", tt, tt + 10.0, start, (-speed, 0.0), float(rng.uniform(0.12, 0.22)),
                             float(rng.uniform(*LEG_RADIUS)), float(rng.random())))
        tt += float(rng.uniform(6.0, 14.0))
    # crossers behind the user: at t_cross they are on the rollator's centre line
    tt = float(rng.uniform(4.0, 12.0))
    while tt < t_end:
        speed = float(rng.uniform(0.8, 1.3))
        side = float(rng.choice([-1.0, 1.0]))
        x_cross = float(np.interp(tt, t, rollator[:, 0])) + USER_LEGS_X - float(rng.uniform(0.5, 1.0))
        span = half_width / speed
        people.append(Person("crosser", tt - span, tt + span, (x_cross, side * half_width), (0.0, -side * speed),
                             float(rng.uniform(0.12, 0.22)), float(rng.uniform(*LEG_RADIUS)), float(rng.random())))
        tt += float(rng.uniform(12.0, 25.0))
    # a companion beside the user for a while, in half the sessions
    if rng.random() < 0.5 and t_end > 15.0:
        t0 = float(rng.uniform(2.0, t_end - 12.0))
        side = float(rng.choice([-1.0, 1.0]))
        offset = (USER_LEGS_X + float(rng.uniform(-0.15, 0.15)), side * float(rng.uniform(0.55, 0.75)))
        people.append(Person("companion", t0, min(t0 + float(rng.uniform(10.0, 20.0)), t_end), offset, (0.0, 0.0),
                             float(rng.uniform(0.12, 0.2)), float(rng.uniform(*LEG_RADIUS)), float(rng.random()),
                             follows_rollator=True))
    # chairs every 4-9 m, a table somewhere
    furniture: list[tuple[float, float, float]] = []
    x = x0 + float(rng.uniform(2.0, 5.0)) * mean_speed
    while x < x1 + 2.0:
        side = float(rng.choice([-1.0, 1.0]))
        furniture += _furniture_piece(x, float(rng.uniform(0.35, 0.6)), side, 0.42, 0.42, float(rng.uniform(0.012, 0.02)))
        x += float(rng.uniform(4.0, 9.0))
    xt = float(rng.uniform(x0, x1)) if x1 > x0 else x0
    furniture += _furniture_piece(xt, float(rng.uniform(0.4, 0.6)), float(rng.choice([-1.0, 1.0])), 0.8, 0.6,
                                  float(rng.uniform(0.02, 0.035)))
    return Distractors(tuple(people), tuple(furniture))
