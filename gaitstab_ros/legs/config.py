"""Parameters of the leg tracker: one :class:`ParamSpec` list shared by the node and the offline tools.

``PARAMS`` is what ``config/leg_tracker.yaml`` may set (node name ``leg_tracker``) and what ``gaitstab doctor``
validates; :class:`LegTrackerConfig` is the frozen, typed view the core works with, generated from the specs, and
``CHECKS`` the rules between parameters it runs. Frames: the laser's pose is
given in ``base_link`` (x forward, y left, z up; the user walks behind the rollator at negative x); the region of
interest is a rectangle in ``base_link``. Units are SI.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gaitstab_ros.params import Check, Config, ParamSpec, config_class, cross_check, validate_all

NODE_NAME = "leg_tracker"

# Row-major 4x4 Markov matrix over GaitPhase (0 LDS, 1 LS/RSw, 2 RDS, 3 RS/LSw) for one step of
# ``transition_dt``; the cycle is 0 -> 1 -> 2 -> 3 -> 0. Prior dwell times (1 / (1 - stay) steps of 40 ms): double
# support 0.2 s, single support 0.4 s, as in the simulator's walker from real gait (double support 7 scans of
# 28 ms, single support 14.5, about a third of the cycle in double support); of the leaving mass 95 % goes on
# to the next phase from a double support (5 % back), 93 % from a single support (7 % skip the double support).
# Re-fit for the walker from real gait (tuned on simulated seeds 101-103 only, docs/results.md): with the old
# prior (double support 0.1 s, single support 0.27 s) the pre-swing model gave 84.9 % phase accuracy, with
# this one 85.4 %.
_DEFAULT_TRANSITIONS = [
    0.80, 0.19, 0.00, 0.01,
    0.00, 0.90, 0.093, 0.007,
    0.01, 0.00, 0.80, 0.19,
    0.093, 0.007, 0.00, 0.90,
]

PARAMS: list[ParamSpec] = [
    # --- general ---------------------------------------------------------------------------------------
    ParamSpec("seed", 0, "seed of the tracker's random number generator (runs are reproducible)", minimum=0),
    ParamSpec("frame_id", "base_link", "frame of the published gait_state (the robot frame)"),
    ParamSpec("laser_x", -0.25, "laser position in base_link, x", minimum=-5.0, maximum=5.0, unit="m"),
    ParamSpec("laser_y", 0.0, "laser position in base_link, y", minimum=-5.0, maximum=5.0, unit="m"),
    ParamSpec("laser_yaw", math.pi, "laser yaw in base_link (pi: facing backwards, at the user)",
              minimum=-2 * math.pi, maximum=2 * math.pi, unit="rad"),
    # --- detection ---------------------------------------------------------------------------------------
    ParamSpec("roi_x_min", -1.4, "region of interest in base_link: minimum x (behind the rollator)",
              minimum=-50.0, maximum=50.0, unit="m"),
    ParamSpec("roi_x_max", -0.1, "region of interest in base_link: maximum x (legs step under the rollator's frame)", minimum=-50.0, maximum=50.0, unit="m"),
    ParamSpec("roi_y_min", -0.5, "region of interest in base_link: minimum y", minimum=-50.0, maximum=50.0, unit="m"),
    ParamSpec("roi_y_max", 0.5, "region of interest in base_link: maximum y", minimum=-50.0, maximum=50.0, unit="m"),
    ParamSpec("ignore_circles", [-0.27, 0.28, 0.04, -0.27, -0.28, 0.04], "parts of the rollator in the scan plane "
              "(frame tubes) whose returns are dropped: x, y, radius triples in base_link [m]; empty for none",
              minimum=-50.0, maximum=50.0),
    ParamSpec("jump_distance", 0.05, "distance between consecutive valid returns that starts a new segment",
              minimum=0.005, maximum=1.0, unit="m"),
    ParamSpec("wall_tolerance", 0.0, "returns this close to the best line through a mostly straight segment wider "
              "than leg_width_max are a wall and dropped (a leg touching the wall stays); 0 (default) switches it off: "
              "it finds such legs but did not improve tracking on the simulated tuning seeds",
              minimum=0.0, maximum=0.5, unit="m"),
    ParamSpec("min_points", 3, "fewest returns in a segment for it to be a leg candidate", minimum=1, maximum=1000),
    ParamSpec("leg_width_min", 0.045, "narrowest segment (first to last return) taken for a leg (the rollator's "
              "frame tubes are narrower)",
              minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("leg_width_max", 0.20, "widest segment taken for one leg; wider ones up to blob_width_max are "
              "split in two (both legs seen as one blob)", minimum=0.01, maximum=2.0, unit="m"),
    ParamSpec("blob_width_max", 0.42, "widest segment taken for two legs seen as one blob",
              minimum=0.01, maximum=3.0, unit="m"),
    ParamSpec("leg_radius", 0.075, "effective leg radius at laser height: a leg's centre is placed pi/4 of it "
              "behind the centroid of its returns (an ideal circle seen whole from the front; shanks of 5.6-7.1 cm "
              "radius, elongated by their tilt and seen without their grazing edges, need 0.075 on the simulated "
              "tuning seeds)", minimum=0.0, maximum=0.3, unit="m"),
    ParamSpec("centre_depth_per_width", 0.51, "a leg's centre is placed this share of the median width of the last "
              "width_window single-leg segments behind the centroid of its returns (it scales with the person's "
              "legs: 0.50-0.52 for every subject of the simulated tuning seeds); 0 uses pi/4 leg_radius",
              minimum=0.0, maximum=2.0),
    ParamSpec("width_window", 200, "single-leg segments whose median width sets the centre's depth", minimum=1,
              maximum=100000),
    ParamSpec("max_fit_residual", 0.03, "largest RMS distance of a segment's points from its fitted circle for it "
              "to be a leg candidate", minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("max_leg_radius", 0.12, "largest radius of the circle fitted to a leg's returns (bigger round things "
              "such as pillars are not legs)", minimum=0.01, maximum=1.0, unit="m"),
    # --- tracking: particles and motion models -----------------------------------------------------------
    ParamSpec("particles_per_mode", 128, "particles per leg and per gait-phase mode (4 modes, 2 legs)",
              minimum=8, maximum=10000),
    ParamSpec("init_position_std", 0.03, "position spread of particles at (re)initialisation",
              minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("init_velocity_std", 0.3, "velocity spread of particles at (re)initialisation",
              minimum=0.0, maximum=5.0, unit="m/s"),
    ParamSpec("stance_velocity_std", 0.25, "stance leg: spread of its velocity about the ground velocity",
              minimum=0.0, maximum=5.0, unit="m/s"),
    ParamSpec("swing_velocity_spread", 0.25, "swing leg: spread of its velocity as a fraction of its mean swing "
              "speed (a minimum-jerk swing has 0.65; the shank at laser height on real gait about 0.2-0.3)",
              minimum=0.0, maximum=5.0),
    ParamSpec("stance_damping", 500.0, "stance leg: rate at which its velocity relaxes to the ground velocity",
              minimum=0.1, maximum=500.0, unit="1/s"),
    ParamSpec("swing_damping", 500.0, "swing leg: rate at which its velocity relaxes to its mean swing velocity",
              minimum=0.1, maximum=500.0, unit="1/s"),
    ParamSpec("preswing_speed_share", 0.45, "pre-swing (the trailing leg of a double support: foot down, knee "
              "flexing): its mean forward speed over the ground as a share of the mean swing speed; its velocity "
              "spread lies between the stance and swing spreads in the same share; 0: it moves like a stance leg",
              minimum=0.0, maximum=1.0),
    ParamSpec("loading_speed_share", 0.35, "loading (the leading leg of a double support: heel just down, the "
              "shank still rolling forward over it): its mean forward speed over the ground as a share of the mean "
              "swing speed, spread and damping as a stance leg's; 0: it moves like a stance leg",
              minimum=0.0, maximum=1.0),
    ParamSpec("swing_speed_init", 0.8, "first guess of a swing leg's mean speed relative to the stance leg, "
              "before it is learnt from the walk", minimum=0.0, maximum=5.0, unit="m/s"),
    ParamSpec("swing_speed_min", 0.3, "smallest swing speed relative to the stance leg the model assumes",
              minimum=0.0, maximum=5.0, unit="m/s"),
    ParamSpec("lateral_velocity_std", 0.10, "spread of a leg's lateral velocity about the ground's",
              minimum=0.0, maximum=5.0, unit="m/s"),
    ParamSpec("lateral_damping", 5.0, "rate at which a leg's lateral velocity relaxes to the ground's",
              minimum=0.1, maximum=500.0, unit="1/s"),
    ParamSpec("speed_tau", 2.0, "time constant of the online estimates of the stance legs' velocity (the ground "
              "in base_link) and of the swing speed", minimum=0.01, maximum=100.0, unit="s"),
    # --- tracking: measurement and data association --------------------------------------------------------
    ParamSpec("measurement_std", 0.008, "std of a single-leg detection's position", minimum=1e-4, maximum=1.0,
              unit="m"),
    ParamSpec("merged_measurement_std", 0.035, "std of a detection split from a two-leg blob",
              minimum=1e-4, maximum=1.0, unit="m"),
    ParamSpec("detection_probability", 0.99, "probability that a visible leg gives a detection",
              minimum=0.01, maximum=0.999),
    ParamSpec("clutter_density", 2.0, "spatial density of false detections in the region of interest",
              minimum=1e-6, maximum=1e4, unit="1/m^2"),
    ParamSpec("gate_probability", 0.999999, "probability mass of the validation gate (chi-square, 2 dof)",
              minimum=0.5, maximum=0.999999),
    ParamSpec("lateral_order_margin", 0.05, "the left leg never takes a detection more than this to the right of "
              "the right leg's (legs pass front to back, not sideways); large values switch the rule off",
              minimum=0.0, maximum=10.0, unit="m"),
    ParamSpec("transition_matrix", list(_DEFAULT_TRANSITIONS), "row-major 4x4 Markov matrix over the gait phases "
              "(LDS, LS/RSw, RDS, RS/LSw) for one step of transition_dt; rows sum to 1",
              minimum=0.0, maximum=1.0, length=16),
    ParamSpec("transition_dt", 0.04, "scan period for which transition_matrix is written; other periods rescale "
              "the probability of staying in a phase", minimum=1e-3, maximum=1.0, unit="s"),
    ParamSpec("terminal_swing", False, "model the end of each swing as a state of its own: the swinging leg has "
              "stopped (it moves like a stance leg) but the foot is not down yet, so a double support is named "
              "only once the stop has lasted (see terminal_swing_stay); off: on real gait the shank at laser height "
              "still moves forward at heel strike (it helped on the old minimum-jerk walker only)"),
    ParamSpec("terminal_swing_stay", 0.4, "probability of staying in terminal swing for one step of transition_dt "
              "(0: it lasts exactly one scan)", minimum=0.0, maximum=0.95),
    ParamSpec("leading_foot_scale", 0.05, "a double support is named after the leading foot: the left leg this far "
              "ahead of the right makes LDS 73% likely against RDS (logistic); 0 leaves it to the phase order",
              minimum=0.0, maximum=10.0, unit="m"),
    ParamSpec("double_support_min_separation", 0.05, "likelihood term of the legs' fore-aft separation: with the "
              "legs closer than this along x (base_link) a double support is down-weighted (logistic of width "
              "double_support_separation_width; half weight at this separation); 0: off",
              minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("double_support_separation_width", 0.02, "width of the logistic of double_support_min_separation",
              minimum=0.001, maximum=1.0, unit="m"),
    ParamSpec("initial_mode_probabilities", [0.25, 0.25, 0.25, 0.25], "gait-phase probabilities at (re)start",
              minimum=0.0, maximum=1.0, length=4),
    # --- track management ---------------------------------------------------------------------------------
    ParamSpec("visible_threshold", 0.5, "a leg is visible in a scan when the probability that it was detected "
              "exceeds this", minimum=0.0, maximum=1.0),
    ParamSpec("reacquire_after", 0.0, "a leg undetected this long takes an unclaimed detection next to the other "
              "leg (on its own side) and restarts there", minimum=0.0, maximum=60.0, unit="s"),
    ParamSpec("max_coast_time", 0.8, "both legs not detected for longer than this: the track is lost (LOST, "
              "restart)", minimum=0.0, maximum=60.0, unit="s"),
    ParamSpec("max_one_leg_time", 2.0, "one leg not detected for longer than this while the other is: the track "
              "is lost; until then it holds on the visible leg (PARTIAL, the hidden leg predicted by the phase "
              "model and kept within max_leg_separation of the visible one)", minimum=0.0, maximum=60.0,
              unit="s"),
    ParamSpec("one_leg_start", True, "start a track from a single leg candidate in the start region when no leg "
              "pair is seen (PARTIAL until the other leg appears; the hidden leg placed beside it)"),
    ParamSpec("max_position_std", 0.25, "a coasting leg (the other not detected either) whose position std "
              "exceeds this is lost", minimum=0.01, maximum=10.0, unit="m"),
    # --- user lock: the person at the handles, not passers-by ---------------------------------------------
    ParamSpec("static_after", 0.0, "no track starts on a leg candidate where candidates have stood this long "
              "(furniture seen by a laser that does not move; 0: off, as on a rollator, whose laser moves with "
              "the user)", minimum=0.0, maximum=3600.0, unit="s"),
    ParamSpec("user_x", -0.75, "where the user's legs are expected, x in base_link (behind the rollator, between "
              "the handles); tracks start on the leg pair nearest this point", minimum=-20.0, maximum=20.0,
              unit="m"),
    ParamSpec("user_y", 0.0, "where the user's legs are expected, y in base_link", minimum=-20.0, maximum=20.0,
              unit="m"),
    ParamSpec("user_start_radius", 0.5, "tracks start only on legs within this distance of (user_x, user_y)",
              minimum=0.01, maximum=50.0, unit="m"),
    ParamSpec("max_lateral_separation", 0.4, "the user's two legs are never farther apart than this across "
              "(y in base_link): a leg pair wider than this is not the user (a companion's leg beside the user's), "
              "so no track starts on it, and a track that becomes so wide with both legs seen restarts; set it to "
              "max_leg_separation where people walk in any direction (a room)", minimum=0.02, maximum=5.0,
              unit="m"),
    ParamSpec("user_max_offset", 0.75, "a track whose legs' midpoint moves farther than this from (user_x, "
              "user_y) followed someone else: it is dropped (restart)", minimum=0.01, maximum=50.0, unit="m"),
    ParamSpec("min_leg_separation", 0.04, "closer than this the two tracks have merged onto one leg (restart)",
              minimum=0.0, maximum=1.0, unit="m"),
    ParamSpec("max_leg_separation", 0.8, "two detections farther apart than this are not one person's legs",
              minimum=0.05, maximum=5.0, unit="m"),
    ParamSpec("max_time_gap", 1.0, "a gap between scans longer than this restarts the tracks", minimum=0.01,
              maximum=3600.0, unit="s"),
    # --- diagnostics (node) ----------------------------------------------------------------------------------
    ParamSpec("laser_frame", "laser", "frame_id the scans must carry (the laser whose pose laser_x, laser_y, "
              "laser_yaw give); another one is counted and reported as a WARN on /diagnostics; empty: not checked"),
    ParamSpec("roi_warn_after", 3.0, "leg candidates seen outside the region of interest and none inside for this "
              "long: a WARN on /diagnostics (the ROI or the laser pose is probably wrong)", minimum=0.1,
              maximum=3600.0, unit="s"),
    ParamSpec("diagnostics_period", 1.0, "period of the /diagnostics status (scans, invalid scans, frames, ROI, "
              "tracks)", minimum=0.05, maximum=60.0, unit="s"),
    ParamSpec("max_input_delay", 0.1, "a scan whose stamp is older than this on the node clock when it reaches the "
              "node is counted late on /diagnostics (dropped scans are counted from gaps in the stamps); more than "
              "1 late or dropped per second: a WARN", minimum=0.001, maximum=60.0, unit="s"),
]

from gaitstab_ros.extrinsics import LEG_TRACKER_PARAMS  # noqa: E402  (the node's /tf_static switch)

PARAMS += LEG_TRACKER_PARAMS
_BY_NAME = {p.name: p for p in PARAMS}


# -- rules between parameters (each range alone is its spec's) ------------------------------------------------
@cross_check("roi_x_min", "roi_x_max", "roi_y_min", "roi_y_max")
def _roi_not_empty(v) -> str | None:
    if not (v.roi_x_min < v.roi_x_max and v.roi_y_min < v.roi_y_max):
        return "region of interest is empty: need roi_x_min < roi_x_max and roi_y_min < roi_y_max"
    return None


@cross_check("leg_width_max", "blob_width_max")
def _leg_below_blob(v) -> str | None:
    return None if v.leg_width_max <= v.blob_width_max else "leg_width_max must not exceed blob_width_max"


@cross_check("leg_width_min", "leg_width_max")
def _leg_widths(v) -> str | None:
    return None if v.leg_width_min <= v.leg_width_max else "leg_width_min must not exceed leg_width_max"


@cross_check("min_leg_separation", "max_leg_separation")
def _leg_separations(v) -> str | None:
    return (None if v.min_leg_separation < v.max_leg_separation
            else "min_leg_separation must be below max_leg_separation")


@cross_check("min_leg_separation", "max_lateral_separation")
def _lateral_separation(v) -> str | None:
    return (None if v.min_leg_separation < v.max_lateral_separation
            else "min_leg_separation must be below max_lateral_separation (no leg pair could start a track)")


@cross_check("roi_x_min", "roi_x_max", "roi_y_min", "roi_y_max", "user_x", "user_y", "user_start_radius")
def _start_region_in_roi(v) -> str | None:
    # the start region (a disc round user_x, user_y) must reach into the region of interest, or no track starts
    gap_x = max(v.roi_x_min - v.user_x, 0.0, v.user_x - v.roi_x_max)
    gap_y = max(v.roi_y_min - v.user_y, 0.0, v.user_y - v.roi_y_max)
    if not math.hypot(gap_x, gap_y) < v.user_start_radius:
        return (f"the start region (user_start_radius {v.user_start_radius} m round user_x, user_y = {v.user_x}, "
                f"{v.user_y}) lies outside the region of interest (roi_x_min..roi_x_max, roi_y_min..roi_y_max): no "
                "track could start")
    return None


@cross_check("transition_matrix")
def _transition_rows(v) -> str | None:
    rows = np.asarray(v.transition_matrix, float).reshape(4, 4).sum(axis=1)
    if not np.allclose(rows, 1.0, atol=1e-6):
        return f"transition_matrix rows must sum to 1, got {np.round(rows, 6).tolist()}"
    return None


@cross_check("ignore_circles")
def _circle_triples(v) -> str | None:
    if len(v.ignore_circles) % 3:
        return "ignore_circles must hold x, y, radius triples (a multiple of 3 numbers)"
    return None


@cross_check("user_start_radius", "user_max_offset")
def _start_inside_offset(v) -> str | None:
    if not v.user_start_radius <= v.user_max_offset:
        return ("user_start_radius must not exceed user_max_offset (a track started at the edge of the start region "
                "would be dropped at once)")
    return None


@cross_check("initial_mode_probabilities")
def _initial_modes(v) -> str | None:
    ok = math.isclose(sum(v.initial_mode_probabilities), 1.0, abs_tol=1e-6)
    return None if ok else "initial_mode_probabilities must sum to 1"


CHECKS: list[Check] = [_roi_not_empty, _leg_below_blob, _leg_widths, _leg_separations, _lateral_separation,
                       _start_region_in_roi, _transition_rows, _circle_triples, _start_inside_offset, _initial_modes]


@config_class(PARAMS, checks=CHECKS, node=NODE_NAME)
class LegTrackerConfig(Config):
    """Validated tracker parameters: one field per spec of ``PARAMS`` (see there for meaning and units; arrays
    are tuples), generated from the specs and checked by ``CHECKS`` whenever one is made (``from_values``,
    ``from_file``, ``default``, ``replace``, keyword arguments)."""

    # -- derived -----------------------------------------------------------------------------------------
    @property
    def transitions(self) -> np.ndarray:
        """The 4x4 transition matrix (row i: from phase i)."""
        return np.asarray(self.transition_matrix, float).reshape(4, 4)

    @property
    def ignore(self) -> np.ndarray:
        """The ignored circles as an (K, 3) array of x, y, radius [m] in base_link."""
        return np.asarray(self.ignore_circles, float).reshape(-1, 3)

    @property
    def roi_area(self) -> float:
        """Area of the region of interest [m^2]."""
        return (self.roi_x_max - self.roi_x_min) * (self.roi_y_max - self.roi_y_min)


def spec(name: str) -> ParamSpec:
    """The spec of one parameter (for tools that document or override one)."""
    return _BY_NAME[name]


def params_yaml(values: dict[str, Any] | None = None, header: str = "") -> str:
    """A ROS 2 params file (section ``/leg_tracker``) setting every parameter, each with its description.

    ``values`` default to the specs' defaults. Used to write ``config/leg_tracker.yaml`` so that the file
    and the specs cannot drift apart (a test checks that the file sets every parameter).
    """
    values = validate_all(PARAMS, values or {})
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    lines += [f"/{NODE_NAME}:", "  ros__parameters:"]
    for p in PARAMS:
        limits = []
        if p.minimum is not None or p.maximum is not None:
            lo = f"{p.minimum:g}" if p.minimum is not None else "-inf"
            hi = f"{p.maximum:g}" if p.maximum is not None else "inf"
            limits.append(f"{lo}..{hi}")
        unit = f" [{p.unit}]" if p.unit else ""
        lines.append(f"    # {p.description}{unit}" + (f" ({', '.join(limits)})" if limits else ""))
        v = values[p.name]
        if isinstance(v, list):
            text = "[" + ", ".join(repr(float(x)) if isinstance(x, float) else repr(x) for x in v) + "]"
        elif isinstance(v, str):
            text = v
        elif isinstance(v, bool):
            text = "true" if v else "false"
        else:
            text = repr(v)
        lines.append(f"    {p.name}: {text}")
    return "\n".join(lines) + "\n"
