"""The CoM UKF: models against hand values, equivalence with filterpy's UnscentedKalmanFilter (the reference),
NEES consistency on data simulated from each model, and a positive definite covariance through long camera gaps."""

import math

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.stats import chi2

from gaitstab_ros.com.ukf import MAX_SD_POSITION, ComUkf, CtrvModel, PaperModel, UkfConfig, make_model


def _spd(P):
    np.testing.assert_allclose(P, P.T, atol=1e-12)
    return np.linalg.eigvalsh(P).min() > 0


# -- motion models against hand-computed values ------------------------------------------------------------
@pytest.mark.parametrize("x, dt, expected", [
    ((0.0, 0.0, 1.0, 0.0), 0.1, (0.1, 0.0, 1.0, 0.0)),
    # the paper's direction of motion is omega * dt: pi/2 rad/s over 1 s moves along +y
    ((0.0, 0.0, 1.0, math.pi / 2), 1.0, (0.0, 1.0, 1.0, math.pi / 2)),
    ((-0.6, 0.1, -0.2, 1.0), 0.025, (-0.6 - 0.2 * math.cos(0.025) * 0.025, 0.1 - 0.2 * math.sin(0.025) * 0.025, -0.2, 1.0)),
])
def test_paper_model(x, dt, expected):
    np.testing.assert_allclose(PaperModel(UkfConfig()).fx(np.array(x), dt), expected, atol=1e-12)


@pytest.mark.parametrize("x, dt, expected", [
    ((0.0, 0.0, 0.0, 1.0, 0.0), 0.5, (0.5, 0.0, 0.0, 1.0, 0.0)),                       # straight
    ((0.0, 0.0, 0.0, 1.0, math.pi / 2), 1.0, (2 / math.pi, 2 / math.pi, math.pi / 2, 1.0, math.pi / 2)),  # quarter circle
    ((1.0, 1.0, math.pi, 2.0, 1e-9), 0.5, (0.0, 1.0, -math.pi, 2.0, 1e-9)),           # straight-line limit
])
def test_ctrv_model(x, dt, expected):
    got = CtrvModel(UkfConfig(motion_model="ctrv")).fx(np.array(x), dt)
    got[2] = (got[2] + math.pi) % (2 * math.pi) - math.pi
    exp = np.array(expected)
    exp[2] = (exp[2] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(got, exp, atol=1e-9)


# -- filterpy is the reference: the lean filter reproduces its UnscentedKalmanFilter ------------------------
@pytest.mark.parametrize("model", ["paper", "ctrv"])
def test_sigma_points_and_weights_equal_filterpy(model):
    f = ComUkf(UkfConfig(motion_model=model))
    rng = np.random.default_rng(3)
    n = f.model.dim_x
    A = rng.normal(size=(n, n))
    P = A @ A.T + n * np.eye(n) * 0.1
    x = rng.normal(size=n)
    ref = MerweScaledSigmaPoints(n, alpha=1.0, beta=2.0, kappa=0.0, subtract=f.model.residual_x)
    np.testing.assert_allclose(f.kf.Wm, ref.Wm, rtol=0, atol=1e-15)
    np.testing.assert_allclose(f.kf.Wc, ref.Wc, rtol=0, atol=1e-15)
    np.testing.assert_allclose(f.kf.sigma_points(x, P), ref.sigma_points(x, P), rtol=0, atol=1e-12)
    s = f.kf.sigma_points(x, P)
    np.testing.assert_allclose(f.model.fx_batch(s, 0.04), np.array([f.model.fx(r, 0.04) for r in s]), atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        f.kf.sigma_points(x, -P)


class _FilterpyComUkf:
    """The reference: :class:`ComUkf`'s step logic (sub-steps, SD caps, symmetrisation, heading wrap) around
    filterpy's own ``UnscentedKalmanFilter`` (sigma points redrawn from (x, P) before each update)."""

    def __init__(self, cfg: UkfConfig):
        self.cfg, self.model = cfg, make_model(cfg)
        n = self.model.dim_x
        self.points = MerweScaledSigmaPoints(n, alpha=1.0, beta=2.0, kappa=0.0, subtract=self.model.residual_x)
        self.kf = UnscentedKalmanFilter(dim_x=n, dim_z=2, dt=cfg.max_predict_step, hx=lambda s: s[:2], fx=self.model.fx,
                                        points=self.points, x_mean_fn=self.model.x_mean,
                                        residual_x=self.model.residual_x)
        self.kf.R = np.diag(np.square(cfg.obs_sigma))

    def initialise(self, z):
        self.kf.x, self.kf.P = self.model.initial(np.asarray(z, dtype=float), self.kf.R)

    def predict(self, dt):
        n = min(100, max(1, math.ceil(dt / self.cfg.max_predict_step - 1e-9)))
        for _ in range(n):
            self.kf.Q = self.model.Q(self.kf.x, dt / n)
            self.kf.predict(dt=dt / n)
            var = self.kf.P.diagonal()
            if (var > self.model.max_sd ** 2).any():
                d = np.minimum(1.0, self.model.max_sd / np.sqrt(var))
                self.kf.P = self.kf.P * d[:, None] * d[None, :]
        self.kf.P = 0.5 * (self.kf.P + self.kf.P.T)

    def update(self, z, R=None):
        self.kf.sigmas_f = self.points.sigma_points(self.kf.x, self.kf.P)
        self.kf.update(np.asarray(z, dtype=float), R=R)
        self.kf.P = 0.5 * (self.kf.P + self.kf.P.T)
        if self.model.name == "ctrv":
            self.kf.x[2] = (self.kf.x[2] + math.pi) % (2 * math.pi) - math.pi


CONFIGS = [UkfConfig(motion_model="paper"), UkfConfig(motion_model="ctrv"),
           UkfConfig(motion_model="paper", position_noise=0.3, velocity_damping=0.5, obs_sigma=(0.03, 0.03)),
           UkfConfig(motion_model="ctrv", position_noise=0.3, velocity_damping=0.5, obs_sigma=(0.03, 0.03))]
CONFIG_IDS = ["paper", "ctrv", "paper-project", "ctrv-project"]
STEP_TOL = 1e-10        # one step from the same (x, P) (observed: < 1e-11)
TRAJECTORY_TOL = 1e-9   # 400 free-running steps at laser/camera rates (observed: < 1e-10)


def _random_steps(n_steps, rng, gaps):
    """(dt [s], z or None, R or None) of a random walk seen by the camera 60 % of the time; with ``gaps``
    5 % of the predictions are 1-4 s (camera gaps: the SD caps act) and 15 % are split into sub-steps."""
    truth = np.array([-0.6, 0.02])
    for _ in range(n_steps):
        p = [0.8, 0.15, 0.05] if gaps else [0.9, 0.1, 0.0]
        dt = rng.choice([rng.uniform(0.005, 0.04), rng.uniform(0.05, 0.2), rng.uniform(1.0, 4.0)], p=p)
        z = R = None
        if rng.random() < 0.6:
            truth = truth + rng.normal(0.0, 0.02, 2)
            z = truth + rng.normal(0.0, 0.03, 2)
            R = None if rng.random() < 0.7 else np.diag(rng.uniform(0.01, 0.2, 2) ** 2)
        yield dt, z, R


def _assert_same(lean, ref, tol, what):
    x, P = lean.state()
    np.testing.assert_allclose(x, ref.kf.x, rtol=tol, atol=tol, err_msg=what)
    np.testing.assert_allclose(P, ref.kf.P, rtol=tol, atol=tol, err_msg=what)


@pytest.mark.parametrize("cfg", CONFIGS, ids=CONFIG_IDS)
def test_each_step_equals_filterpy(cfg):
    """400 random predict / update steps, long camera gaps that hit the SD caps included, each started
    from the same (x, P) in both filters: the results equal filterpy's to STEP_TOL."""
    lean, ref = ComUkf(cfg), _FilterpyComUkf(cfg)
    lean.initialise([-0.6, 0.02])
    for k, (dt, z, R) in enumerate(_random_steps(400, np.random.default_rng(7), gaps=True)):
        ref.kf.x, ref.kf.P = lean.state()
        lean.predict(dt)
        ref.predict(dt)
        _assert_same(lean, ref, STEP_TOL, f"step {k}: predict {dt:.3f} s")
        if z is not None:
            ref.kf.x, ref.kf.P = lean.state()
            lean.update(z, R)
            ref.update(z, R)
            _assert_same(lean, ref, STEP_TOL, f"step {k}: update")
    assert lean.repairs == 0


@pytest.mark.parametrize("cfg", CONFIGS, ids=CONFIG_IDS)
def test_trajectory_equals_filterpy(cfg):
    """400 free-running random steps at laser/camera rates (sub-steps included): the two filters stay equal
    to TRAJECTORY_TOL. Rounding errors can grow along a trajectory, in filterpy against itself too: with the
    detections changed by 1e-15 (relative), filterpy's CTRV with the paper's noise drifts by 1e-8 over
    400 steps for some random walks (seed 11), and by O(1) over multi-second camera gaps (the heading is
    unobservable there); the per-step test above covers those steps."""
    lean, ref = ComUkf(cfg), _FilterpyComUkf(cfg)
    lean.initialise([-0.6, 0.02])
    ref.initialise([-0.6, 0.02])
    for k, (dt, z, R) in enumerate(_random_steps(400, np.random.default_rng(12), gaps=False)):
        lean.predict(dt)
        ref.predict(dt)
        if z is not None:
            lean.update(z, R)
            ref.update(z, R)
        _assert_same(lean, ref, TRAJECTORY_TOL, f"step {k}")


def test_update_is_the_kalman_update_for_the_linear_observation():
    f = ComUkf(UkfConfig())
    f.initialise([-0.6, 0.0])
    f.predict(0.1)
    x0, P0 = f.state()
    z = np.array([-0.55, 0.04])
    f.update(z)
    H = np.zeros((2, 4))
    H[0, 0] = H[1, 1] = 1
    S = H @ P0 @ H.T + f.R
    Kg = P0 @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(f.state()[0], x0 + Kg @ (z - x0[:2]), atol=1e-12)
    np.testing.assert_allclose(f.state()[1], P0 - Kg @ S @ Kg.T, atol=1e-12)


# -- NEES consistency -----------------------------------------------------------------------------------------
# Each model's filter on data simulated from that model: the normalised estimation error squared of
# (x, y, v, omega), averaged over N Monte Carlo runs, must lie in the two-sided 95 % chi-square interval at
# most times, and its overall mean in the 99 % interval of the mean. The CTRV scenario keeps the heading
# observable (moving steadily at 0.8 m/s, sigma_v 0.3, 3 cm observations): with the paper's sigma_v the
# speed wanders through zero within seconds, the heading flips, and no Gaussian filter stays consistent.
SCENARIOS = {
    "paper": (UkfConfig(motion_model="paper"), (-0.6, 0.0, 0.0, 0.0), (0.15, 0.2, 0.3, 0.5)),
    "ctrv": (UkfConfig(motion_model="ctrv", obs_sigma=(0.03, 0.03), sigma_v=0.3, sigma_omega=0.5),
             (-0.6, 0.0, 0.3, 0.8, 0.0), (0.03, 0.03, 0.1, 0.1, 0.2)),
}
N_RUNS, N_STEPS, DT, CAMERA_EVERY = 20, 200, 0.025, 4


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_nees_within_chi_square_bounds(name):
    cfg, x0, sd0 = SCENARIOS[name]
    x0, P0 = np.array(x0), np.diag(np.square(sd0))
    rng = np.random.default_rng(2019)
    nees = np.zeros((N_RUNS, N_STEPS))
    for r in range(N_RUNS):
        f = ComUkf(cfg)
        m = f.model
        xt = rng.multivariate_normal(x0, P0)
        f.restore(x0, P0)
        for k in range(N_STEPS):
            xt = m.fx(xt, DT) + rng.multivariate_normal(np.zeros(m.dim_x), m.Q(xt, DT), method="eigh")
            f.predict(DT)
            if k % CAMERA_EVERY == 0:
                f.update(xt[:2] + rng.normal(0.0, cfg.obs_sigma))
            xm, Pm = f.marginal()
            assert _spd(Pm)
            d = m.marginal(xt, np.eye(m.dim_x))[0] - xm  # (x, y, v, omega): CTRV's heading is left out
            nees[r, k] = d @ np.linalg.solve(Pm, d)
    avg = nees.mean(axis=0)
    lo, hi = chi2.ppf([0.025, 0.975], N_RUNS * 4) / N_RUNS
    inside = np.mean((avg >= lo) & (avg <= hi))
    assert inside >= 0.85, f"{name}: only {inside:.0%} of the time steps in the 95% NEES interval"
    # time steps are correlated: use the interval of 1/10 as many independent samples
    lo99, hi99 = chi2.ppf([0.005, 0.995], N_RUNS * N_STEPS * 4 // 10) / (N_RUNS * N_STEPS // 10)
    assert lo99 <= nees.mean() <= hi99, f"{name}: ANEES {nees.mean():.2f} outside [{lo99:.2f}, {hi99:.2f}]"


# -- long gaps ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["paper", "ctrv"])
def test_covariance_stays_positive_definite_through_long_gaps(model):
    f = ComUkf(UkfConfig(motion_model=model))
    f.initialise([-0.6, 0.05])
    for k in range(40):
        f.predict(DT)
        f.update([-0.6 + 0.01 * math.sin(k / 5), 0.05])
    for _ in range(1200):                      # 30 s of laser-rate predictions without a camera frame
        f.predict(DT)
        assert _spd(f.kf.P)
    f.predict(3600.0)                          # and an hour in one step
    assert _spd(f.kf.P) and np.all(np.isfinite(f.kf.x))
    assert np.sqrt(f.kf.P[0, 0]) <= MAX_SD_POSITION + 1e-9
    for k in range(120):                       # the camera comes back (3 s): the filter converges again
        f.predict(DT)
        f.update([-0.62, 0.04])
        assert _spd(f.kf.P)
    # (within 2 cm for the paper's model; the CTRV with the paper's noise wanders by a few cm around a still target)
    assert np.hypot(*(f.position - [-0.62, 0.04])) < (0.02 if model == "paper" else 0.08)
    assert f.kf.P[0, 0] < 0.15 ** 2
