"""Walker: gait parameters come out as set, contacts are consistent, labels arise from the dynamics."""

import numpy as np
import pytest

from gaitstab_ros.sim.dataset import SAFE_SHARE_RANGE, subject_seed
from gaitstab_ros.sim.profiles import HEALTHY, PROFILES, default_cohort, make_subject
from gaitstab_ros.sim.session import simulate_session
from gaitstab_ros.sim.walker import simulate_walk
from gaitstab_ros.stability.margins import episodes
from gaitstab_ros.types import GaitPhase


def _steps(traj):
    st = sorted((p.t_on, p.x, p.y) for side in (0, 1) for p in traj.placements[side] if 2.0 < p.t_on < 28.0)
    a = np.array(st)
    return np.diff(a[:, 0]), np.diff(a[:, 1]), np.abs(np.diff(a[:, 2]))


def test_healthy_gait_matches_its_profile():
    subj = make_subject("h", HEALTHY)
    traj = simulate_walk(subj, 30.0, np.random.default_rng(0))
    dt, L, W = _steps(traj)
    p = subj.profile
    assert np.mean(L) == pytest.approx(p.step_length, rel=0.05)
    assert np.mean(W) == pytest.approx(p.step_width, abs=0.01)
    assert 60.0 / np.mean(dt) == pytest.approx(p.cadence, rel=0.03)
    t = np.arange(0, 30, 0.01)
    ph = traj.phase_at(t)
    ds = np.isin(ph, [GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.RIGHT_DOUBLE_SUPPORT]).mean()
    assert ds == pytest.approx(p.double_support, abs=0.02)
    # the phases cycle in the paper's order
    seq = ph[np.r_[True, ph[1:] != ph[:-1]]].astype(int)
    assert all((b - a) % 4 == 1 for a, b in zip(seq[:-1], seq[1:]))


def test_stance_feet_stay_put_and_shank_leans_with_tibia():
    from gaitstab_ros.sim import body

    subj = make_subject("h", HEALTHY)
    traj = simulate_walk(subj, 10.0, np.random.default_rng(1))
    t = np.arange(1.0, 9.0, 0.01)
    centre, _, lift, stance = traj.foot_at(0, t)
    assert np.all(lift[stance] == 0)
    moving = np.hypot(*np.diff(centre, axis=0).T) > 1e-9
    assert not np.any(moving & stance[1:] & stance[:-1])
    legs = body.legs_at(traj, t)
    shank, tilt = body.shank_at_height(legs["left"], 0.35)
    # the shank point at scan height is not the foot: it differs by the tibia's lean (several cm)
    assert np.percentile(np.hypot(*(shank - centre).T), 90) > 0.05
    thigh = np.linalg.norm(legs["left"]["hip"] - legs["left"]["knee"], axis=1)
    shank_len = np.linalg.norm(legs["left"]["knee"] - legs["left"]["ankle"], axis=1)
    assert np.allclose(shank_len, subj.body.shank_length, atol=1e-6)
    assert np.mean(np.abs(thigh - subj.body.thigh_length) < 1e-3) > 0.9  # rarely over-stretched


@pytest.mark.parametrize("name", list(PROFILES))
def test_every_profile_but_healthy_has_fall_risk_episodes(name):
    r = simulate_session(make_subject("p", name), 62.0, seed=11)
    gt = r._gt
    if name == HEALTHY:
        assert r.label_counts["fall_risk"] == 0
    else:
        assert len(episodes(gt.label)) >= 1
    assert np.all(np.isfinite(gt.margin))


def test_default_dataset_label_and_phase_shares():
    safe = frames = 0
    phases = np.zeros(4)
    for i, subj in enumerate(default_cohort()):
        r = simulate_session(subj, 62.0, subject_seed(0, i))
        safe += r.label_counts["safe"]
        frames += r.lrf_frames
        phases += np.bincount(r._gt.phase, minlength=4)
    assert 10_500 <= frames <= 11_500
    assert SAFE_SHARE_RANGE[0] <= safe / frames <= SAFE_SHARE_RANGE[1]
    share = phases / frames
    # double support 15-25 % each way of it, single support 25-40 % per side
    assert np.all((share[[0, 2]] > 0.12) & (share[[0, 2]] < 0.25))
    assert np.all((share[[1, 3]] > 0.25) & (share[[1, 3]] < 0.40))


@pytest.mark.parametrize("name", [n for n, p in PROFILES.items() if p.lean > 0])
def test_a_forward_lean_moves_the_body_not_the_steps(name):
    """The handles carry the lean: it shifts every CoP and the whole orbit forward of the feet, so steps stay
    as regular as without it (a foot-placement aim that left the lean out made a stooped walker alternate
    0.9 m lunges with backward steps)."""
    import dataclasses

    subj = make_subject("p", name)
    upright = dataclasses.replace(subj, profile=dataclasses.replace(subj.profile, lean=0.0))
    _, L, _ = _steps(simulate_walk(subj, 30.0, np.random.default_rng(3)))
    _, L0, _ = _steps(simulate_walk(upright, 30.0, np.random.default_rng(3)))
    assert np.mean(L) == pytest.approx(np.mean(L0), abs=0.02)
    assert np.std(L) == pytest.approx(np.std(L0), abs=0.02)
    assert np.all(L > 0.0)  # no backward steps


_NO_EVENTS = dict(stumble_rate=0.0, freeze_rate=0.0, release_rate=0.0, lurch_rate=0.0)


@pytest.mark.parametrize("name", list(PROFILES))
def test_gait_between_events_has_clinically_plausible_variability(name):
    """Between pathological events every profile walks with the variability of real (also impaired) older
    walkers: step-length CV below 25 %, step-width SD below 6 cm, no step at the walker's length or width
    limits. (Step noise and trunk sway that the balance corrections amplified into 0.8-0.9 CVs and 18 cm
    width SDs, with clipped steps, made the pathological cohort walk in a way no clinician records.)"""
    import dataclasses

    subj = make_subject("p", name)
    subj = dataclasses.replace(subj, profile=dataclasses.replace(subj.profile, **_NO_EVENTS))
    _, L, W = _steps(simulate_walk(subj, 30.0, np.random.default_rng(5)))
    assert np.std(L) / np.mean(L) < 0.25
    assert np.std(W) < 0.06
    assert np.all(L > 0.05) and np.all(L < 0.95 * subj.body.leg_length)
    assert np.all(W < 0.45)


@pytest.mark.parametrize("name", ["stumbling", "forward_lean"])
def test_a_trip_is_recovered_in_a_few_steps_without_stepping_back(name):
    """A trip with the hands on the handles: the arms brace the body, the walker plans its recovery steps
    with that pull, and the gait is regular again within eight steps, with no step more than 15 cm back
    (planned without the pull, the recovery overshot into 0.16-0.3 m backward steps)."""
    import dataclasses

    subj = make_subject("p", name)
    quiet = dataclasses.replace(subj.profile, **_NO_EVENTS, cv_step_length=0.0, cv_step_time=0.0,
                                sd_step_width=0.0, sway_force=0.0, ap_force=0.0)
    steady = simulate_walk(dataclasses.replace(subj, profile=quiet), 20.0, np.random.default_rng(0))
    _, L0, _ = _steps(steady)
    tripped = dataclasses.replace(subj, profile=dataclasses.replace(quiet, stumble_rate=3.0))
    rng = np.random.default_rng(1)
    traj = simulate_walk(tripped, 20.0, rng)
    trips = np.flatnonzero(np.diff((traj.events & 1).astype(int)) > 0)
    assert len(trips) >= 1
    t_trip = traj.t[trips[0] + 1]
    st = sorted((p.t_on, p.x) for side in (0, 1) for p in traj.placements[side] if p.t_on > t_trip)
    L = np.diff(np.array(st)[:, 1])
    assert np.all(L[:12] > -0.15), L[:12]                          # no real step backwards
    assert np.all(np.abs(L[8:12] - np.median(L0)) < 0.1), L[:12]  # regular again after eight steps


def test_the_rollator_keeps_to_the_corridor():
    """The user steers along the middle of the corridor: over the default cohort the rollator (about 0.6 m
    wide) stays clear of the pillars along the walls (their inner edges are at least 0.75 m from the middle).
    A lateral random walk once took it 0.95 m off the middle, through a pillar next to the laser."""
    from gaitstab_ros.sim.profiles import default_cohort

    worst = 0.0
    for base in (0, 101):
        for i, subj in enumerate(default_cohort()):
            rng = np.random.default_rng(np.random.SeedSequence(subject_seed(base, i)).spawn(4)[0])
            traj = simulate_walk(subj, 62.0, rng)
            worst = max(worst, float(np.max(np.abs(traj.rollator[:, 1]))))
    assert worst < 0.45
