"""The leg tracker over walks: phase order, identity through crossings and occlusions, loss, resets, seeds."""

from dataclasses import replace

import numpy as np
import pytest

from gaitstab_ros.lab.legs.baseline import NearestNeighbourKFTracker
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import Detections
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.lab.legs.metrics import EstimateArrays, Truth, score
from gaitstab_ros.lab.legs.synthetic import raycast_circles, synthetic_walk, walk_scans
from gaitstab_ros.legs.tracker import LegTracker, pick_leg_pair

CFG = LegTrackerConfig.default()
RATE = 25.0
LASER = {"laser_xy": (CFG.laser_x, CFG.laser_y), "laser_yaw": CFG.laser_yaw}


@pytest.fixture(scope="module")
def walk():
    rng = np.random.default_rng(7)
    w = synthetic_walk(16.0, RATE, rng=rng, speed=0.5, stride_time=1.25, double_support=0.15,
                       distance=0.55 - CFG.laser_x)
    return w, walk_scans(w, rng=rng, noise_std=0.008, n_beams=720, **LASER)


@pytest.fixture(scope="module")
def tracked(walk):
    w, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(0))
    return EstimateArrays.from_estimates([tr.step(s) for s in scans]), tr


def _truth(w) -> Truth:
    vis = np.ones(len(w.t), bool)
    return Truth(w.t, w.left, w.right, vis, vis, w.phase)


def test_walk_is_tracked_without_loss_or_swap(walk, tracked):
    w, _ = walk
    est, tr = tracked
    s = score(est, _truth(w))
    assert s["lost_fraction"] == 0.0 and s["loss_events"] == 0 and not tr.resets
    assert s["rmse_m"] < 0.02
    assert s["swap_fraction"] == 0.0  # the legs pass each other every step
    assert np.all(est.left[:, 1] > est.right[:, 1])


def _runs(seq: np.ndarray, min_len: int) -> list[int]:
    """Run-length compressed sequence, runs shorter than ``min_len`` dropped."""
    out, k = [], 0
    while k < len(seq):
        j = k
        while j < len(seq) and seq[j] == seq[k]:
            j += 1
        if j - k >= min_len and (not out or out[-1] != seq[k]):
            out.append(int(seq[k]))
        k = j
    return out


def test_most_probable_phase_follows_the_gait_cycle(walk, tracked):
    w, _ = walk
    est, _ = tracked
    settled = w.t > w.t[0] + 2.0
    runs = _runs(est.phase[settled], 2)
    steps = np.diff(runs) % 4
    assert len(runs) > 20  # ~12 cycles of 4 phases
    assert np.mean(steps == 1) >= 0.9, runs  # phases come in the order LDS -> LS/RSw -> RDS -> RS/LSw
    acc = np.mean(est.phase[settled] == w.phase[settled])
    assert acc > 0.7
    np.testing.assert_allclose(est.probabilities.sum(axis=1), 1.0, atol=1e-9)
    # double supports are told apart by the cycle: the leading foot's DS comes after its swing
    conf = np.zeros((4, 4), int)
    np.add.at(conf, (w.phase[settled], est.phase[settled]), 1)
    assert conf[0, 0] > conf[0, 2] and conf[2, 2] > conf[2, 0]


def test_same_seed_same_output_other_seed_other_particles(walk):
    _, scans = walk
    runs = []
    for seed in (5, 5, 6):
        tr = LegTracker(CFG, np.random.default_rng(seed))
        runs.append(EstimateArrays.from_estimates([tr.step(s) for s in scans[:80]]))
    np.testing.assert_array_equal(runs[0].left, runs[1].left)
    np.testing.assert_array_equal(runs[0].probabilities, runs[1].probabilities)
    assert not np.array_equal(runs[0].left, runs[2].left)


def _steady(tr, scans, n=40):
    for s in scans[:n]:
        e = tr.step(s)
    assert e.status != TrackStatus.LOST
    return e


def test_time_going_backwards_resets_cleanly(walk):
    _, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(1))
    _steady(tr, scans)
    back = replace(scans[10], stamp=scans[39].stamp - 0.5)
    e = tr.step(back)
    assert tr.resets == {"time went backwards": 1}
    assert e.stamp == back.stamp and e.status == TrackStatus.TRACKING  # restarted from the same scan
    np.testing.assert_allclose(e.phase_probabilities, CFG.initial_mode_probabilities)
    assert np.all(tr.speeds.ground_velocity == 0)
    # and carries on from there
    for s in scans[11:30]:
        e = tr.step(replace(s, stamp=back.stamp + (s.stamp - scans[10].stamp)))
    assert e.status != TrackStatus.LOST and tr.resets == {"time went backwards": 1}


def test_a_gap_of_seconds_resets_cleanly(walk):
    _, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(1))
    _steady(tr, scans)
    later = replace(scans[40], stamp=scans[39].stamp + 5.0)
    e = tr.step(later)
    assert tr.resets == {"time gap": 1}
    assert e.status == TrackStatus.TRACKING
    np.testing.assert_allclose(e.phase_probabilities, CFG.initial_mode_probabilities)
    assert np.hypot(*(e.left.position - tr.last_detections.positions).T).min() < 0.05


def test_unusable_scan_gives_lost_and_leaves_the_tracks(walk):
    _, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(1))
    _steady(tr, scans)
    bad = replace(scans[40], ranges=scans[40].ranges[:-3])
    e = tr.step(bad)
    assert e.status == TrackStatus.LOST and e.stamp == bad.stamp
    e = tr.step(scans[41])
    assert e.status != TrackStatus.LOST and not tr.resets
    e = tr.step(replace(scans[42], stamp=float("nan")))
    assert e.status == TrackStatus.LOST


def _only(w, i, leg):
    """Scan of frame ``i`` of walk ``w`` with only one leg (0 left, 1 right) in view."""
    pos = (w.left, w.right)[leg][i]
    return raycast_circles(pos[None], 0.055, stamp=float(w.t[i]), n_beams=720, **LASER)


def test_occlusion_coasts_holds_on_one_leg_and_reacquires(walk):
    w, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(3))
    _steady(tr, scans)
    n_short = int(0.3 * RATE)
    for i in range(40, 40 + n_short):
        e = tr.step(_only(w, i, 0))
        assert e.status == TrackStatus.PARTIAL and e.left.visible and not e.right.visible
    e = tr.step(scans[40 + n_short])
    assert e.status == TrackStatus.TRACKING and not tr.resets
    assert np.hypot(*(e.right.position - w.right[40 + n_short])) < 0.05  # identity kept
    # 1.5 s on one leg (longer than max_coast_time, shorter than max_one_leg_time): held, the hidden leg predicted
    # within a stride of the seen one
    hold = range(60, 60 + int(1.5 * RATE))
    for i in hold:
        e = tr.step(_only(w, i, 0))
        assert e.status == TrackStatus.PARTIAL and e.left.visible and not e.right.visible
        assert np.hypot(*(e.left.position - w.left[i])) < 0.03
        assert np.hypot(*(e.right.position - e.left.position)) <= CFG.max_leg_separation + 1e-6
    assert not tr.resets and np.all(np.isfinite(e.right.covariance))
    # the hidden leg reappears: both tracked again within 0.3 s, on the right leg, same track
    back = [tr.step(scans[i]) for i in range(hold.stop, hold.stop + int(0.3 * RATE))]
    first = next(k for k, x in enumerate(back) if x.status == TrackStatus.TRACKING)
    assert first / RATE <= 0.3
    assert all(np.hypot(*(x.right.position - w.right[hold.stop + k])) < 0.05 for k, x in enumerate(back[first:]))
    assert tr.track_starts == 1 and not tr.resets


def test_one_leg_hold_is_bounded_then_lost_until_a_pair(walk):
    w, scans = walk
    cfg = CFG.replace(max_one_leg_time=1.0)
    tr = LegTracker(cfg, np.random.default_rng(3))
    _steady(tr, scans)
    statuses = [tr.step(_only(w, i, 1)).status for i in range(40, 40 + int(2.0 * RATE))]
    lost_at = statuses.index(TrackStatus.LOST) / RATE
    assert 1.0 <= lost_at <= 1.0 + 2.0 / RATE  # LOST right after max_one_leg_time ...
    assert set(statuses[statuses.index(TrackStatus.LOST):]) == {TrackStatus.LOST}  # ... and stays LOST
    assert tr.resets == {"leg not seen": 1}  # no one-leg restart stretches the hold
    e = tr.step(scans[40 + int(2.0 * RATE)])
    assert e.status == TrackStatus.TRACKING and tr.track_starts == 2


def test_both_legs_unseen_beyond_max_coast_time_is_lost(walk):
    w, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(3))
    _steady(tr, scans)
    empty = [tr.step_detections(Detections.empty(float(w.t[i]), valid=True)).status
             for i in range(40, 40 + int(1.2 * RATE))]
    lost_at = empty.index(TrackStatus.LOST) / RATE  # by max_coast_time at the latest (earlier if too uncertain)
    assert lost_at <= CFG.max_coast_time + 2.0 / RATE
    assert set(empty[empty.index(TrackStatus.LOST):]) == {TrackStatus.LOST}
    assert sum(tr.resets.values()) == 1 and set(tr.resets) <= {"legs not seen", "leg uncertain"}


@pytest.mark.parametrize("seen", [0, 1])
def test_a_track_starts_from_one_leg_and_takes_the_other_when_it_appears(walk, seen):
    """One leg in view (the other hidden from the start): PARTIAL at once, the hidden leg beside it; when the
    other leg shows up the track is TRACKING within 0.3 s with both legs on their own legs, whichever leg
    was seen first (a wrong side guess is repaired)."""
    w, scans = walk
    tr = LegTracker(CFG, np.random.default_rng(1))
    for i in range(10):
        e = tr.step(_only(w, i, seen))
        assert e.status == TrackStatus.PARTIAL
        vis = (e.left, e.right)[seen]
        # within 0.1 m: the seen leg may swing at 2 m/s before the new track has learnt the swing speed
        assert vis.visible and np.hypot(*(vis.position - (w.left, w.right)[seen][i])) < 0.1
    assert tr.track_starts == 1 and tr.one_leg_starts == 1
    out = [tr.step(scans[i]) for i in range(10, 10 + int(0.3 * RATE) + 1)]
    first = next(k for k, x in enumerate(out) if x.status == TrackStatus.TRACKING)
    assert first / RATE <= 0.3
    for k, x in enumerate(out[first:], start=10 + first):
        assert np.hypot(*(x.left.position - w.left[k])) < 0.05 and np.hypot(*(x.right.position - w.right[k])) < 0.05
    assert tr.track_starts == 1  # the same track: no restart on the way


def test_one_leg_start_can_be_switched_off(walk):
    w, _ = walk
    tr = LegTracker(CFG.replace(one_leg_start=False), np.random.default_rng(1))
    assert all(tr.step(_only(w, i, 0)).status == TrackStatus.LOST for i in range(10))


def test_tracks_start_only_at_the_users_place():
    """A leg pair (or one leg) outside the start region — a passer-by beside the rollator — starts nothing;
    the user's pair starts the track even with the passer-by's nearer to the ROI centre of an old config."""
    cfg = CFG.replace(roi_y_min=-1.5, roi_y_max=1.5)
    tr = LegTracker(cfg, np.random.default_rng(0))
    passer = np.array([[-0.8, 1.0], [-0.8, 0.8]])
    for k in range(5):
        e = tr.step(raycast_circles(passer, 0.055, stamp=1.0 + 0.04 * k, n_beams=720, **LASER))
        assert e.status == TrackStatus.LOST
    e = tr.step(raycast_circles(passer[:1], 0.055, stamp=1.2, n_beams=720, **LASER))
    assert e.status == TrackStatus.LOST
    user = np.array([[-0.75, 0.1], [-0.75, -0.1]])
    e = tr.step(raycast_circles(np.concatenate([passer, user]), 0.055, stamp=1.24, n_beams=720, **LASER))
    assert e.status == TrackStatus.TRACKING
    assert np.hypot(*(e.left.position - user[0])) < 0.03 and np.hypot(*(e.right.position - user[1])) < 0.03


def test_a_track_that_wanders_off_the_users_place_is_dropped():
    cfg = CFG.replace(roi_x_min=-3.0)
    tr = LegTracker(cfg, np.random.default_rng(0))
    legs = np.array([[-0.75, 0.1], [-0.75, -0.1]])
    t = 1.0
    for k in range(60):  # the pair walks away backwards at 0.5 m/s
        pos = legs + np.array([-0.5 * 0.04 * k, 0.0])
        e = tr.step(raycast_circles(pos, 0.055, stamp=t + 0.04 * k, n_beams=720, **LASER))
        centre = pos.mean(axis=0)
        if np.hypot(*(centre - tr.home)) > cfg.user_max_offset + 0.05:
            assert e.status == TrackStatus.LOST
    assert tr.resets["left the user's place"] == 1


def test_no_scan_no_pair_stays_lost():
    tr = LegTracker(CFG, np.random.default_rng(0))
    e = tr.step_detections(Detections.empty(1.0, valid=True))
    assert e.status == TrackStatus.LOST and not tr.initialised
    one = raycast_circles(np.array([[-0.8, 0.0]]), 0.055, stamp=1.1, **LASER)
    assert tr.step(one).status == TrackStatus.PARTIAL  # a one-leg start
    tr = LegTracker(CFG.replace(one_leg_start=False), np.random.default_rng(0))
    assert tr.step(one).status == TrackStatus.LOST


def test_pair_choice_takes_the_nearest_plausible_pair_left_first():
    origin = np.zeros(2)
    pos = np.array([[-0.5, -0.1], [-1.2, 0.0], [-0.5, 0.1], [-0.55, 0.11]])
    left, right = pick_leg_pair(pos, origin, 0.04, 0.8)
    assert pos[left, 1] > pos[right, 1]
    assert {left, right} == {0, 2}
    assert pick_leg_pair(pos[:1], origin, 0.04, 0.8) is None
    assert pick_leg_pair(np.array([[-0.5, 0.0], [-0.5, 0.01]]), origin, 0.04, 0.8) is None


def test_baseline_tracks_the_same_walk(walk):
    w, scans = walk
    base = NearestNeighbourKFTracker(CFG)
    s = score(EstimateArrays.from_estimates([base.step(x) for x in scans]), _truth(w))
    assert s["lost_fraction"] == 0.0 and s["rmse_m"] < 0.02 and s["swap_fraction"] == 0.0
    assert 0.3 < s["phase_accuracy_tracked"] < 1.0


def test_simulated_walk_phases_follow_the_cycle(tmp_path):
    """The project's simulator (healthy profile, 12 s): phases in cycle order, most frames right, legs on track."""
    from gaitstab_ros.lab.legs.bagdata import read_sim_bag
    from gaitstab_ros.sim.profiles import make_subject
    from gaitstab_ros.sim.session import SensorSetup, simulate_session

    simulate_session(make_subject("T", "healthy"), 12.0, 5, tmp_path / "walk",
                     setup=replace(SensorSetup(), camera_enabled=False))
    run = read_sim_bag(tmp_path / "walk")
    cfg = LegTrackerConfig.default()
    if run.laser_pose is not None:  # the simulator's laser mount is the config's default
        assert run.laser_pose == pytest.approx((cfg.laser_x, cfg.laser_y, cfg.laser_yaw))
    tr = LegTracker(cfg, np.random.default_rng(0))
    est = EstimateArrays.from_estimates([tr.step(s) for s in run.scans])
    s = score(est, run.truth)
    settled = run.truth.stamp > run.truth.stamp[0] + 2.0
    steps = np.diff(_runs(est.phase[settled], 2)) % 4
    assert len(steps) > 20 and np.mean(steps == 1) >= 0.9
    assert np.mean(est.phase[settled] == run.truth.phase[settled]) > 0.8
    assert s["rmse_m"] < 0.03 and s["swap_fraction"] < 0.01 and s["lost_fraction"] < 0.02


def test_a_track_on_the_wrong_leg_is_repaired_when_its_own_leg_reappears():
    """The left track took the right leg's detection while the left leg was hidden (a cross-over step) and
    the right track coasts elsewhere. When the left leg is seen again beyond the left track, on its left,
    both legs restart on that pair in lateral order (before, the right track coasted for max_coast_time)."""
    tr = LegTracker(CFG, np.random.default_rng(0))
    left, right = np.array([-0.70, 0.12]), np.array([-0.70, -0.08])
    e = tr.step(raycast_circles(np.stack([left, right]), 0.055, stamp=1.0, n_beams=720, **LASER))
    assert e.status == TrackStatus.TRACKING
    # the swapped state: the left track on the right leg, the right track off at a ghost position
    tr.filter.reseed_leg(0, right, np.zeros(2))
    tr.filter.reseed_leg(1, np.array([-0.40, -0.25]), np.zeros(2))
    e = tr.step(raycast_circles(np.stack([left, right]), 0.055, stamp=1.04, n_beams=720, **LASER))
    assert tr.swaps_repaired == 1
    assert e.status == TrackStatus.TRACKING
    assert np.hypot(*(e.left.position - left)) < 0.03 and np.hypot(*(e.right.position - right)) < 0.03


def test_no_repair_when_the_unclaimed_detection_is_on_the_lost_legs_own_side():
    """A hidden right leg and an unclaimed detection to the right of the left track: that is the ordinary
    reacquisition (the right leg restarts there), not a swap."""
    tr = LegTracker(CFG, np.random.default_rng(0))
    left, right = np.array([-0.70, 0.12]), np.array([-0.70, -0.08])
    tr.step(raycast_circles(np.stack([left, right]), 0.055, stamp=1.0, n_beams=720, **LASER))
    tr.filter.reseed_leg(1, np.array([-0.40, -0.30]), np.zeros(2))
    e = tr.step(raycast_circles(np.stack([left, right]), 0.055, stamp=1.04, n_beams=720, **LASER))
    assert tr.swaps_repaired == 0
    assert np.hypot(*(e.left.position - left)) < 0.03 and np.hypot(*(e.right.position - right)) < 0.03
