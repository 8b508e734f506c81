"""Gait statistics: a synthetic walker with known numbers, Winter's CoM, the margins, and the real trials
(``pytest -s`` prints the table of both)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.sim import gaitstats as gs
from gaitstab_ros.sim.mocap import LandmarkTrial, grf_events, read_c3d, read_trc, static_height, trial_from_markers
from gaitstab_ros.gait import margins
from gaitstab_ros.types import GaitPhase

from synthetic_gait import KTK, RAJ, RAJ_GRF, RAJ_STATIC, REAL, marker_name, needs_real, synthetic_walk  # noqa: F401

V, STEP, DS, WIDTH, SWAY = 1.0, 0.55, 0.10, 0.12, 0.02


def synthetic(duration=3.3, knee_lean_deg=None) -> LandmarkTrial:
    """``synthetic_walk`` at V m/s, steps of STEP s, double supports of DS s, heels WIDTH apart, pelvis sway
    +-SWAY, with its exact events, built through ``trial_from_markers`` (Plug-in-Gait names, walk frame as lab
    frame); ``knee_lean_deg`` puts each knee 0.38 m above its ankle, leaning by that angle."""
    t, pts, events = synthetic_walk(duration, V, STEP, DS, WIDTH, SWAY)
    if knee_lean_deg is not None:
        for side in ("left", "right"):
            pts[f"knee_{side}"] = pts[f"ankle_{side}"] + [0.38 * np.tan(np.radians(knee_lean_deg)), 0.0, 0.38]
    m = {marker_name(k, "pig"): v for k, v in pts.items()}
    return trial_from_markers("synthetic", t, list(m), np.stack(list(m.values()), axis=1), height=1.70,
                              events=events)


# ----------------------------------------------------------------------------------------------------------
# contacts and phases
# ----------------------------------------------------------------------------------------------------------
def _match_events(truth, found, tol):
    """Largest |time error| over the true events, each matched to the nearest found one of its side and kind."""
    worst = 0.0
    for te, side, kind in truth:
        cand = [u for u, s, k in found if s == side and k == kind]
        assert cand, f"no {side} {kind} detected"
        worst = max(worst, min(abs(u - te) for u in cand))
    assert worst < tol, worst
    return worst


def test_phases_follow_the_events():
    trial = synthetic()
    # trial clock = synthetic clock (nothing trimmed): L strikes 1.1, 2.2; R offs 1.2, 2.3; R strikes 0.55, 1.65 ...
    t = np.array([0.1, 1.15, 1.3, 1.7, 2.0, 3.2])
    phase, covered = gs.phases(trial, t)
    assert phase.dtype == np.uint8
    assert list(covered) == [False, True, True, True, True, False]
    assert list(phase[1:5]) == [GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.LEFT_STANCE_RIGHT_SWING,
                                GaitPhase.RIGHT_DOUBLE_SUPPORT, GaitPhase.RIGHT_STANCE_LEFT_SWING]
    assert phase[0] == gs.PHASE_UNKNOWN
    # a missing event leaves its neighbourhood unknown rather than guessing
    ev = [e for e in trial.events if not (e[1] == "right" and e[2] == "off" and abs(e[0] - 1.2) < 1e-6)]
    phase, covered = gs.phases(trial, t, ev)
    assert not covered[1] and not covered[2] and covered[3]


def test_kinematic_contacts_match_the_true_ones():
    trial = synthetic()
    found = gs.detect_contacts(trial)
    _match_events(trial.events, found, 0.05)
    assert gs.foot_contacts(dataclasses.replace(trial, events=[])) == found
    assert gs.foot_contacts(trial) == trial.events


# ----------------------------------------------------------------------------------------------------------
# CoM
# ----------------------------------------------------------------------------------------------------------
def test_segmental_com_is_winters_weighted_sum():
    one = lambda *v: np.array([v], float)  # noqa: E731
    p = {"hip_left": one(0, 0.1, 0.9), "hip_right": one(0, -0.1, 0.9), "knee_left": one(0.05, 0.1, 0.5),
         "knee_right": one(0.05, -0.1, 0.5), "ankle_left": one(0, 0.1, 0.08), "ankle_right": one(0, -0.1, 0.08),
         "toe_left": one(0.16, 0.1, 0.02), "toe_right": one(0.16, -0.1, 0.02), "heel_left": one(-0.05, 0.1, 0.02),
         "heel_right": one(-0.05, -0.1, 0.02), "shoulder_left": one(0.02, 0.2, 1.45),
         "shoulder_right": one(0.02, -0.2, 1.45)}
    trial = LandmarkTrial("s", np.array([0.0]), p, height=1.7)
    thigh = 0.5 + 0.567 * 0.4  # z of the thigh CoM, 0.433 down from the hip
    shank = 0.5 - 0.433 * 0.42
    foot = (0.08 + 0.02) / 2
    hat = 0.9 + 0.626 * 0.55
    want_z = 0.678 * hat + 2 * (0.1 * thigh + 0.0465 * shank + 0.0145 * foot)
    want_x = 0.678 * 0.626 * 0.02 + 2 * (0.1 * 0.433 * 0.05 + 0.0465 * 0.567 * 0.05 + 0.0145 * 0.08)
    np.testing.assert_allclose(gs.segmental_com(trial)[0], [want_x, 0.0, want_z], atol=1e-12)
    # no shoulders: the HAT CoM 0.626 (0.818 - 0.530) H above the hips
    del p["shoulder_left"], p["shoulder_right"]
    hat = 0.9 + 0.626 * 0.288 * 1.7
    want_z = 0.678 * hat + 2 * (0.1 * thigh + 0.0465 * shank + 0.0145 * foot)
    assert gs.segmental_com(trial)[0, 2] == pytest.approx(want_z, abs=1e-12)


def test_height_and_foot_width_fallbacks():
    trial = synthetic()
    assert gs.body_height(trial) == 1.70
    est = gs.body_height(dataclasses.replace(trial, height=None))
    assert 1.4 < est < 2.0
    assert gs.foot_widths(trial) == pytest.approx({"left": 0.045, "right": 0.045}, abs=1e-4)
    no_mt5 = dataclasses.replace(trial, points={k: v for k, v in trial.points.items() if not k.startswith("mt5")})
    assert gs.foot_widths(no_mt5) == pytest.approx({"left": 0.055 * 1.7, "right": 0.055 * 1.7})


# ----------------------------------------------------------------------------------------------------------
# margins and statistics
# ----------------------------------------------------------------------------------------------------------
def test_margin_series_matches_the_margins_module():
    trial = synthetic()
    com = gs.segmental_com(trial)
    ms = gs.margin_series(trial, com, com_height=0.9)
    assert set(ms) >= {"t", "phase", "margin", "xcom_margin", "valid"}
    assert ms["valid"].sum() > 150 and np.all(np.isnan(ms["margin"][~ms["valid"]]))
    p = trial.points
    w = gs.foot_widths(trial)["left"]
    vel = np.gradient(com, trial.t, axis=0)
    for i in np.flatnonzero(ms["valid"])[::17]:
        feet = [((p[f"heel_{s}"][i, :2] + p[f"toe_{s}"][i, :2]) / 2) for s in ("left", "right")]
        length = float(np.hypot(*(p["toe_left"][i, :2] - p["heel_left"][i, :2])))
        bos = margins.base_of_support(int(ms["phase"][i]), feet[0], feet[1], length, w)
        assert ms["margin"][i] == pytest.approx(margins.signed_distance(com[i, :2], bos), abs=1e-9)
        xcom = margins.extrapolated_com(com[i, :2], vel[i, :2], 0.9)
        assert ms["xcom_margin"][i] == pytest.approx(margins.signed_distance(xcom, bos), abs=0.01)


def test_statistics_of_the_synthetic_walker():
    st = gs.gait_statistics(synthetic())
    assert st["speed"] == pytest.approx(V, abs=1e-6)
    assert st["cadence"] == pytest.approx(60 / STEP, abs=1e-6)
    assert st["step_length"] == pytest.approx(V * STEP, abs=1e-6)
    assert st["step_width_heel"] == pytest.approx(WIDTH, abs=1e-6)
    assert st["step_width_centre"] == pytest.approx(WIDTH, abs=1e-6)
    assert st["double_support"] == pytest.approx(100 * DS / STEP, abs=1e-6)
    assert st["n_steps"] == 4
    assert 0.6 * 2 * SWAY < st["com_sway_lateral"] < 2 * SWAY
    assert st["margin_ds_min"] > 0 and st["margin_ss_mean"] < st["margin_ds_mean"]
    assert st["xcom_margin_ss_min"] < st["margin_ss_min"]  # the XCoM runs ahead of the CoM
    # stance feet are still: the shank point moves only with the knee (half the pelvis speed), by the share
    # (0.35 - 0.07) / 0.38 of it (ankle 7 cm, knee 45 cm above the foot markers' floor), plus a little sway;
    # the filter's ringing at the trailing foot's lift-off (a jump in acceleration) takes off about 0.01
    want = 0.5 * V * (0.35 - 0.07) / 0.38
    assert st["shank_speed_ds_leading"] == pytest.approx(want, abs=0.015)
    assert st["shank_speed_ds_trailing"] == pytest.approx(want, abs=0.015)
    # cosine swing of 1.1 m in 0.45 s: peak pi * 1.1 / 0.9 = 3.84 m/s, a little less after the 6 Hz filter
    assert 3.5 < st["peak_foot_speed"] < 3.9
    assert all(isinstance(v, float) for v in st.values())


def test_shank_lean():
    st = gs.gait_statistics(synthetic(knee_lean_deg=10.0))
    assert st["shank_lean_deg"] == pytest.approx(10.0, abs=1e-6)
    assert st["shank_lean_midstance_deg"] == pytest.approx(10.0, abs=1e-6)
    back = gs.gait_statistics(synthetic(knee_lean_deg=-5.0))
    assert back["shank_lean_midstance_deg"] == pytest.approx(-5.0, abs=1e-6)


def test_statistics_without_events_or_contacts_are_nan():
    trial = synthetic(duration=0.5)
    st = gs.gait_statistics(dataclasses.replace(trial, events=[(0.3, "left", "strike")]))
    assert np.isnan(st["speed"]) and np.isnan(st["cadence"]) and st["n_steps"] == 0


# ----------------------------------------------------------------------------------------------------------
# real trials
# ----------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def real():
    if not (KTK.is_file() and RAJ.is_file()):
        pytest.skip("shared real recordings not present")
    k = read_c3d(KTK)
    r = read_trc(RAJ, height=static_height(RAJ_STATIC))
    return {"ktk": k, "ktk_kin": dataclasses.replace(k, events=[]), "raj_kin": r,
            "raj_grf": dataclasses.replace(r, events=grf_events(RAJ_GRF))}


@pytest.fixture(scope="module")
def real_stats(real):
    return {name: gs.gait_statistics(trial) for name, trial in real.items()}


@needs_real
def test_real_kinematic_contacts_agree_with_the_recorded_ones(real):
    # C3D: Vicon's force-plate Foot Strike / Foot Off; measured worst 0.041 s (heel strikes 35-41 ms early)
    _match_events(real["ktk"].events, gs.detect_contacts(real["ktk"]), 0.05)
    # Rajagopal: contacts from the vertical ground reaction force (20 N); measured worst 0.020 s
    _match_events(real["raj_grf"].events, gs.detect_contacts(real["raj_kin"]), 0.05)


@needs_real
def test_real_kineticstoolkit_walk(real_stats):
    st = real_stats["ktk"]
    # scripts/check_sim_realism.py measured 0.885 m/s (step length / step time), 0.492 m, 0.122 m, 107.8/min
    assert 0.85 < st["speed"] < 0.95
    assert st["step_length"] == pytest.approx(0.492, abs=0.01)
    assert st["step_width_heel"] == pytest.approx(0.122, abs=0.01)
    assert st["cadence"] == pytest.approx(107.8, abs=1.0)
    assert 22 < st["double_support"] < 32  # that script's 2 x mean DS / mean cycle gave 28 %
    assert st["n_steps"] == 3


@needs_real
@pytest.mark.parametrize("name", ["ktk", "ktk_kin", "raj_kin", "raj_grf"])
def test_real_statistics_are_plausible(real, real_stats, name):
    st, h = real_stats[name], real[name].height
    assert st["n_steps"] >= 2
    assert 0.5 < st["speed"] < 1.8
    assert 10 < st["double_support"] < 40
    assert 0.03 < st["step_width_heel"] < 0.25 and 0.03 < st["step_width_centre"] < 0.25
    assert 0.3 < st["step_length"] < 0.9 and 80 < st["cadence"] < 130
    assert 0.01 < st["com_sway_lateral"] < 0.08
    assert 0.45 * h < st["com_height"] < 0.6 * h
    assert st["margin_ds_mean"] > 0 and -0.3 < st["margin_ss_min"] < 0
    assert 2.0 < st["peak_foot_speed"] < 6.0
    assert st["shank_speed_ds_trailing"] > st["shank_speed_ds_leading"] > 0
    assert 5 < st["shank_lean_deg"] < 40


@needs_real
def test_real_margin_series_labels(real):
    ms = gs.margin_series(real["ktk"], gs.segmental_com(real["ktk"]))
    assert ms["valid"].sum() > 150
    labels = margins.label_frames(ms["margin"][ms["valid"]], ms["phase"][ms["valid"]])
    assert labels.dtype == np.uint8 and set(np.unique(labels)) <= {0, 1}


@needs_real
def test_print_real_statistics(real_stats):
    names = list(real_stats)
    print("\n\nreal gait statistics (ktk = kineticstoolkit C3D with its events, ktk_kin = its kinematic contacts;"
          "\n raj_kin = Rajagopal TRC, kinematic contacts; raj_grf = the same with contacts from its GRF file)")
    print(f"{'':28s}" + "".join(f"{n:>11s}" for n in names))
    for key in real_stats[names[0]]:
        print(f"{key:28s}" + "".join(f"{real_stats[n][key]:11.4f}" for n in names))
