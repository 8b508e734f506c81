"""The walker from real gait (``sim.gait_walker``): real cycles, a consistent kinematic chain, plausible bodies."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.sim import kinematics as kin
from gaitstab_ros.sim.gait_cycles import CYCLE_NAMES, gait_cycle
from gaitstab_ros.sim.gait_walker import DT, simulate_walk
from gaitstab_ros.sim.profiles import HEALTHY, PROFILES, Body, make_subject
from gaitstab_ros.types import GaitPhase

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "real" / "opensim"


def test_shipped_cycles_load_and_fit_their_sources_closely():
    for name in CYCLE_NAMES:
        c = gait_cycle(name)
        assert max(c.fit_rms_deg.values()) < 1.5
        phi = np.linspace(0, 1, 50)
        assert np.all(np.abs(c.angle("knee_angle_r", phi)) < np.radians(100))


@pytest.mark.skipif(not SHARED.exists(), reason="needs ../shared/data/real/opensim")
def test_shipped_coefficients_are_a_fresh_fit_of_the_real_cycles():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "fit_gait_cycles.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_chain_keeps_its_segment_lengths():
    body = Body(1.7, 70)
    rng = np.random.default_rng(0)
    a = rng.uniform(-0.8, 0.8, size=(8, 100))
    rp = kin.pelvis_rotation(a[0] * 0.2, a[1] * 0.2, a[2] * 0.2)
    leg = kin.leg_points(body, rp, "l", a[3], a[4] * 0.3, a[5] * 0.3, -np.abs(a[6]), a[7] * 0.4, 0.1)
    assert np.allclose(np.linalg.norm(leg.knee - leg.hip, axis=1), body.thigh_length)
    assert np.allclose(np.linalg.norm(leg.ankle - leg.knee, axis=1), body.shank_length)
    assert np.allclose(np.linalg.norm(leg.hip, axis=1), body.hip_width / 2)


def test_healthy_gait_comes_out_as_set():
    subj = make_subject("h", HEALTHY, 1.65, 70)
    tr = simulate_walk(subj, 30.0, np.random.default_rng(0))
    x = tr.com[:, 0]
    speed = (x[-200] - x[200]) / (tr.t[-200] - tr.t[200])
    assert speed == pytest.approx(subj.profile.speed, rel=0.05)
    strikes = [s.t for s in tr.strikes if 1.0 < s.t < 29.0]
    assert 60.0 / np.mean(np.diff(strikes)) == pytest.approx(subj.profile.cadence, rel=0.03)
    assert (tr.contact.sum(1) == 2).mean() == pytest.approx(0.27, abs=0.02)
    assert not np.any(tr.contact.sum(1) == 0)  # walking, never running
    ph = tr.phase_at(np.arange(1.0, 29.0, 0.01))
    seq = ph[np.r_[True, ph[1:] != ph[:-1]]].astype(int)
    assert all((b - a) % 4 == 1 for a, b in zip(seq[:-1], seq[1:]))
    assert GaitPhase.LEFT_DOUBLE_SUPPORT in ph


@pytest.mark.parametrize("seed,height", [(0, 1.45), (1, 1.62), (2, 1.80)])
@pytest.mark.parametrize("name", list(PROFILES))
def test_every_frame_is_a_body_that_can_exist(name, seed, height):
    """Legs never longer than thigh + shank, the CoM at a height the legs allow and never far from the feet
    (no body hanging on the handles with the feet far behind), over events, trips and falls included."""
    subj = make_subject("p", name, height, 70)
    tr = simulate_walk(subj, 45.0, np.random.default_rng(seed))
    b = subj.body
    P = tr.points
    for side in ("left", "right"):
        d = np.linalg.norm(P[f"hip_{side}"] - P[f"ankle_{side}"], axis=1)
        assert d.max() <= b.thigh_length + b.shank_length + 1e-9
        assert np.allclose(np.linalg.norm(P[f"knee_{side}"] - P[f"ankle_{side}"], axis=1), b.shank_length,
                           atol=1e-6)
    z = tr.com3[:, 2] / height
    assert z.min() > 0.3 and z.max() < 0.6
    feet = np.stack([(P[f"heel_{s}"][:, :2] + P[f"toe_{s}"][:, :2]) / 2 for s in ("left", "right")], axis=1)
    nearest = np.min(np.linalg.norm(feet - tr.com[:, None], axis=2), axis=1)
    assert nearest.max() < 0.4
    lowest = np.minimum.reduce([P[f"{p}_{s}"][:, 2] for p in ("heel", "ball", "toe") for s in ("left", "right")])
    # the floor holds the load-weighted contact point; a sole point may dip up to 7.5 mm (measured; soft contact)
    assert lowest.min() > -0.01


def _stance_slides(tr, tol=0.005):
    """Per stance: the largest horizontal excursion of a foot point (heel, ball, toe) while it is on the floor."""
    out = []
    for k, side in enumerate(("left", "right")):
        c = tr.contact[:, k]
        on = np.flatnonzero(c[1:] & ~c[:-1]) + 1
        off = np.flatnonzero(~c[1:] & c[:-1]) + 1
        for a in on:
            e = off[off > a]
            if not len(e):
                continue
            m = 0.0
            for p in ("heel", "ball", "toe"):
                q = tr.points[f"{p}_{side}"][a:e[0]]
                g = q[:, 2] < tol
                if g.sum() > 1:
                    m = max(m, float(np.hypot(*(q[g, :2].max(0) - q[g, :2].min(0)))))
            out.append(m)
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", list(PROFILES))
def test_stance_feet_do_not_slide_and_feet_move_at_human_speed(name, seed):
    """Every profile, events included: no stance foot point slides more than 2 cm, no foot point moves faster
    than 5 m/s (real peaks 3.1-4.9 m/s)."""
    tr = simulate_walk(make_subject("p", name, 1.5 + 0.1 * seed, 70), 45.0, np.random.default_rng(seed))
    assert _stance_slides(tr).max() <= 0.02
    for side in ("left", "right"):
        for p in ("heel", "toe", "ankle"):
            v = np.hypot(*np.gradient(tr.points[f"{p}_{side}"][:, :2], DT, axis=0).T)
            assert v.max() <= 5.0


def test_shank_at_scan_height_leans_with_the_tibia():
    tr = simulate_walk(make_subject("h", HEALTHY), 10.0, np.random.default_rng(1))
    k, a = tr.points["knee_left"], tr.points["ankle_left"]
    s = (0.35 - a[:, 2]) / (k[:, 2] - a[:, 2])
    shank = a[:, :2] + s[:, None] * (k[:, :2] - a[:, :2])
    foot = (tr.points["heel_left"][:, :2] + tr.points["toe_left"][:, :2]) / 2
    assert np.percentile(np.hypot(*(shank - foot).T), 90) > 0.05
