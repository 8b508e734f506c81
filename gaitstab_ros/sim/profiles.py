"""Simulated subjects: body dimensions, gait parameters, pathological events and camera-detection noise.

A ``Subject`` is what the walker and the sensor models need to simulate one person. ``PROFILES`` holds the
named gait profiles, from a healthy older adult to clearly pathological walkers; ``make_subject`` combines a
profile with a body (height, mass) and the person's camera-detection noise.

Units: metres, seconds, kilograms, radians; rates of events in events per minute.
Segment proportions follow Winter's anthropometric table (Winter, *Biomechanics and Motor Control of Human
Movement*, 4th ed., 2009, Fig. 4.1) as fractions of body height H.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

# ----------------------------------------------------------------------------------------------------------
# Body
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Body:
    """Body dimensions [m, kg]; lengths derived from the height with Winter's proportions."""

    height: float = 1.65
    mass: float = 70.0

    @property
    def leg_length(self) -> float:  # hip joint (greater trochanter) height
        return 0.530 * self.height

    @property
    def thigh_length(self) -> float:  # hip to knee
        return 0.245 * self.height

    @property
    def shank_length(self) -> float:  # knee to ankle
        return 0.246 * self.height

    @property
    def ankle_height(self) -> float:  # ankle joint above the sole
        return 0.039 * self.height

    @property
    def foot_length(self) -> float:
        return 0.152 * self.height

    @property
    def foot_width(self) -> float:
        return 0.055 * self.height

    @property
    def hip_width(self) -> float:  # distance between the hip joint centres
        return 0.105 * self.height

    @property
    def com_height(self) -> float:  # standing CoM height (the inverted pendulum length)
        return 0.550 * self.height

    @property
    def shoulder_height(self) -> float:
        return 0.818 * self.height

    @property
    def shoulder_width(self) -> float:  # between the shoulder joint centres
        return 0.220 * self.height

    @property
    def upper_arm_length(self) -> float:
        return 0.186 * self.height

    @property
    def forearm_length(self) -> float:  # elbow to wrist
        return 0.146 * self.height

    @property
    def neck_height(self) -> float:  # base of the neck (keypoint "neck")
        return 0.850 * self.height

    @property
    def nose_height(self) -> float:
        return 0.925 * self.height

    @property
    def tibia_radius(self) -> float:  # half-thickness of the lower leg (with clothes) at scan height
        return 0.040 * self.height


# ----------------------------------------------------------------------------------------------------------
# Gait profile
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GaitProfile:
    """How a person walks with the rollator: the mean gait, its variability and pathological events.

    Mean gait: ``speed`` [m/s] and ``cadence`` [steps/min] give the step length; ``step_width`` [m];
    ``double_support`` is the share of the gait cycle with both feet down (two double-support periods).
    Variability: coefficients of variation of step length and step time, SD of step width [m], drawn per
    stride of the real gait cycle (``gait_walker``). ``toe_out`` [rad]: the feet's outward heading.
    ``distance`` [m]: the user's usual horizontal distance from the CoM to the LRF.
    Events [per minute]: stumbles (a swing foot catches), freezes (quick small steps in place, the trunk bending
    towards the handles), releases of the handles, lateral losses of balance (lurches); their durations [s].
    The walker's own sizes of the events (trunk pitch, adduction, falls) are in ``gait_walker.KinematicGait``.
    """

    name: str
    description: str
    speed: float = 0.70
    cadence: float = 100.0
    step_width: float = 0.11
    double_support: float = 0.30
    cv_step_length: float = 0.03
    cv_step_time: float = 0.025
    sd_step_width: float = 0.015
    toe_out: float = 0.12             # foot heading outwards [rad]
    distance: float = 0.55            # usual horizontal distance CoM -> LRF [m]
    stumble_rate: float = 0.0
    freeze_rate: float = 0.0
    freeze_duration: tuple[float, float] = (1.5, 3.5)
    release_rate: float = 0.0
    release_duration: tuple[float, float] = (2.0, 4.0)
    lurch_rate: float = 0.0

    @property
    def step_time(self) -> float:
        return 60.0 / self.cadence

    @property
    def step_length(self) -> float:
        return self.speed * self.step_time

    def as_dict(self) -> dict:
        return asdict(self)


def _p(**kw) -> GaitProfile:
    return GaitProfile(**kw)


PROFILES: dict[str, GaitProfile] = {
    p.name: p
    for p in [
        _p(name="healthy",
           description="healthy older adult walking comfortably with the rollator",
           speed=0.85, cadence=104.0, step_width=0.10, double_support=0.28,
           cv_step_length=0.025, cv_step_time=0.02, sd_step_width=0.012),
        _p(name="shuffling",
           description="short shuffling steps, long double support, low clearance (crouch blend), toe-drag trips",
           speed=0.40, cadence=100.0, step_width=0.13, double_support=0.36,
           cv_step_length=0.06, cv_step_time=0.04, stumble_rate=2.0),
        _p(name="high_variability",
           description="irregular steps: large step-to-step variability of length, timing and width",
           speed=0.60, cadence=96.0, step_width=0.12, double_support=0.32,
           cv_step_length=0.06, cv_step_time=0.05, sd_step_width=0.02,
           stumble_rate=2.0, lurch_rate=2.0),
        _p(name="lateral_sway",
           description="large side-to-side sway with lateral lurches, weak lateral control",
           speed=0.55, cadence=94.0, step_width=0.15, double_support=0.32,
           sd_step_width=0.015, lurch_rate=5.0),
        _p(name="forward_lean",
           description="stooped posture leaning on the handles, CoM ahead of the feet",
           speed=0.55, cadence=100.0, step_width=0.12, double_support=0.33,
           distance=0.45, cv_step_length=0.06,
           # a stooped walker's low feet catch (the forward falls of kyphotic gait); the stoop alone does not
           # take the CoM out of the base of support
           stumble_rate=4.0),
        _p(name="freezing",
           description="hesitation and freezing of gait: quick small steps in place, the body tipping towards the handles",
           speed=0.50, cadence=104.0, step_width=0.12, double_support=0.34,
           cv_step_length=0.06, freeze_rate=6.0, freeze_duration=(2.0, 4.0)),
        _p(name="stumbling",
           description="stumbles and near-falls: swing feet catch, with recovery steps",
           speed=0.65, cadence=100.0, step_width=0.11, double_support=0.31,
           cv_step_length=0.05, stumble_rate=6.0),
        _p(name="letting_go",
           description="lets go of the handles now and then and walks on hesitantly while the rollator coasts",
           speed=0.60, cadence=98.0, step_width=0.12, double_support=0.31, cv_step_length=0.05,
           release_rate=3.0),
    ]
}

HEALTHY = "healthy"


# ----------------------------------------------------------------------------------------------------------
# Camera-detection noise of one person
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DetectionNoise:
    """How well a pose detector sees this person from the rollator's camera.

    ``keypoint_sigma`` [m]: SD of a keypoint's error on the body (converted to pixels at its depth), the
    knob that sets how far a keypoint-based CoM estimate is from the truth; the paper's Table II has CoM
    RMSEs of 1.2 to 6.1 cm per subject. ``misdetection`` is the chance a visible keypoint is placed on a
    wrong body part (left/right swap or a large jump), ``miss`` the chance a visible keypoint is not
    reported, ``dropout`` the chance per frame that the detector finds no person, ``dropout_burst`` [s] the
    mean length of such a loss. ``depth_sigma`` [m] is the depth noise at 1 m (grows with range squared).
    """

    keypoint_sigma: float = 0.02
    misdetection: float = 0.02
    miss: float = 0.05
    dropout: float = 0.03
    dropout_burst: float = 0.3
    depth_sigma: float = 0.004

    def as_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------------------------------------
# Subject
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Subject:
    """One simulated person: identity, body, gait profile and camera-detection noise."""

    subject_id: str
    profile: GaitProfile
    body: Body = field(default_factory=Body)
    detection: DetectionNoise = field(default_factory=DetectionNoise)

    def as_dict(self) -> dict:
        """The manifest's subject entry. ``segments``: the body's segment lengths [m] (Winter's proportions of
        ``body.height``), so that a reviewer can check the ground truth (hip-ankle distance <= thigh + shank)."""
        b = self.body
        segments = {k: round(float(getattr(b, k)), 6) for k in ("leg_length", "thigh_length", "shank_length",
                                                                "ankle_height", "foot_length", "foot_width",
                                                                "hip_width", "shoulder_height")}
        return {"subject_id": self.subject_id, "profile": self.profile.name, "body": asdict(self.body),
                "segments": segments, "gait": self.profile.as_dict(), "detection": self.detection.as_dict()}


def get_profile(name: str) -> GaitProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise KeyError(f"unknown profile {name!r}; known: {', '.join(PROFILES)}") from None


def make_subject(subject_id: str, profile: str | GaitProfile, height: float = 1.65, mass: float = 70.0,
                 detection: DetectionNoise | None = None, **overrides) -> Subject:
    """A subject from a profile name (or object), a body and detection noise; ``overrides`` patch the profile."""
    prof = get_profile(profile) if isinstance(profile, str) else profile
    if overrides:
        prof = replace(prof, **overrides)
    return Subject(subject_id, prof, Body(height, mass), detection or DetectionNoise())


# The paper's five patients (Table I: sex, age, height, weight) with this project's choice of gait profile,
# and detection noise chosen so that a keypoint-based CoM estimate can be calibrated to each patient's
# Table II RMSE (2.65, 6.13, 1.2, 6.09, 2.5 cm): noisier detection for subjects 2 and 4.
DEFAULT_COHORT: tuple[tuple[str, str, float, float, DetectionNoise, float], ...] = (
    # id, profile, height, mass, detection, Table II CoM RMSE [m]
    ("S1", "high_variability", 1.535, 64.1, DetectionNoise(keypoint_sigma=0.022, misdetection=0.02, dropout=0.03), 0.0265),
    ("S2", "freezing", 1.640, 89.5, DetectionNoise(keypoint_sigma=0.050, misdetection=0.06, miss=0.10, dropout=0.08), 0.0613),
    ("S3", "lateral_sway", 1.405, 73.1, DetectionNoise(keypoint_sigma=0.010, misdetection=0.01, miss=0.03, dropout=0.02), 0.0120),
    ("S4", "forward_lean", 1.700, 75.0, DetectionNoise(keypoint_sigma=0.050, misdetection=0.06, miss=0.10, dropout=0.08), 0.0609),
    ("S5", "stumbling", 1.780, 61.4, DetectionNoise(keypoint_sigma=0.020, misdetection=0.02, dropout=0.03), 0.0250),
)


def default_cohort() -> list[Subject]:
    """The default benchmark's five subjects (paper Table I bodies, five different pathological profiles)."""
    return [make_subject(sid, prof, h, m, det) for sid, prof, h, m, det, _ in DEFAULT_COHORT]


def table2_rmse(subject_id: str) -> float | None:
    """The paper's Table II CoM RMSE [m] that a default-cohort subject's detection noise is meant to give."""
    return next((r for sid, *_, r in DEFAULT_COHORT if sid == subject_id), None)
