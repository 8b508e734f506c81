"""Sessions on the walker from real gait: labels arise from the walk, phases as in the cycle, trips end in
human-sized recoveries, falls stay Fall Risk, the rollator keeps to the corridor."""

import dataclasses

import numpy as np
import pytest

from gaitstab_ros.sim.dataset import SAFE_SHARE_RANGE, subject_seed
from gaitstab_ros.sim.gait_walker import EVENT_FALL, RECOVERY_MAX_STEP, simulate_walk
from gaitstab_ros.sim.profiles import HEALTHY, PROFILES, default_cohort, make_subject
from gaitstab_ros.sim.session import SensorSetup, simulate_session
from gaitstab_ros.sim.walker import EVENT_STUMBLE
from gaitstab_ros.gait.margins import episodes
from gaitstab_ros.types import GaitPhase, StabilityLabel

NO_CAMERA = SensorSetup(camera_enabled=False)
_NO_EVENTS = dict(stumble_rate=0.0, freeze_rate=0.0, release_rate=0.0, lurch_rate=0.0)


# Releasing the handles alone does not take the CoM out of the base of support (the walker steps on
# hesitantly): letting_go has Fall Risk only where other events add it, so it is not asserted either way.
@pytest.mark.parametrize("name", list(PROFILES))
def test_every_event_profile_has_fall_risk_episodes(name):
    r = simulate_session(make_subject("p", name), 62.0, seed=11, setup=NO_CAMERA)
    gt = r._gt
    if name == HEALTHY:
        assert r.label_counts["fall_risk"] == 0
    elif name != "letting_go":
        assert len(episodes(gt.label)) >= 1
    assert np.all(np.isfinite(gt.margin))
    # the phases cycle in the paper's order: LDS -> L stance -> RDS -> R stance
    seq = gt.phase[np.r_[True, gt.phase[1:] != gt.phase[:-1]]].astype(int)
    assert np.mean([(b - a) % 4 == 1 for a, b in zip(seq[:-1], seq[1:])]) > 0.95


def test_default_dataset_label_and_phase_shares():
    safe = frames = 0
    phases = np.zeros(4)
    for i, subj in enumerate(default_cohort()):
        r = simulate_session(subj, 62.0, subject_seed(0, i), setup=NO_CAMERA)
        safe += r.label_counts["safe"]
        frames += r.lrf_frames
        phases += np.bincount(r._gt.phase, minlength=4)
    assert 10_500 <= frames <= 11_500
    assert SAFE_SHARE_RANGE[0] <= safe / frames <= SAFE_SHARE_RANGE[1]
    share = phases / frames
    # double support 12-22 % each way of it (real healthy 13-16 %; older and pathological walkers longer, and
    # falls are double support), single support 28-40 % per side
    assert np.all((share[[0, 2]] > 0.12) & (share[[0, 2]] < 0.22)), share
    assert np.all((share[[1, 3]] > 0.28) & (share[[1, 3]] < 0.40)), share


def _heel_strikes(tr, t_after: float) -> np.ndarray:
    """Heel x [m] at each heel strike after ``t_after``, in time order."""
    out = []
    for side, name in ((0, "left"), (1, "right")):
        on = np.flatnonzero(tr.contact[1:, side] & ~tr.contact[:-1, side]) + 1
        out += [(tr.t[i], tr.points[f"heel_{name}"][i, 0]) for i in on if tr.t[i] > t_after]
    return np.array(sorted(out))


@pytest.mark.parametrize("name", ["stumbling", "forward_lean"])
def test_a_trip_is_recovered_in_human_sized_steps_without_stepping_back(name):
    """After a caught swing the recovery step is no longer than RECOVERY_MAX_STEP leg lengths, no step goes
    back, and the steps are regular again within four steps."""
    subj = make_subject("p", name)
    quiet = dataclasses.replace(subj.profile, **_NO_EVENTS, cv_step_length=0.0, cv_step_time=0.0, sd_step_width=0.0)
    steady = simulate_walk(dataclasses.replace(subj, profile=quiet), 20.0, np.random.default_rng(0))
    L0 = np.median(np.diff(_heel_strikes(steady, 2.0)[:, 1]))
    tripped = dataclasses.replace(subj, profile=dataclasses.replace(quiet, stumble_rate=3.0))
    tr = simulate_walk(tripped, 20.0, np.random.default_rng(1))
    onsets = np.flatnonzero(np.diff((tr.events & EVENT_STUMBLE > 0).astype(int)) > 0)
    assert len(onsets) >= 1
    t_trip = tr.t[onsets[0] + 1]
    L = np.diff(_heel_strikes(tr, t_trip - 0.6)[:, 1])
    assert np.all(L[:8] > -0.02), L[:8]                                   # no step backwards
    assert np.all(L[:8] < RECOVERY_MAX_STEP * subj.body.leg_length), L[:8]
    assert np.all(np.abs(L[4:8] - L0) < 0.12), (L[:8], L0)                # regular again


def test_a_fall_is_fall_risk_to_its_end_and_the_user_gets_up():
    subj = make_subject("p", "stumbling")
    prof = dataclasses.replace(subj.profile, **dict(_NO_EVENTS, stumble_rate=4.0))
    r = simulate_session(dataclasses.replace(subj, profile=prof), 120.0, seed=2, setup=NO_CAMERA)
    gt = r._gt
    fall = (gt.events & EVENT_FALL) > 0
    assert fall.any(), "no fall in 120 s of a stumbling walker with 8 trips per minute"
    assert np.all(gt.label[fall] == StabilityLabel.FALL_RISK)
    # the rollator stops under the user (its speed is a central difference: the edge frames see the motion
    # before and after), and the walk goes on after the fall
    assert np.mean(gt.rollator_speed[fall] < 0.05) > 0.95
    last = np.flatnonzero(fall)[-1]
    assert gt.rollator_speed[last + 200:].mean() > 0.3 if last + 200 < len(gt.t) else True


def test_the_rollator_keeps_to_the_corridor():
    """Over the default cohort (two seeds) the rollator (about 0.6 m wide) stays clear of the pillars along
    the walls (their inner edges are at least 0.75 m from the middle)."""
    worst = 0.0
    for base in (0, 101):
        for i, subj in enumerate(default_cohort()):
            rng = np.random.default_rng(np.random.SeedSequence(subject_seed(base, i)).spawn(4)[0])
            tr = simulate_walk(subj, 62.0, rng)
            worst = max(worst, float(np.max(np.abs(tr.rollator[:, 1]))))
    assert worst < 0.45


def test_manifest_entry_marks_every_fall_with_its_interval():
    subj = make_subject("p", "stumbling")
    prof = dataclasses.replace(subj.profile, **dict(_NO_EVENTS, stumble_rate=4.0))
    r = simulate_session(dataclasses.replace(subj, profile=prof), 120.0, seed=2, setup=NO_CAMERA)
    gt = r._gt
    falls = [e for e in r.as_dict()["event_intervals"] if e["event"] == "fall"]
    assert len(falls) == r.events["fall"] >= 1
    stamps = NO_CAMERA.epoch + gt.t
    for e in falls:
        inside = (stamps >= e["start"] - 1e-6) & (stamps <= e["stop"] + 1e-6)
        assert np.all(gt.label[inside] == StabilityLabel.FALL_RISK) and np.all(gt.events[inside] & EVENT_FALL)
    assert r.as_dict()["subject"]["segments"]["leg_length"] == pytest.approx(subj.body.leg_length, abs=1e-6)
