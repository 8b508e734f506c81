"""Mocap readers: synthetic MOT/TRC/C3D files (frames, gaps, names, malformed files) and the shared real ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitstab_ros.sim.mocap import (JointAngleTrial, LandmarkTrial, MocapError, grf_events, hip_centres, load_trial,
                                    read_c3d, read_mot, read_trc, static_height, trial_from_markers)

from synthetic_gait import KTK, RAJ, RAJ_GRF, RAJ_STATIC, RATE, REAL, marker_name, needs_real, synthetic_walk  # noqa: F401

# walk -> lab: rows give lab X, Y, Z in walk coordinates (y up, walking along -z or -x; one mirrored)
LAB = {"y_up_minus_z": np.array([[0, -1, 0], [0, 0, 1], [-1, 0, 0]], float),
       "y_up_minus_x": np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]], float),
       "mirrored": np.array([[0, 1, 0], [0, 0, 1], [-1, 0, 0]], float)}
LAB_OFFSET = np.array([0.3, 0.05, 2.0])  # [m]


def write_trc(path: Path, t, markers: dict[str, np.ndarray], lab=LAB["y_up_minus_z"], units="mm"):
    """A TRC file of ``markers`` (walk frame, metres) in a lab frame; NaN written as empty fields, (0, 0, 0)
    kept as zeros."""
    scale = {"mm": 1000.0, "m": 1.0}[units]
    names = list(markers)
    data = np.stack([(markers[n] @ lab.T + LAB_OFFSET) * scale for n in names], axis=1)  # (N, M, 3)
    data[np.stack([np.all(markers[n] == 0.0, axis=1) for n in names], axis=1)] = 0.0  # lost markers stay (0, 0, 0)
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{RATE:.1f}\t{RATE:.1f}\t{len(t)}\t{len(names)}\t{units}\t{RATE:.1f}\t1\t{len(t)}",
             "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t\t",
             "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(names)) for a in "XYZ"), ""]
    for i, ti in enumerate(t):
        vals = ["" if not np.isfinite(v) else f"{v:.7g}" if units == "m" else f"{v:.4f}" for v in data[i].ravel()]
        lines.append(f"{i + 1}\t{ti:.5f}\t" + "\t".join(vals))
    path.write_text("\n".join(lines) + "\n")
    return path


def to_markers(pts: dict, scheme="pig", drop=()) -> dict:
    return {marker_name(k, scheme): v.copy() for k, v in pts.items() if k not in drop}


# ----------------------------------------------------------------------------------------------------------
# TRC: frames, names, gaps
# ----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("lab", ["y_up_minus_z", "y_up_minus_x"])
@pytest.mark.parametrize("scheme", ["pig", "raj"])
def test_trc_frame_normalisation(tmp_path, lab, scheme):
    t, pts, _ = synthetic_walk()
    trial = read_trc(write_trc(tmp_path / "w.trc", t, to_markers(pts, scheme), LAB[lab]), height=1.7)
    assert isinstance(trial, LandmarkTrial) and trial.height == 1.7
    assert trial.t[0] == 0.0 and trial.rate == pytest.approx(RATE)
    pelvis0 = np.mean([pts[k][0] for k in ("asis_left", "asis_right", "psis_left", "psis_right")], axis=0)
    origin = np.array([pelvis0[0], pelvis0[1], 0.02])  # x, y at the pelvis start; floor at the foot markers
    for k in ("heel_left", "toe_right", "knee_left", "shoulder_right", "mt5_left"):
        np.testing.assert_allclose(trial.points[k], pts[k] - origin, atol=2e-6)
    # pelvis is the mean of the four pelvis markers, and progression is +x
    assert np.ptp(trial.points["pelvis"][:, 0]) > 3.0 and trial.points["pelvis"][-1, 0] > 3.0
    np.testing.assert_allclose(trial.points["pelvis"][0, :2], 0.0, atol=1e-6)
    assert np.percentile(np.concatenate([trial.points[k][:, 2] for k in ("heel_left", "toe_left")]), 2) \
        == pytest.approx(0.0, abs=1e-6)
    # hip centres: below and behind the ASIS midpoint, inside the ASIS width, left at +y
    hl, hr = trial.points["hip_left"], trial.points["hip_right"]
    mid = (trial.points["asis_left"] + trial.points["asis_right"]) / 2
    assert np.all(hl[:, 1] > 0.05) and np.all(hr[:, 1] < -0.05) and np.all(hl[:, 1] < 0.12)
    assert np.all(hl[:, 2] < mid[:, 2] - 0.05) and np.all(hl[:, 0] < mid[:, 0])


def test_hip_centres_follow_harrington():
    """PW = 0.24, PD = 0.17 -> x = -0.24 PD - 0.0099, y = -0.30 PW - 0.0109, z = +-(0.33 PW + 0.0073)."""
    one = lambda *v: np.array([v], float)  # noqa: E731
    pts = {"asis_left": one(0.0, 0.12, 1.0), "asis_right": one(0.0, -0.12, 1.0),
           "psis_left": one(-0.17, 0.05, 1.0), "psis_right": one(-0.17, -0.05, 1.0)}
    h = hip_centres(pts)
    want_x, want_z = -0.24 * 0.17 - 0.0099, 1.0 - 0.30 * 0.24 - 0.0109
    np.testing.assert_allclose(h["hip_left"][0], [want_x, 0.33 * 0.24 + 0.0073, want_z], atol=1e-12)
    np.testing.assert_allclose(h["hip_right"][0], [want_x, -(0.33 * 0.24 + 0.0073), want_z], atol=1e-12)
    sacral = hip_centres({**{k: v for k, v in pts.items() if k.startswith("asis")}, "sacrum": one(-0.17, 0.0, 1.0)})
    np.testing.assert_allclose(sacral["hip_left"], h["hip_left"], atol=1e-12)


def test_mirrored_recording_is_refused(tmp_path):
    t, pts, _ = synthetic_walk()
    path = write_trc(tmp_path / "m.trc", t, to_markers(pts), LAB["mirrored"])
    with pytest.raises(MocapError, match="mirrored"):
        read_trc(path)


def test_names_are_case_insensitive_with_prefixes_and_sacrum(tmp_path):
    t, pts, _ = synthetic_walk()
    m = {f"Subject:{k.lower()}": v for k, v in to_markers(pts, drop=("psis_left", "psis_right")).items()}
    m["Subject:SACR"] = (pts["psis_left"] + pts["psis_right"]) / 2
    trial = read_trc(write_trc(tmp_path / "p.trc", t, m))
    assert "sacrum" in trial.points and "psis_left" not in trial.points
    assert {"hip_left", "hip_right", "pelvis", "shoulder_left", "mt5_right"} <= set(trial.points)


def test_missing_landmarks_are_listed(tmp_path):
    t, pts, _ = synthetic_walk()
    path = write_trc(tmp_path / "x.trc", t, to_markers(pts, drop=("knee_right", "heel_left", "psis_left")))
    with pytest.raises(MocapError) as e:
        read_trc(path)
    msg = str(e.value)
    assert "x.trc" in msg
    for lm, marker in (("knee_right", "RKNE"), ("knee_right", "R.Knee"), ("heel_left", "LHEE"),
                       ("heel_left", "L.Heel"), ("sacrum", "SACR")):
        assert lm in msg and marker in msg
    assert "knee_left" not in msg and "shoulder" not in msg  # present / optional


def test_short_gaps_are_interpolated(tmp_path):
    t, pts, _ = synthetic_walk()
    m = to_markers(pts)
    m["LASI"][100:105] = np.nan  # 0.05 s of empty fields
    m["RSHO"][50:58] = 0.0  # 0.08 s of zeros (the C3D/TRC convention for a lost marker)
    trial = read_trc(write_trc(tmp_path / "g.trc", t, m))
    ref = read_trc(write_trc(tmp_path / "r.trc", t, to_markers(pts)))
    assert np.all(np.isfinite(trial.points["asis_left"]))
    np.testing.assert_allclose(trial.points["asis_left"], ref.points["asis_left"], atol=1e-3)
    np.testing.assert_allclose(trial.points["shoulder_right"], ref.points["shoulder_right"], atol=1e-3)


def test_long_gap_in_a_required_marker_is_an_error(tmp_path):
    t, pts, _ = synthetic_walk()
    m = to_markers(pts)
    m["RANK"][100:130] = np.nan  # 0.3 s
    with pytest.raises(MocapError, match=r"ankle_right.*RANK.*0\.30 s"):
        read_trc(write_trc(tmp_path / "g.trc", t, m))
    m = to_markers(pts)
    m["LSHO"][100:130] = np.nan  # optional: kept, the gap stays NaN
    trial = read_trc(write_trc(tmp_path / "o.trc", t, m))
    assert np.isnan(trial.points["shoulder_left"][100:130]).all()
    assert np.isfinite(trial.points["shoulder_left"][:100]).all()


def test_ends_without_a_required_marker_are_trimmed(tmp_path):
    t, pts, events = synthetic_walk()
    m = to_markers(pts)
    m["LTOE"][:20] = np.nan  # not yet seen for 0.2 s
    m["RHEE"][-15:] = np.nan
    trial = trial_from_markers("trim", t, list(m), np.stack(list(m.values()), axis=1), events=events)
    assert len(trial.t) == len(t) - 35 and trial.t[0] == 0.0
    assert trial.events[0][0] == pytest.approx(events[0][0] - 0.2)
    assert all(0.0 <= e[0] <= trial.t[-1] for e in trial.events)


def test_trc_in_metres_and_load_trial_dispatch(tmp_path):
    t, pts, _ = synthetic_walk()
    mm = load_trial(write_trc(tmp_path / "a.trc", t, to_markers(pts)))
    m = load_trial(write_trc(tmp_path / "b.trc", t, to_markers(pts), units="m"))
    np.testing.assert_allclose(m.points["knee_left"], mm.points["knee_left"], atol=1e-5)
    with pytest.raises(MocapError, match="unknown recording type"):
        load_trial(tmp_path / "c.csv")


def test_malformed_trc(tmp_path):
    p = tmp_path / "bad.trc"
    p.write_text("hello\n")
    with pytest.raises(MocapError, match="bad.trc"):
        read_trc(p)
    t, pts, _ = synthetic_walk(duration=1.0)
    good = write_trc(tmp_path / "g.trc", t, to_markers(pts)).read_text().splitlines()
    good[8] = good[8].replace("\t", "\tx", 3)
    p.write_text("\n".join(good))
    with pytest.raises(MocapError, match="not numeric"):
        read_trc(p)


# ----------------------------------------------------------------------------------------------------------
# MOT
# ----------------------------------------------------------------------------------------------------------
MOT = ("tiny_gait{pad}\nversion=1{pad}\nnRows=4{pad}\nnColumns=4{pad}\ninDegrees={deg}{pad}\nendheader{pad}\n"
       "time\tknee_angle_r\tpelvis_tx\tpelvis_ty\n"
       "0\t0\t0.0\t0.95\n0.01\t30\t0.01\t0.96\n0.02\t-45\t0.02\t0.97\n0.03\t90\t0.03\t0.96\n")


@pytest.mark.parametrize("pad", ["", "\t\t\t"])
def test_read_mot_degrees_and_translations(tmp_path, pad):
    p = tmp_path / "a.mot"
    p.write_text(MOT.format(deg="yes", pad=pad))
    m = read_mot(p)
    assert isinstance(m, JointAngleTrial) and m.name == "tiny_gait"
    np.testing.assert_allclose(m.t, [0, 0.01, 0.02, 0.03])
    np.testing.assert_allclose(m.angles["knee_angle_r"], np.radians([0, 30, -45, 90]))
    assert set(m.translations) == {"pelvis_tx", "pelvis_ty"} and "pelvis_ty" not in m.angles
    np.testing.assert_allclose(m.translations["pelvis_ty"], [0.95, 0.96, 0.97, 0.96])  # metres, never converted
    p.write_text(MOT.format(deg="no", pad=pad))
    np.testing.assert_allclose(read_mot(p).angles["knee_angle_r"], [0, 30, -45, 90])
    assert isinstance(load_trial(p), JointAngleTrial)


@pytest.mark.parametrize("text, match", [
    (MOT.format(deg="yes", pad="").replace("endheader\n", ""), "endheader"),
    (MOT.format(deg="yes", pad="").replace("0.02\t-45\t0.02\t0.97", "0.02\t-45\t0.02"), "3 values"),
    (MOT.format(deg="yes", pad="").replace("-45", "n/a"), "not numeric"),
    ("a\ninDegrees=yes\nendheader\ntime\tknee_angle_r\n0\t1\n0.01\t2\n", "at least 3"),
    (MOT.format(deg="yes", pad="").replace("time\t", "t\t"), "time"),
])
def test_read_mot_malformed(tmp_path, text, match):
    p = tmp_path / "bad.mot"
    p.write_text(text)
    with pytest.raises(MocapError, match=match):
        read_mot(p)


# ----------------------------------------------------------------------------------------------------------
# C3D (written with ezc3d)
# ----------------------------------------------------------------------------------------------------------
def test_c3d_events_height_and_zip(tmp_path):
    ezc3d = pytest.importorskip("ezc3d")
    import zipfile

    t, pts, events = synthetic_walk()
    m = to_markers(pts)
    names = list(m)
    lab = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)  # Vicon-like: z up, walking along -y
    xyz = np.stack([(m[n] @ lab.T + [1.0, 2.0, 0.0]) * 1000.0 for n in names], axis=1)  # (N, M, 3) mm
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    pts4 = np.ones((4, len(names), len(t)))
    pts4[:3] = np.transpose(xyz, (2, 1, 0))
    c["data"]["points"] = pts4
    c.add_parameter("PROCESSING", "Height", [1712.0])
    c.add_parameter("PROCESSING", "Bodymass", [66.5])
    ev = [e for e in events if e[0] < 2.5]
    c.add_parameter("EVENT", "USED", [len(ev)])
    c.add_parameter("EVENT", "TIMES", np.array([[0.0] * len(ev), [e[0] for e in ev]]))
    c.add_parameter("EVENT", "CONTEXTS", [e[1].capitalize() for e in ev])
    c.add_parameter("EVENT", "LABELS", ["Foot Strike" if e[2] == "strike" else "Foot Off" for e in ev])
    path = tmp_path / "w.c3d"
    c.write(str(path))
    with zipfile.ZipFile(tmp_path / "w.c3d.zip", "w") as z:
        z.write(path, "inner/w.c3d")
    for trial in (read_c3d(path), load_trial(tmp_path / "w.c3d.zip")):
        assert trial.height == pytest.approx(1.712) and trial.mass == pytest.approx(66.5)
        assert [(s, k) for _, s, k in trial.events] == [(s, k) for _, s, k in ev]
        np.testing.assert_allclose([e[0] for e in trial.events], [e[0] for e in ev], atol=1e-5)
        assert trial.points["heel_left"][:, 1].mean() > trial.points["heel_right"][:, 1].mean()
        assert trial.points["pelvis"][-1, 0] > 3.0
    assert read_c3d(path, height=1.6).height == 1.6


# ----------------------------------------------------------------------------------------------------------
# real recordings
# ----------------------------------------------------------------------------------------------------------
@needs_real
def test_real_marker_trials_load():
    k = read_c3d(KTK)
    assert k.height == pytest.approx(1.639) and k.mass == pytest.approx(73.4, abs=0.01)
    assert len(k.t) == 221 and k.rate == pytest.approx(100.0)
    assert [(s, kind) for _, s, kind in k.events][:2] == [("right", "strike"), ("left", "off")]
    assert k.events[0][0] == pytest.approx(1.6605 - 1.52, abs=1e-4)  # capture clock -> trial clock
    h = static_height(RAJ_STATIC)
    r = read_trc(RAJ, height=h)
    assert len(r.t) == 238 and r.height == h
    for trial in (k, r):
        assert 1.5 <= trial.height <= 1.9
        p = trial.points
        assert p["pelvis"][-1, 0] - p["pelvis"][0, 0] > 1.5  # walked forward along +x
        assert abs(p["pelvis"][-1, 1] - p["pelvis"][0, 1]) < 0.05  # and straight
        assert 0.75 < np.median(p["pelvis"][:, 2]) < 1.1
        for part in ("heel", "knee", "hip", "asis"):
            assert np.mean(p[f"{part}_left"][:, 1]) > np.mean(p[f"{part}_right"][:, 1])
        feet = np.concatenate([p[f"{m}_{s}"][:, 2] for m in ("heel", "toe") for s in ("left", "right")])
        assert np.percentile(feet, 2) == pytest.approx(0.0, abs=1e-9)
        assert 0.15 < np.median(np.linalg.norm(p["hip_left"] - p["hip_right"], axis=1)) < 0.25


@needs_real
def test_real_static_hip_centres_near_the_files_own():
    """The static trial carries hip centres (R_HJC, L_HJC) made by the data's authors: Harrington's regression
    lands within 5 cm of them (3.2 and 3.8 cm measured)."""
    static = read_trc(RAJ_STATIC)
    from gaitstab_ros.sim.mocap import _read_trc_markers, walk_frame  # noqa: PLC0415

    t, names, xyz = _read_trc_markers(RAJ_STATIC)
    lab = {k: xyz[:, names.index(n)] for k, n in (("asis_left", "L.ASIS"), ("asis_right", "R.ASIS"),
           ("psis_left", "L.PSIS"), ("psis_right", "R.PSIS"), ("heel_left", "L.Heel"), ("heel_right", "R.Heel"),
           ("toe_left", "L.Toe"), ("toe_right", "R.Toe"), ("knee_left", "L.Knee"), ("knee_right", "R.Knee"))}
    r, o = walk_frame(lab)
    for side, name in (("left", "L_HJC"), ("right", "R_HJC")):
        theirs = (xyz[:, names.index(name)] - o) @ r.T
        err = np.linalg.norm(static.points[f"hip_{side}"] - theirs, axis=1)
        assert np.median(err) < 0.05


@needs_real
def test_real_static_height():
    h = static_height(RAJ_STATIC)
    assert 1.8 < h < 1.9  # shoulder markers 1.53 m above the foot markers / 0.818


@needs_real
def test_real_mot_files():
    normal = read_mot(REAL / "opensim" / "normal.mot")
    assert len(normal.t) == 51 and len(normal.angles) == 16 and set(normal.translations) == {"pelvis_ty"}
    knee = {}
    for n in ("normal", "crouch1", "crouch2", "crouch3", "crouch4"):
        m = read_mot(REAL / "opensim" / f"{n}.mot")
        assert m.t[0] == 0.0 and np.all(np.diff(m.t) > 0)
        knee[n] = -m.angles["knee_angle_r"]  # OpenSim knee angle is negative in flexion
        assert 0.8 < knee[n].max() < 1.7  # peak swing flexion 45-95 deg, in radians
    assert knee["crouch4"].min() > knee["normal"].min() + np.radians(20)  # crouch: never straightens


@needs_real
def test_real_grf_events():
    ev = grf_events(RAJ_GRF)
    assert [(s, k) for _, s, k in ev] == [("right", "strike"), ("left", "strike"), ("right", "off"),
                                         ("right", "strike"), ("left", "off"), ("right", "off")]
    assert ev[0][0] == pytest.approx(0.268, abs=0.002)
