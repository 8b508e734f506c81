"""The one roll-pitch-yaw rotation and the one quaternion yaw (issue 17), in ``gaitstab_ros.extrinsics``.

``rotation_rpy`` replaced three copies (``com.transforms``, ``sim.scene.Pose.rotation`` and the closed form in
``extrinsics``), ``quaternion_yaw`` two (``lab.legs.bagdata`` and ``lab.stability.dataset``). The frozen copies
below are the code as it was: the CoM estimator's and the simulator's results must not change by a bit."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from gaitstab_ros import extrinsics
from gaitstab_ros.com import transforms
from gaitstab_ros.extrinsics import quaternion_rpy, quaternion_yaw, rotation_quaternion, rotation_rpy
from gaitstab_ros.sim.scene import Pose

N = 20_000


# -- the code as it was (frozen copies) ---------------------------------------------------------------------
def _product_before(roll, pitch, yaw, cos=math.cos, sin=math.sin):
    """``sim.scene.Pose.rotation`` (``math``'s cos, sin) and ``com.transforms.rotation_rpy`` (NumPy's): the same
    product of integer-and-float matrices."""
    cr, sr, cp, sp, cy, sy = cos(roll), sin(roll), cos(pitch), sin(pitch), cos(yaw), sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def _sim_pose_before(roll, pitch, yaw):
    return _product_before(roll, pitch, yaw)


def _com_transforms_before(roll, pitch, yaw):
    return _product_before(roll, pitch, yaw, np.cos, np.sin)


def _extrinsics_closed_form_before(roll, pitch, yaw):
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _yaw_before(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _angles(seed: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    a = rng.uniform(-4.0, 4.0, (N, 3))
    a[::5, 0] = 0.0  # the shipped poses: no roll, a camera turned by pi
    a[::7, 2] = math.pi
    a[::11, 1] = rng.choice([0.0, -0.06, math.pi / 2, -math.pi / 2], len(a[::11]))
    return [tuple(float(v) for v in row) for row in a]


# -- rotation_rpy ---------------------------------------------------------------------------------------------
def test_one_implementation_everywhere():
    assert transforms.rotation_rpy is extrinsics.rotation_rpy
    assert transforms.R_BODY_OPTICAL is extrinsics.R_BODY_OPTICAL
    pose = Pose(0.1, -0.2, 0.9, yaw=3.0, pitch=-0.06, roll=0.02)
    assert pose.rotation().tobytes() == rotation_rpy(0.02, -0.06, 3.0).tobytes()


def test_bit_identical_to_the_simulator_pose_rotation_it_replaced():
    for r, p, y in _angles(1):
        assert rotation_rpy(r, p, y).tobytes() == _sim_pose_before(r, p, y).tobytes(), (r, p, y)
        assert Pose(0.0, 0.0, 0.0, yaw=y, pitch=p, roll=r).rotation().tobytes() == _sim_pose_before(r, p, y).tobytes()


def test_bit_identical_to_the_com_estimator_rotation_it_replaced():
    """The CoM estimator used NumPy's cos/sin, the shared function the C library's (``math``); on most machines
    they agree to the bit, and then so do the matrices. (NumPy builds using AVX-512 SVML differ from libm in the
    last bit for some angles, numpy/numpy#23523: there the CoM camera rotation may differ by one ulp.)"""
    compared = 0
    for r, p, y in _angles(2):
        if any(np.cos(a) != math.cos(a) or np.sin(a) != math.sin(a) for a in (r, p, y)):
            continue
        compared += 1
        assert rotation_rpy(r, p, y).tobytes() == _com_transforms_before(r, p, y).tobytes(), (r, p, y)
        cam = transforms.CameraExtrinsics((0.0, 0.0, 0.9), (r, p, y))
        before = _com_transforms_before(r, p, y) @ transforms.R_BODY_OPTICAL
        assert cam.rotation.tobytes() == before.tobytes()
    if compared < N // 2:
        pytest.skip(f"NumPy's cos/sin differ from libm's on this machine ({compared} of {N} angle triples agree)")


def test_the_former_closed_form_agrees_to_rounding_and_exactly_without_roll():
    """``extrinsics`` had the expanded product; the shared function keeps the CoM estimator's and simulator's
    rounding instead. The two differ by at most a few ulp, and not at all in the entries of column 0 and row 2, nor
    anywhere when roll is 0 (every shipped pose)."""
    for r, p, y in _angles(3):
        a, b = rotation_rpy(r, p, y), _extrinsics_closed_form_before(r, p, y)
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-15)
        assert np.array_equal(a[:, 0], b[:, 0]) and np.array_equal(a[2], b[2])
        if r == 0.0:
            assert np.array_equal(a, b)


def test_rotation_rpy_is_urdf_rpy():
    r, p, y = 0.3, -0.4, 2.0
    np.testing.assert_allclose(rotation_rpy(r, p, y), rotation_quaternion(quaternion_rpy(r, p, y)), atol=1e-15)
    np.testing.assert_allclose(rotation_rpy(0.0, 0.0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rotation_rpy(0.0, math.pi / 2, 0.0) @ [1, 0, 0], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(rotation_rpy(math.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)


# -- quaternion_yaw -------------------------------------------------------------------------------------------
def test_quaternion_yaw_is_bit_identical_to_the_copies_it_replaced():
    rng = np.random.default_rng(4)
    q = rng.normal(size=(N, 4))
    q[::3, :2] = 0.0  # turns about z only, as the simulator's feet and the laser mount
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for x, y, z, w in q.tolist():
        msg = NS(x=x, y=y, z=z, w=w)
        assert quaternion_yaw(msg) == _yaw_before(msg)
        assert quaternion_yaw((x, y, z, w)) == _yaw_before(msg)


def test_quaternion_yaw_is_the_heading_of_the_x_axis():
    for yaw in np.linspace(-3.1, 3.1, 41):
        assert quaternion_yaw(quaternion_rpy(0.0, 0.0, float(yaw))) == pytest.approx(yaw, abs=1e-12)
    q = quaternion_rpy(0.2, -0.3, 1.1)
    r = rotation_quaternion(q)
    assert quaternion_yaw(q) == pytest.approx(math.atan2(r[1, 0], r[0, 0]), abs=1e-12)
