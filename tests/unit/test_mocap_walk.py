"""Real motion capture replayed at the rollator (``gaitstab simulate --from-mocap``): a synthetic marker walk
(always) and the shared real trials (skipped without ../shared)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.cli import main
from gaitstab_ros.sim import gaitstats
from gaitstab_ros.sim import mocap_walk as mw
from gaitstab_ros.sim.mocap import MocapError, grf_events, read_trc, trial_from_markers
from gaitstab_ros.sim.profiles import make_subject
from gaitstab_ros.sim.session import SensorSetup, ground_truth
from gaitstab_ros.sim.walker import SampledWalk
from gaitstab_ros.types import GaitPhase

from synthetic_gait import KTK, RAJ, RAJ_GRF, REAL, marker_name, needs_real, synthetic_walk

LASER_X = SensorSetup().rollator.laser.x
DS_PHASES = (GaitPhase.LEFT_DOUBLE_SUPPORT, GaitPhase.RIGHT_DOUBLE_SUPPORT)
MOT_NORMAL = REAL / "opensim" / "normal.mot"


def _write_trc(path: Path, t, markers: dict[str, np.ndarray]) -> Path:
    """A TRC file (metres, the walk frame as lab frame) of ``markers`` {marker name: (N, 3)}."""
    names = list(markers)
    data = np.stack([markers[n] for n in names], axis=1).reshape(len(t), -1)
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"100.0\t100.0\t{len(t)}\t{len(names)}\tm\t100.0\t1\t{len(t)}",
             "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t\t",
             "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(names)) for a in "XYZ"), ""]
    lines += [f"{i + 1}\t{ti:.5f}\t" + "\t".join(f"{v:.6f}" for v in row) for i, (ti, row) in enumerate(zip(t, data))]
    path.write_text("\n".join(lines) + "\n")
    return path


def _synthetic_markers(drop=()):
    t, pts, events = synthetic_walk(duration=4.4)
    return t, {marker_name(k, "raj"): v for k, v in pts.items() if k.rsplit("_", 1)[0] not in drop}, events


def _ds_share(phase) -> float:
    return float(np.isin(phase, DS_PHASES).mean())


def _check_walk(walk, tol_leg=1.02):
    """What the session needs of any walk: the KinematicWalk API on a 10 ms grid from 0, legs within reach."""
    n = len(walk.t)
    assert walk.t[0] == 0.0 and np.allclose(np.diff(walk.t), 0.01)
    for k in [f"{p}_{s}" for p in ("hip", "knee", "ankle", "heel", "ball", "toe", "shoulder") for s in ("left", "right")] \
            + ["pelvis", "neck", "nose"]:
        assert walk.points[k].shape == (n, 3) and np.all(np.isfinite(walk.points[k])), k
    assert walk.com3.shape == (n, 3) and walk.com_vel.shape == (n, 2) and walk.rollator.shape == (n, 2)
    assert walk.contact.shape == (n, 2) and walk.hands_on.all() and not walk.events.any()
    b = walk.subject.body
    for s in ("left", "right"):
        hip, knee, ankle = (walk.points[f"{p}_{s}"] for p in ("hip", "knee", "ankle"))
        leg = np.median(np.linalg.norm(hip - knee, axis=1) + np.linalg.norm(knee - ankle, axis=1))
        d = np.linalg.norm(hip - ankle, axis=1)
        assert d.max() <= tol_leg * leg and d.max() <= 1.02 * (b.thigh_length + b.shank_length), s
        # the neck above the shoulders above the pelvis, the nose above the neck
        assert np.all(walk.points["neck"][:, 2] > walk.points[f"shoulder_{s}"][:, 2] - 0.02)
    assert np.all(walk.points["nose"][:, 2] > walk.points["neck"][:, 2])
    assert 0.45 * b.height < walk.com_height < 0.62 * b.height


def _check_geometry(walk, gt, distance=0.55):
    """The CoM ``distance`` behind the laser on average (0.4-0.7 m always), the shanks 0.3-1.0 m behind it;
    the rollator keeps the walker's mean speed."""
    behind = LASER_X - gt.com[:, 0]
    assert abs(behind.mean() - distance) < 0.03 and 0.4 < behind.min() and behind.max() < 0.7
    sh = LASER_X - gt.shank[..., 0]
    assert 0.3 < sh.min() and sh.max() < 1.0
    v = (walk.com3[-1, 0] - walk.com3[0, 0]) / walk.t[-1]
    assert abs(np.mean(walk.rollator_vel) - v) < 0.08
    return behind, sh, v


# ----------------------------------------------------------------------------------------------------------
# synthetic walk: always runs
# ----------------------------------------------------------------------------------------------------------
def test_synthetic_trial_walk_phases_speed_geometry():
    t, markers, events = _synthetic_markers()
    xyz = np.stack(list(markers.values()), axis=1)
    trial = trial_from_markers("synthetic", t, list(markers), xyz, height=1.75, events=events)
    walk = mw.walk_from_trial(trial, make_subject("syn", "healthy", 1.75, 70.0), LASER_X)
    _check_walk(walk, tol_leg=1.08)  # the synthetic legs are not rigid: the hip-ankle distance varies by 7 %
    tt = np.arange(0.0, walk.t[-1], 1 / 35.7)
    gt = ground_truth(walk, tt, SensorSetup(camera_enabled=False))
    assert set(np.unique(gt.phase)) == set(int(p) for p in GaitPhase)
    # the ground-truth phase is the one the contacts give (gaitstats.phases) wherever they define one
    ref, covered = gaitstats.phases(trial, t=tt)
    assert covered.mean() > 0.7
    assert np.mean(gt.phase[covered] == ref[covered]) > 0.97
    # synthetic double supports: 0.10 s per 0.55 s step
    assert abs(_ds_share(gt.phase[covered]) - 0.10 / 0.55) < 0.03
    _, _, v = _check_geometry(walk, gt)
    assert abs(v - 1.0) < 0.05


def test_contact_series_and_first_phase():
    t = np.round(np.arange(0.0, 2.0, 0.01), 9)
    # starts in left single support: the right foot strikes first at 0.3
    c = mw.contact_series([(0.3, "right", "strike"), (0.45, "left", "off"), (0.9, "left", "strike"),
                           (1.05, "right", "off")], t)
    assert c[0].tolist() == [True, False] and c[35].tolist() == [True, True] and c[50].tolist() == [False, True]
    walk_like = SampledWalk()
    walk_like.t, walk_like.strikes = t, mw.strikes_from_contact(c, t)
    ph = walk_like.phase_at(np.array([0.0, 0.35, 0.6, 0.95, 1.2]))
    assert ph.tolist() == [GaitPhase.LEFT_STANCE_RIGHT_SWING, GaitPhase.RIGHT_DOUBLE_SUPPORT,
                           GaitPhase.RIGHT_STANCE_LEFT_SWING, GaitPhase.LEFT_DOUBLE_SUPPORT,
                           GaitPhase.LEFT_STANCE_RIGHT_SWING]


def test_cli_synthetic_trc_bag_and_manifest(tmp_path):
    t, markers, _ = _synthetic_markers()
    trc = _write_trc(tmp_path / "syn walk.trc", t, markers)
    out = tmp_path / "out"
    assert main(["simulate", "--out", str(out), "--from-mocap", str(trc), "--height", "1.75", "--no-camera",
                 "--quiet"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    s = m["subjects"][0]
    assert s["bag"] == "syn_walk_healthy" and (out / s["bag"]).is_dir()
    assert s["topics"]["/scan"] == s["lrf_frames"] > 140 and s["camera_frames"] == 0
    assert m["mocap"]["kind"] == "markers" and m["mocap"]["height"] == 1.75
    assert abs(m["mocap"]["mean_speed"] - 1.0) < 0.05
    assert all(s["phase_counts"][p.name] > 0 for p in GaitPhase)


def test_cli_trc_without_heels_names_them(tmp_path, capsys):
    t, markers, _ = _synthetic_markers(drop=("heel",))
    trc = _write_trc(tmp_path / "noheel.trc", t, markers)
    assert main(["simulate", "--out", str(tmp_path / "o"), "--from-mocap", str(trc), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "noheel.trc" in err and "heel_left" in err and "heel_right" in err and "L.Heel" in err


def test_cli_option_clashes_and_bad_files(tmp_path, capsys):
    mot = tmp_path / "x.mot"
    mot.write_text("x\nversion=1\ninDegrees=yes\nendheader\ntime\thip_flexion_r\tknee_angle_r\n"
                   + "".join(f"{i / 100:.2f}\t{i}\t{-i}\n" for i in range(10)))
    cases = [(["--from-mocap", str(mot), "--profile", "healthy"], "--from-mocap takes no --profile"),
             (["--height", "1.7"], "--height goes with --from-mocap"),
             (["--from-mocap", str(mot)], "give one (--height H"),
             (["--from-mocap", str(mot), "--height", "1.7"], "missing joint angles: hip_flexion_l"),
             (["--from-mocap", str(tmp_path / "none.trc")], "no such file"),
             (["--from-mocap", str(mot), "--height", "17"], "not a body height")]
    for extra, text in cases:
        assert main(["simulate", "--out", str(tmp_path / "o"), "--quiet", *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and text in err, (extra, err)


# ----------------------------------------------------------------------------------------------------------
# the shared real trials
# ----------------------------------------------------------------------------------------------------------
@needs_real
def test_rajagopal_trc_bag(tmp_path):
    """The real Rajagopal walk (force-plate contacts completed by Zeni's detection) through scans and camera."""
    trc = RAJ
    manifest, s = mw.simulate_mocap(trc, tmp_path, seed=1)
    assert s.topics["/scan"] == s.lrf_frames > 70 and s.topics["/camera/depth/image_raw"] > 20
    assert s.topics["/ground_truth/margin"] == s.lrf_frames
    gt = s._gt
    walk, _ = mw.load_walk(trc, laser_x=LASER_X)
    _check_walk(walk)
    assert set(np.unique(gt.phase)) == set(int(p) for p in GaitPhase)
    trial = read_trc(trc)
    trial.events = grf_events(RAJ_GRF)
    trial_contacts = mw.trial_contacts(trial)
    # the force plates' contacts are kept as they are
    file_walk = mw.walk_from_trial(trial, walk.subject, LASER_X)
    strikes = [(st.t, st.side) for st in file_walk.strikes]
    for te, side, kind in trial.events:
        if kind == "strike":
            assert any(abs(ts - te) <= 0.011 and sd == ("left", "right").index(side) for ts, sd in strikes)
    ph_file = ground_truth(file_walk, gt.t, SensorSetup(camera_enabled=False)).phase
    ref, covered = gaitstats.phases(trial, t=gt.t, contacts=trial_contacts)
    assert covered.mean() > 0.7 and np.mean(ph_file[covered] == ref[covered]) > 0.97
    # on the force plates' own spans: the same phases and the same double-support share within a few points
    ref_fp, cov_fp = gaitstats.phases(trial, t=gt.t)
    assert cov_fp.mean() > 0.25
    assert abs(_ds_share(ph_file[cov_fp]) - _ds_share(ref_fp[cov_fp])) < 0.03
    assert 0.25 < _ds_share(ph_file) < 0.40   # 1.25 m/s, 0.17-0.20 s double supports, 1.14 s stride
    _, _, v = _check_geometry(walk, gt)
    assert 1.15 < v < 1.35
    assert manifest["mocap"]["height_from"] == "leg length"


@needs_real
def test_kineticstoolkit_c3d_zip_walk():
    walk, info = mw.load_walk(KTK, laser_x=LASER_X)
    _check_walk(walk)
    assert info["height"] == pytest.approx(1.639) and info["file_events"] == 8
    assert "trunk upright" in walk.cycle  # lower-limb markers only
    gt = ground_truth(walk, np.arange(0.0, walk.t[-1], 1 / 35.7), SensorSetup(camera_enabled=False))
    assert set(np.unique(gt.phase)) == set(int(p) for p in GaitPhase)
    from gaitstab_ros.sim.mocap import read_c3d
    trial = read_c3d(KTK)
    ref, covered = gaitstats.phases(trial, t=gt.t)
    assert covered.mean() > 0.75
    assert np.mean(gt.phase[covered] == ref[covered]) > 0.97
    assert abs(_ds_share(gt.phase[covered]) - _ds_share(ref[covered])) < 0.02
    _, _, v = _check_geometry(walk, gt)
    assert 0.8 < v < 1.0


@needs_real
def test_normal_mot_repeated_cycle():
    walk, info = mw.load_walk(MOT_NORMAL, height=1.70, laser_x=LASER_X)
    _check_walk(walk)
    assert info["kind"] == "joint angles" and walk.t[-1] >= 9.99 and "10 cycles" in walk.cycle
    gt = ground_truth(walk, np.arange(0.0, walk.t[-1], 1 / 35.7), SensorSetup(camera_enabled=False))
    assert set(np.unique(gt.phase)) == set(int(p) for p in GaitPhase)
    assert 0.2 < _ds_share(gt.phase) < 0.36
    for k, s in enumerate(("left", "right")):
        low = np.minimum.reduce([walk.points[f"{p}_{s}"][:, 2] for p in ("heel", "ball", "toe")])
        c = walk.contact[:, k]
        assert np.percentile(np.abs(low[c]), 95) < 0.02 and low[~c].max() > 0.04  # stands on, swings over the floor
        assert 0.55 < c.mean() < 0.72
    _, _, v = _check_geometry(walk, gt)
    assert 1.0 < v < 1.6
    with pytest.raises(MocapError, match="give one"):
        mw.load_walk(MOT_NORMAL)
