"""CoM geometry against hand-computed values: back-projection, camera extrinsics, depth lookup, keypoint
mapping, body model, and a whole detection on a synthetic scene."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from gaitstab_ros.lab.com import synthetic as S
from gaitstab_ros.com.body_model import EllipsoidBodyModel
from gaitstab_ros.com.depth import DepthLookup, back_project, depth_to_metres, lift_keypoints, project, robust_depth
from gaitstab_ros.com.keypoints import KEYPOINT_NAMES, MEDIAPIPE_INDEX, TORSO_KEYPOINTS, from_mediapipe
from gaitstab_ros.com.measurement import ComMeasurer, MeasurementConfig, Rejection
from gaitstab_ros.messages.camera import depth_from_msg, intrinsics_from_msg, keypoints_from_msg, rgb_from_msg
from gaitstab_ros.com.transforms import CameraExtrinsics, rotation_rpy
from gaitstab_ros.com.types import CameraIntrinsics, KeypointFrame

K = CameraIntrinsics(fx=500.0, fy=400.0, cx=319.5, cy=239.5, width=640, height=480)


# -- back-projection --------------------------------------------------------------------------------------
@pytest.mark.parametrize("u, v, z, expected", [
    (320.0, 240.0, 2.0, (0.0, 0.0, 2.0)),         # centre of the principal pixel (corner-origin 320, 240)
    (420.0, 240.0, 2.0, (0.4, 0.0, 2.0)),         # 100 px right at fx 500, 2 m: 0.4 m right
    (320.0, 140.0, 1.0, (0.0, -0.25, 1.0)),       # 100 px up at fy 400, 1 m: 0.25 m up (y down)
    (0.0, 0.0, 1.0, (-0.64, -0.6, 1.0)),          # the image's top-left corner
])
def test_back_projection_hand_values(u, v, z, expected):
    np.testing.assert_allclose(back_project(u, v, z, K)[0], expected, atol=1e-12)


def test_projection_inverts_back_projection():
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [640, 480], (50, 2))
    z = rng.uniform(0.3, 3.0, 50)
    np.testing.assert_allclose(project(back_project(uv[:, 0], uv[:, 1], z, K), K), uv, atol=1e-9)


# -- extrinsics -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("position, rpy, p_optical, expected", [
    # camera looking back (yaw pi) at 0.9 m: straight ahead 0.6 m is 0.6 m behind it
    ((0.1, 0.0, 0.9), (0.0, 0.0, math.pi), (0.0, 0.0, 0.6), (-0.5, 0.0, 0.9)),
    # image right (optical +x) of a backward camera is the robot's left (+y)
    ((0.1, 0.0, 0.9), (0.0, 0.0, math.pi), (0.1, 0.0, 0.6), (-0.5, 0.1, 0.9)),
    # image down (optical +y) is down (-z)
    ((0.1, 0.0, 0.9), (0.0, 0.0, math.pi), (0.0, 0.2, 0.6), (-0.5, 0.0, 0.7)),
    # forward camera, pitched down 30 deg: 1 m along the axis is (cos 30, 0, -sin 30)
    ((0.0, 0.0, 1.0), (0.0, math.pi / 6, 0.0), (0.0, 0.0, 1.0), (math.sqrt(3) / 2, 0.0, 0.5)),
    # backward camera pitched up 30 deg (negative pitch): (-cos 30, 0, +sin 30)
    ((0.0, 0.0, 1.0), (0.0, -math.pi / 6, math.pi), (0.0, 0.0, 1.0), (-math.sqrt(3) / 2, 0.0, 1.5)),
    # camera looking left (yaw +90 deg): the axis is +y and image right is forward (+x)
    ((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), (1.0, 0.0, 2.0), (1.0, 2.0, 0.0)),
])
def test_optical_to_base_hand_values(position, rpy, p_optical, expected):
    ext = CameraExtrinsics(position, rpy)
    np.testing.assert_allclose(ext.optical_to_base(np.array(p_optical)), expected, atol=1e-12)
    np.testing.assert_allclose(ext.base_to_optical(np.array(expected)), p_optical, atol=1e-12)


def test_rotations_are_proper():
    rng = np.random.default_rng(1)
    for rpy in rng.uniform(-math.pi, math.pi, (20, 3)):
        R = CameraExtrinsics((0, 0, 0), tuple(rpy)).rotation
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation_rpy(0, 0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


# -- depth ------------------------------------------------------------------------------------------------
def test_depth_to_metres_marks_holes():
    raw = np.array([[0, 1000], [2500, 65535]], dtype=np.uint16)
    m = depth_to_metres(raw, "16UC1")
    assert np.isnan(m[0, 0]) and m[0, 1] == pytest.approx(1.0) and m[1, 0] == pytest.approx(2.5)
    f = depth_to_metres(np.array([[0.0, np.nan], [np.inf, 1.25]], dtype=np.float32), "32FC1")
    assert np.isnan(f[:, 0]).all() and np.isnan(f[0, 1]) and f[1, 1] == pytest.approx(1.25)
    with pytest.raises(ValueError, match="encoding"):
        depth_to_metres(raw, "rgb8")


def test_robust_depth_skips_holes_and_background():
    d = np.full((20, 20), 3.0, dtype=np.float32)      # background
    d[:, :10] = 0.8                                   # the body on the left half
    d[5:8, 5:8] = np.nan                              # a hole on the body
    lk = DepthLookup(depth_half_window=2, depth_band=0.08)
    z = robust_depth(d, np.array([6.5, 10.2, 15.5]), np.array([6.5, 10.5, 10.5]), lk)
    assert z[0] == pytest.approx(0.8)                 # hole skipped
    assert z[1] == pytest.approx(0.8)                 # window straddles the silhouette: body wins
    assert z[2] == pytest.approx(3.0)                 # only background there
    assert np.isnan(robust_depth(d, np.array([-1.0, 20.0, np.nan]), np.array([5.0, 5.0, 5.0]), lk)).all()
    assert np.isnan(robust_depth(np.full((20, 20), np.nan, np.float32), np.array([10.0]), np.array([10.0]), lk)).all()


def _robust_depth_reference(depth_m, u, v, lk):
    """The lookup as documented, pixel by pixel: the window's in-image readings in [depth_min, depth_max],
    the median of those within ``depth_band`` of their near quartile (NaN with fewer than ``depth_min_valid``)."""
    h, w = depth_m.shape
    out = []
    for uk, vk in zip(u, v):
        if not (np.isfinite(uk) and np.isfinite(vk) and 0 <= uk < w and 0 <= vk < h):
            out.append(np.nan)
            continue
        c, r = math.floor(uk), math.floor(vk)
        vals = sorted(float(depth_m[i, j]) for i in range(r - lk.depth_half_window, r + lk.depth_half_window + 1)
                      for j in range(c - lk.depth_half_window, c + lk.depth_half_window + 1)
                      if 0 <= i < h and 0 <= j < w and np.isfinite(depth_m[i, j])
                      and lk.depth_min <= depth_m[i, j] <= lk.depth_max)
        if len(vals) < lk.depth_min_valid:
            out.append(np.nan)
            continue
        ref = vals[(len(vals) - 1) // 4]
        near = [z for z in vals if ref - lk.depth_band <= z <= ref + lk.depth_band]
        out.append(0.5 * (near[(len(near) - 1) // 2] + near[len(near) // 2]))
    return np.array(out)


def test_robust_depth_equals_the_documented_lookup():
    rng = np.random.default_rng(4)
    for _ in range(300):
        h, w = rng.integers(3, 25, 2)
        d = rng.uniform(0.5, 3.0, (h, w)).astype(np.float32)
        d[rng.random((h, w)) < rng.uniform(0.0, 0.6)] = np.nan
        d[rng.random((h, w)) < 0.1] = rng.choice([np.inf, 0.1, 5.0])
        n = int(rng.integers(1, 7))
        u, v = rng.uniform(-3, w + 3, n), rng.uniform(-3, h + 3, n)
        u[rng.random(n) < 0.1] = np.nan
        lk = DepthLookup(depth_half_window=int(rng.integers(0, 4)), depth_min_valid=int(rng.integers(1, 6)),
                         depth_band=float(rng.uniform(0.01, 0.5)))
        np.testing.assert_array_equal(robust_depth(d, u, v, lk), _robust_depth_reference(d, u, v, lk))


def test_lift_scales_colour_pixels_to_a_smaller_depth_image():
    Kd = CameraIntrinsics(250.0, 200.0, 159.5, 119.5, 320, 240)
    depth = np.full((240, 320), 1.5, dtype=np.float32)
    frame = KeypointFrame(0, 640, 480, ("neck",), np.array([[420.0, 240.0]]), np.array([0.9]))
    # colour pixel (420, 240) is depth pixel (210, 120): 50 px right of centre at fx 250 -> 0.3 m at 1.5 m
    np.testing.assert_allclose(lift_keypoints(frame, depth, Kd)[0], (0.3, 0.0, 1.5), atol=1e-9)
    with pytest.raises(ValueError, match="camera_info"):
        lift_keypoints(frame, np.zeros((100, 100), np.float32), Kd)


# -- keypoints --------------------------------------------------------------------------------------------
def test_mediapipe_mapping_and_neck():
    lm = np.zeros((33, 3))
    for name, i in MEDIAPIPE_INDEX.items():
        lm[i] = (0.01 * i, 0.02 * i, 0.5 + 0.01 * i)
    lm[11] = (0.6, 0.4, 0.95)   # left shoulder (the image's right for a person facing the camera)
    lm[12] = (0.4, 0.42, 0.85)
    lm[15] = (np.nan, 0.5, 0.9)
    uv, conf = from_mediapipe(lm, 640, 480)
    idx = {n: i for i, n in enumerate(KEYPOINT_NAMES)}
    np.testing.assert_allclose(uv[idx["left_shoulder"]], (384.0, 192.0))
    np.testing.assert_allclose(uv[idx["neck"]], (320.0, 0.41 * 480))
    assert conf[idx["neck"]] == pytest.approx(0.85)
    assert conf[idx["left_wrist"]] == 0.0
    assert set(TORSO_KEYPOINTS) <= set(KEYPOINT_NAMES)
    with pytest.raises(ValueError):
        from_mediapipe(np.zeros((17, 3)), 640, 480)


# -- body model and a whole detection ------------------------------------------------------------------------
@pytest.mark.parametrize("name, point, expected", [
    ("neck", (-0.5, 0.0, 1.4), (-0.62, 0.0)),
    ("left_shoulder", (-0.5, 0.16, 1.4), (-0.62, 0.0)),     # the user's left is +y (facing +x)
    ("right_shoulder", (-0.5, -0.16, 1.4), (-0.62, 0.0)),
    ("left_hip", (-0.55, 0.1, 0.9), (-0.6, 0.0)),
    ("right_hip", (-0.3, -0.5, 0.9), (-0.35, -0.4)),         # backwards is -x wherever the user is
])
def test_body_model_votes(name, point, expected):
    body = EllipsoidBodyModel(com_depth_offset_upper=0.12, com_depth_offset_hips=0.05, shoulder_half_width=0.16,
                              hip_half_width=0.10)
    np.testing.assert_allclose(body.votes(np.array([point]), (name,))[0], expected, atol=1e-12)
    assert body.offset("nose") is None
    np.testing.assert_allclose(EllipsoidBodyModel(com_depth_offset_upper=0.1, com_lateral_offset=0.05).offset("neck"),
                               (-0.1, 0.05))


def test_vote_median_is_robust_to_one_background_keypoint():
    cam = S.SyntheticCamera()
    meas = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    com = (-0.6, 0.0)
    frame = S.keypoint_frame(0, com, cam)
    depth = S.render_depth(com, cam)
    Kd = cam.depth_intrinsics
    ls = frame.index("left_shoulder")
    u, v = frame.uv[ls] * (Kd.width / frame.width)
    depth[int(v) - 3:int(v) + 4, int(u) - 3:int(u) + 4] = 3.0   # that shoulder's window sees the wall
    m = meas.measure(frame, depth, Kd)
    np.testing.assert_allclose(m.xy, com, atol=0.01)
    assert m.n_points == 2


def test_detection_follows_a_new_body_model():
    """The measurer keeps each keypoint list's body-model offsets: replacing the body model replaces them."""
    cam = S.SyntheticCamera()
    frame, depth = S.keypoint_frame(0, (-0.6, 0.0), cam), S.render_depth((-0.6, 0.0), cam)
    meas = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    before = meas.measure(frame, depth, cam.depth_intrinsics)
    body = S.body_model()
    meas.body = EllipsoidBodyModel(body.com_depth_offset_upper + 0.05, body.com_depth_offset_hips + 0.05,
                                   body.shoulder_half_width, body.hip_half_width, body.com_lateral_offset)
    after = meas.measure(frame, depth, cam.depth_intrinsics)
    np.testing.assert_allclose(after.xy - before.xy, (-0.05, 0.0), atol=1e-12)
    pts, names = meas.torso_points(frame, depth, cam.depth_intrinsics)
    votes = meas.body.votes(pts, names)
    np.testing.assert_allclose(after.xy, 0.5 * (np.sort(votes, axis=0)[(len(votes) - 1) // 2]
                                                + np.sort(votes, axis=0)[len(votes) // 2]), atol=1e-12)
    np.testing.assert_allclose(after.spread, votes.std(axis=0), rtol=0, atol=1e-15)


@pytest.mark.parametrize("com", [(-0.6, 0.0), (-0.55, 0.08), (-0.8, -0.1)])
def test_detection_recovers_the_synthetic_com(com):
    cam = S.SyntheticCamera()
    meas = ComMeasurer(cam.extrinsics, S.body_model(), MeasurementConfig())
    m = meas.measure(S.keypoint_frame(7, com, cam), S.render_depth(com, cam), cam.depth_intrinsics)
    assert not isinstance(m, Rejection)
    assert m.stamp_ns == 7 and m.n_points >= 2
    np.testing.assert_allclose(m.xy, com, atol=0.01)


def test_detection_rejections():
    cam = S.SyntheticCamera()
    meas = ComMeasurer(cam.extrinsics, S.body_model())
    frame = S.keypoint_frame(0, (-0.6, 0.0), cam)
    Kd = cam.depth_intrinsics
    assert meas.measure(frame, np.zeros((Kd.height, Kd.width), np.float32) * np.nan, Kd) is Rejection.FEW_POINTS
    assert meas.measure(frame, np.zeros((10, 10), np.float32), Kd) is Rejection.BAD_INPUT
    assert meas.measure(frame, S.render_depth((-0.6, 0.0), cam), None) is Rejection.BAD_INPUT
    off = KeypointFrame(0, 640, 480, frame.names, frame.uv + 5000.0, frame.confidence)
    assert meas.measure(off, S.render_depth((-0.6, 0.0), cam), Kd) is Rejection.FEW_POINTS


# -- message fields ----------------------------------------------------------------------------------------
def _header(ns=1_500_000_123):
    return SimpleNamespace(stamp=SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="cam")


def _image(arr: np.ndarray, encoding: str, pad: int = 0, big=False):
    h, w = arr.shape[:2]
    rows = arr.astype(arr.dtype.newbyteorder(">" if big else "<")).reshape(h, -1).view(np.uint8)
    rows = np.hstack([rows, np.zeros((h, pad), np.uint8)])
    return SimpleNamespace(header=_header(), height=h, width=w, encoding=encoding, is_bigendian=int(big),
                           step=rows.shape[1], data=rows.reshape(-1).copy())


@pytest.mark.parametrize("pad, big", [(0, False), (6, False), (0, True)])
def test_depth_from_msg_layouts(pad, big):
    raw = np.array([[0, 1200, 3], [4000, 5, 0]], dtype=np.uint16)
    d = depth_from_msg(_image(raw, "16UC1", pad, big))
    assert d.stamp_ns == 1_500_000_123 and d.frame_id == "cam"
    np.testing.assert_allclose(d.depth_m, [[np.nan, 1.2, 0.003], [4.0, 0.005, np.nan]], rtol=1e-6)


def test_depth_from_msg_rejects_bad_images():
    raw = np.ones((4, 5), np.uint16)
    msg = _image(raw, "16UC1")
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError, match="bytes"):
        depth_from_msg(msg)
    with pytest.raises(ValueError, match="encoding"):
        depth_from_msg(_image(raw, "8UC1"))
    bad_step = _image(raw, "16UC1")
    bad_step.step = 4
    with pytest.raises(ValueError, match="step"):
        depth_from_msg(bad_step)


def test_colour_and_camera_info_and_keypoints_from_msg():
    img = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    np.testing.assert_array_equal(rgb_from_msg(_image(img, "rgb8")), img)
    np.testing.assert_array_equal(rgb_from_msg(_image(img, "bgr8")), img[:, :, ::-1])
    info = SimpleNamespace(header=_header(), width=640, height=480, k=[500, 0, 319.5, 0, 400, 239.5, 0, 0, 1])
    Ki = intrinsics_from_msg(info)
    assert (Ki.fx, Ki.fy, Ki.cx, Ki.cy, Ki.width, Ki.height) == (500, 400, 319.5, 239.5, 640, 480)
    with pytest.raises(ValueError):
        intrinsics_from_msg(SimpleNamespace(header=_header(), width=640, height=480, k=[0.0] * 9))
    kp = [SimpleNamespace(name="neck", u=10.0, v=20.0, confidence=0.7),
          SimpleNamespace(name="left_hip", u=float("nan"), v=1.0, confidence=0.9)]
    f = keypoints_from_msg(SimpleNamespace(header=_header(), image_width=640, image_height=480, keypoints=kp))
    assert f.names == ("neck", "left_hip") and f.confidence[1] == 0.0 and f.uv[0, 1] == 20.0


def test_trunk_fraction_weights_hips_and_upper_trunk():
    """With hip and upper-trunk votes the CoM is the fraction of the way from the hips' median to the upper
    trunk's; with one group, its median (a forward lean moves the shoulders' votes, not the hips')."""
    body = EllipsoidBodyModel(com_trunk_fraction=0.25)
    names = ("neck", "left_shoulder", "right_shoulder", "left_hip", "right_hip")
    votes = np.array([[-0.40, 0.0], [-0.42, 0.01], [-0.38, -0.01], [-0.60, 0.02], [-0.62, 0.0]])
    h, u = np.array([-0.61, 0.01]), np.array([-0.40, 0.0])
    np.testing.assert_allclose(body.combine(votes, names), h + 0.25 * (u - h), atol=1e-12)
    np.testing.assert_allclose(body.combine(votes[:3], names[:3]), [-0.40, 0.0], atol=1e-12)
    np.testing.assert_allclose(body.combine(votes[3:], names[3:]), [-0.61, 0.01], atol=1e-12)
