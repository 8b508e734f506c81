"""Leg detection: synthetic arcs, blobs, dropouts, bad scans, and real scans from the shared bags."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import Detections, LegDetector, fit_circles, segment
from gaitstab_ros.lab.legs.synthetic import raycast_circles
from gaitstab_ros.types import LaserScanData

REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "real"
POSITIVE = REAL / "leg_tracker_positive_1_extracted.bag"
STATIONARY = REAL / "leg_tracker_demo_stationary.bag"

# ideal circles of radius 0.055 m: the centre lies pi/4 of that behind the centroid of their returns (the
# shipped effective leg_radius is larger: it is calibrated on the simulator's tilted, elliptical shank sections)
CFG = LegTrackerConfig.default(leg_radius=0.055)


@pytest.fixture
def detector() -> LegDetector:
    return LegDetector(CFG)


LASER = np.array([CFG.laser_x, CFG.laser_y])


def _scan(centres, radius=0.055, **kw) -> LaserScanData:
    """A scan by the default config's laser; ``centres`` relative to the laser, in base_link axes."""
    kw.setdefault("laser_xy", tuple(LASER))
    kw.setdefault("laser_yaw", CFG.laser_yaw)
    return raycast_circles(np.asarray(centres, float).reshape(-1, 2) + LASER, radius, **kw)


@pytest.mark.parametrize("beams", [512, 720, 1080])
@pytest.mark.parametrize("centres", [[[-0.5, 0.1], [-0.5, -0.1]], [[-0.35, 0.12], [-0.8, -0.08]],
                                     [[-0.6, 0.3], [-0.45, -0.25]]])
def test_two_separate_legs_are_found_at_their_centres(detector, centres, beams):
    rng = np.random.default_rng(3)
    det = detector.detect(_scan(centres, n_beams=beams, noise_std=0.005, rng=rng))
    assert det.valid and len(det) == 2 and not det.merged.any()
    for c in np.asarray(centres) + LASER:
        assert np.min(np.hypot(*(det.positions - c).T)) < 0.015
    assert np.all(det.residuals < CFG.max_fit_residual)
    assert np.all((det.widths > 0.05) & (det.widths < 0.13))


def test_touching_legs_are_split_into_two_merged_candidates(detector):
    centres = np.array([[-0.5, 0.057], [-0.5, -0.057]])  # 4 mm apart: one segment
    det = detector.detect(_scan(centres, noise_std=0.002, rng=np.random.default_rng(0)))
    assert len(det) == 2 and det.merged.all()
    for c in centres + LASER:
        assert np.min(np.hypot(*(det.positions - c).T)) < 0.03


def test_dropouts_inside_a_leg_do_not_split_it(detector):
    scan = _scan([[-0.5, 0.0]], n_beams=1080)
    r = scan.ranges.copy()
    hit = np.flatnonzero(np.isfinite(r))
    r[hit[5::4]] = np.nan  # every 4th return of the leg missing
    r[hit[7]] = np.inf
    r[hit[9]] = 0.0
    det = detector.detect(replace(scan, ranges=r))
    assert len(det) == 1 and not det.merged[0]
    assert np.hypot(*(det.positions[0] - ([-0.5, 0.0] + LASER))) < 0.01


def test_region_of_interest_excludes_far_and_front_objects(detector):
    det = detector.detect(_scan([[-0.5, 0.1], [-2.0, 0.0], [0.5, 0.0], [-0.5, 1.5]]))
    assert len(det) == 1
    assert np.hypot(*(det.positions[0] - ([-0.5, 0.1] + LASER))) < 0.01


def test_a_wall_is_not_a_leg(detector):
    # a flat surface across the ROI (an object behind the user): far too wide, and straight
    scan = _scan(np.zeros((0, 2)), background=0.7)
    det = detector.detect(scan)
    assert len(det) == 0 and det.valid and det.n_points_roi > 0


def test_a_leg_touching_a_wall_is_still_found():
    """The user drifts against a wall beside the rollator: leg and wall are one segment; the wall goes."""
    detector = LegDetector(CFG.replace(wall_tolerance=0.02))
    leg = np.array([[-0.5, -0.2]]) + LASER
    scan = _scan([[-0.5, -0.2]], noise_std=0.003, rng=np.random.default_rng(2))
    # a wall along x at y = -0.255 in base_link (just touching the leg's far side), seen by every beam it crosses
    ang = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges)) + CFG.laser_yaw
    with np.errstate(divide="ignore", invalid="ignore"):
        t_wall = (-0.255 - LASER[1]) / np.sin(ang)
    r = np.where((t_wall > 0) & (t_wall < np.asarray(scan.ranges, float)), t_wall, scan.ranges).astype(np.float32)
    det = detector.detect(replace(scan, ranges=r))
    assert len(det) >= 1
    assert np.min(np.hypot(*(det.positions - leg[0]).T)) < 0.03


def test_laser_pose_moves_detections_into_base_link():
    cfg = CFG.replace(laser_x=-0.2, laser_y=0.05, laser_yaw=3.0)
    centres = np.array([[-0.7, 0.15], [-0.7, -0.05]])
    scan = raycast_circles(centres, 0.055, laser_xy=(-0.2, 0.05), laser_yaw=3.0)
    det = LegDetector(cfg).detect(scan)
    assert len(det) == 2
    for c in centres:
        assert np.min(np.hypot(*(det.positions - c).T)) < 0.01


def _good() -> LaserScanData:
    return _scan([[-0.5, 0.1], [-0.5, -0.1]])


BAD = {
    "all NaN": lambda s: replace(s, ranges=np.full_like(s.ranges, np.nan)),
    "all +inf": lambda s: replace(s, ranges=np.full_like(s.ranges, np.inf)),
    "all -inf": lambda s: replace(s, ranges=np.full_like(s.ranges, -np.inf)),
    "all zero": lambda s: replace(s, ranges=np.zeros_like(s.ranges)),
    "empty": lambda s: replace(s, ranges=np.zeros(0, np.float32)),
    "fewer ranges than beams": lambda s: replace(s, ranges=s.ranges[:-10]),
    "more ranges than beams": lambda s: replace(s, ranges=np.concatenate([s.ranges, s.ranges[:5]])),
    "negative increment": lambda s: replace(s, angle_increment=-s.angle_increment),
    "zero increment": lambda s: replace(s, angle_increment=0.0),
    "NaN angle_min": lambda s: replace(s, angle_min=float("nan")),
    "inf angle_max": lambda s: replace(s, angle_max=float("inf")),
    "NaN stamp": lambda s: replace(s, stamp=float("nan")),
    "NaN range_max": lambda s: replace(s, range_max=float("nan")),
    "ranges as a list": lambda s: replace(s, ranges=[float("nan")] * len(s.ranges)),
    "2-D ranges": lambda s: replace(s, ranges=np.zeros((3, 3))),
    "ranges of strings": lambda s: replace(s, ranges=np.array(["a"] * len(s.ranges))),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_scans_give_empty_detections_not_errors(detector, name):
    det = detector.detect(BAD[name](_good()))
    assert isinstance(det, Detections)
    assert len(det) == 0
    assert det.positions.shape == (0, 2)


def test_range_limits_drop_returns(detector):
    s = _good()
    assert len(detector.detect(replace(s, range_max=0.3))) == 0  # legs beyond range_max: no return
    assert len(detector.detect(replace(s, range_min=0.7))) == 0


def test_segment_and_circle_fit_on_known_geometry():
    ang = np.linspace(-1.2, 1.2, 30)
    arc = np.stack([0.06 * np.cos(ang) + 1.0, 0.06 * np.sin(ang)], axis=1)
    line = np.stack([np.full(20, 2.0), np.linspace(-0.2, 0.2, 20)], axis=1)
    pts = np.concatenate([arc, line])
    starts, counts = segment(pts, 0.05)
    assert starts.tolist() == [0, 30] and counts.tolist() == [30, 20]
    _, radius, resid = fit_circles(pts, starts, counts)
    assert radius[0] == pytest.approx(0.06, abs=1e-6) and resid[0] < 1e-6
    assert radius[1] > 1.0 or not np.isfinite(radius[1])  # a straight segment has no small circle


@pytest.mark.skipif(not POSITIVE.is_file(), reason="shared real bag not available")
def test_real_labelled_legs_are_detected():
    from gaitstab_ros.lab.legs.realscans import labelled_detection_scores, read_labelled

    cfg = LegTrackerConfig.from_file(Path(__file__).resolve().parents[2] / "config" / "leg_tracker_room.yaml")
    pairs = read_labelled(POSITIVE)
    assert len(pairs) == 197
    s = labelled_detection_scores(pairs, cfg, tolerance=0.15)
    assert s["recall"] >= 0.85
    assert s["precision_near_person"] >= 0.7


@pytest.mark.skipif(not STATIONARY.is_file(), reason="shared real bag not available")
def test_real_room_scans_give_candidates_and_survive_damage():
    from gaitstab_ros.lab.legs.bagdata import read_scans

    cfg = LegTrackerConfig.from_file(Path(__file__).resolve().parents[2] / "config" / "leg_tracker_room.yaml")
    det = LegDetector(cfg)
    rng = np.random.default_rng(0)
    n = 0
    for k, (_, scan) in enumerate(read_scans(STATIONARY)):
        if k % 50:
            continue
        assert len(scan.ranges) == 512 and scan.expected_beams == 512
        d = det.detect(scan)
        assert d.valid
        n += len(d)
        r = scan.ranges.copy()
        r[rng.random(len(r)) < 0.3] = np.nan  # heavy dropouts still give a valid (possibly smaller) result
        assert det.detect(replace(scan, ranges=r)).valid
    assert n > 0


def test_the_centre_depth_follows_the_persons_leg_width():
    """With ``centre_depth_per_width`` the axis is placed that share of the recent median single-leg width
    behind the centroid: wider legs, deeper centres; before 20 segments (and after reset) pi/4 leg_radius."""
    cfg = LegTrackerConfig.default(centre_depth_per_width=0.5, width_window=50)
    depths = {}
    for r in (0.05, 0.07):
        det = LegDetector(cfg)
        assert det.centroid_depth == pytest.approx(np.pi / 4 * cfg.leg_radius)
        rng = np.random.default_rng(1)
        for k in range(15):
            d = det.detect(_scan([[-0.55, 0.12], [-0.6, -0.1]], radius=r, noise_std=0.003, rng=rng, stamp=0.1 * k))
            assert len(d) == 2
        widths = d.widths
        depths[r] = det.centroid_depth
        assert depths[r] == pytest.approx(0.5 * np.median(widths), rel=0.1)
        det.reset()
        assert det.centroid_depth == pytest.approx(np.pi / 4 * cfg.leg_radius)
    assert depths[0.07] > depths[0.05] + 0.01
