"""The leg motion roles: pre-swing (trailing leg of a double support) and loading (leading leg), their particle
motion and the ground-speed estimate that accounts for them."""

import numpy as np
import pytest

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.imm import LOADING, PRESWING, ROLE, STANCE, SWING, SWING_ROLE
from gaitstab_ros.legs.motion import GaitSpeedEstimator, PhaseMotionModel
from gaitstab_ros.types import GaitPhase

CFG = LegTrackerConfig.default()


def test_double_support_roles_follow_the_leading_foot():
    assert ROLE[GaitPhase.LEFT_DOUBLE_SUPPORT].tolist() == [LOADING, PRESWING]  # left leads, right trails
    assert ROLE[GaitPhase.RIGHT_DOUBLE_SUPPORT].tolist() == [PRESWING, LOADING]
    assert ROLE[GaitPhase.LEFT_STANCE_RIGHT_SWING].tolist() == [STANCE, SWING_ROLE]
    assert ROLE[GaitPhase.RIGHT_STANCE_LEFT_SWING].tolist() == [SWING_ROLE, STANCE]
    np.testing.assert_array_equal(SWING, ROLE == SWING_ROLE)  # a pre-swing foot is still down


@pytest.mark.parametrize("role, share", [(STANCE, 0.0), (SWING_ROLE, 1.0), (PRESWING, 0.45), (LOADING, 0.35)])
def test_each_role_moves_at_its_share_of_the_swing_speed(role, share):
    cfg = CFG.replace(preswing_speed_share=0.45, loading_speed_share=0.35, swing_velocity_spread=0.25,
                      stance_velocity_std=0.25)
    model = PhaseMotionModel(cfg)
    g, s, dt, n = np.array([-0.4, 0.02]), 0.9, 0.028, 40000
    x = np.zeros((1, n, 4))
    x[..., 2] = 3.0  # the velocity a particle brings from another mode is forgotten (damping 500/s)
    out = model.predict(x, np.array([role]), dt, g, s, np.random.default_rng(0))
    vx = out[0, :, 2]
    stance_sd, swing_sd = 0.25, max(0.25 * s, 0.25)
    assert vx.mean() == pytest.approx(g[0] + share * s, abs=0.01)
    assert vx.std() == pytest.approx(stance_sd + share * (swing_sd - stance_sd), rel=0.03)
    np.testing.assert_allclose(out[0, :, 0], vx * dt)  # position moves with the new velocity


def test_boolean_roles_are_swing_or_stance():
    model = PhaseMotionModel(CFG)
    g, x = np.array([-0.4, 0.0]), np.zeros((2, 4000, 4))
    a = model.predict(x, np.array([True, False]), 0.04, g, 0.9, np.random.default_rng(3))
    b = model.predict(x, np.array([SWING_ROLE, STANCE]), 0.04, g, 0.9, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)


def _ground_estimate(preswing: float, loading: float) -> float:
    """g after a left double support in which the legs move at the pre-swing/loading speeds of 0.45/0.35."""
    g, s = -0.4, 0.9
    est = GaitSpeedEstimator(tau=2.0, swing_speed_init=s, swing_speed_min=0.3, preswing_speed_share=preswing,
                             loading_speed_share=loading)
    mu = np.eye(4)[GaitPhase.LEFT_DOUBLE_SUPPORT]
    pos, dt = np.array([[-0.6, 0.1], [-0.8, -0.1]]), 0.04
    for _ in range(20):
        est.update(pos, True, mu, dt)
        pos = pos + dt * np.array([[g + 0.35 * s, 0.0], [g + 0.45 * s, 0.0]])
    return float(est.ground_velocity[0])


def test_ground_speed_is_not_biased_by_the_moving_double_support_legs():
    assert _ground_estimate(0.45, 0.35) == pytest.approx(-0.4, abs=1e-9)
    # treating both legs as standing would take their mean for the ground: 0.36 m/s too fast forward
    assert _ground_estimate(0.0, 0.0) == pytest.approx(-0.4 + 0.4 * 0.9, abs=1e-9)
