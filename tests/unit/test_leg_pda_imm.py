"""Joint PDA, IMM bookkeeping and row-wise resampling of the leg tracker."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.imm import SWING, GaitChain, mixing, transition_for_dt, update_mode_probabilities
from gaitstab_ros.legs.imm_pf import ImmPdaParticleFilter
from gaitstab_ros.legs.pda import chi2_gate, joint_association
from gaitstab_ros.legs.resample import systematic_resample_rows
from gaitstab_ros.types import GaitPhase

CFG = LegTrackerConfig.default()
PD, PG, LAM = 0.9, 0.999, 2.0


@settings(max_examples=60, deadline=None)
@given(m=st.integers(0, 6), b=st.integers(1, 4), data=st.data())
def test_association_probabilities_sum_to_one(m, b, data):
    g = data.draw(arrays(float, (b, 2, m), elements=st.floats(0.0, 1e4)))
    gate = data.draw(arrays(bool, (2, m)))
    beta, lik = joint_association(g, gate, PD, PG, LAM)
    assert beta.shape == (b, 2, m + 1)
    assert np.all(beta >= 0)
    np.testing.assert_allclose(beta.sum(axis=2), 1.0, atol=1e-9)
    assert np.all(lik > 0) and np.all(np.isfinite(lik))
    # outside the gate a measurement gets nothing
    assert np.all(beta[:, :, 1:][np.broadcast_to(~gate, (b, 2, m))] == 0)


def test_outside_the_gate_everything_goes_to_no_detection():
    g = np.array([[[500.0, 800.0], [300.0, 50.0]]])
    beta, lik = joint_association(g, np.zeros((2, 2), bool), PD, PG, LAM)
    np.testing.assert_array_equal(beta[0, :, 0], [1.0, 1.0])
    assert lik[0] == pytest.approx(1.0)


def test_one_measurement_is_not_taken_by_both_legs():
    # one detection that both legs explain equally well: jointly they cannot both have it
    g = np.array([[[1000.0], [1000.0]]])
    beta, _ = joint_association(g, np.ones((2, 1), bool), PD, PG, LAM)
    assert beta[0, 0, 1] == pytest.approx(beta[0, 1, 1])
    assert beta[0, 0, 1] + beta[0, 1, 1] <= 1.0 + 1e-12
    # with two detections each leg takes the one it explains
    g2 = np.array([[[1000.0, 1e-3], [1e-3, 1000.0]]])
    beta2, _ = joint_association(g2, np.ones((2, 2), bool), PD, PG, LAM)
    assert beta2[0, 0, 1] > 0.99 and beta2[0, 1, 2] > 0.99


def test_gate_threshold_is_the_chi_square_quantile():
    from scipy.stats import chi2

    assert chi2_gate(0.99) == pytest.approx(chi2.ppf(0.99, 2))


@pytest.mark.parametrize("dt", [0.0, 0.01, 0.025, 0.04, 0.1, 1.0])
def test_transition_matrix_for_any_dt_is_stochastic(dt):
    P = transition_for_dt(CFG.transitions, dt, CFG.transition_dt)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    assert np.all(P >= 0)
    if dt == 0.0:
        np.testing.assert_allclose(P, np.eye(4))
    if dt == CFG.transition_dt:
        np.testing.assert_allclose(P, CFG.transitions)


def test_cycle_order_is_in_the_default_transition_matrix():
    P = CFG.transitions
    for k in range(4):
        assert P[k, (k + 1) % 4] > P[k, (k + 2) % 4]  # the next phase is likelier than skipping one
    assert SWING[GaitPhase.LEFT_STANCE_RIGHT_SWING].tolist() == [False, True]
    assert SWING[GaitPhase.RIGHT_STANCE_LEFT_SWING].tolist() == [True, False]
    assert not SWING[GaitPhase.LEFT_DOUBLE_SUPPORT].any() and not SWING[GaitPhase.RIGHT_DOUBLE_SUPPORT].any()


@settings(max_examples=40, deadline=None)
@given(mu=arrays(float, 4, elements=st.floats(0.0, 1.0)), lik=arrays(float, 4, elements=st.floats(0.0, 1e6)))
def test_mixing_and_mode_update_keep_distributions(mu, lik):
    mu = mu + 1e-6
    mu = mu / mu.sum()
    c, mix = mixing(mu, CFG.transitions)
    np.testing.assert_allclose(c.sum(), 1.0)
    np.testing.assert_allclose(mix.sum(axis=0), 1.0, atol=1e-9)
    post = update_mode_probabilities(c, lik)
    assert np.all(post > 0)
    np.testing.assert_allclose(post.sum(), 1.0)


def test_row_resampling_draws_each_row_from_its_weights():
    rng = np.random.default_rng(0)
    w = np.array([[0.0, 1.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0], [0.1, 0.2, 0.3, 0.4]])
    idx = systematic_resample_rows(w, 1000, rng)
    assert idx.shape == (4, 1000) and idx.min() >= 0 and idx.max() <= 3
    assert np.all(idx[0] == 1)
    assert set(np.unique(idx[1])) == {0, 3} and abs(np.mean(idx[1] == 0) - 0.5) < 0.01
    assert set(np.unique(idx[2])) == {0, 1, 2, 3}  # zero row: uniform
    np.testing.assert_allclose(np.bincount(idx[3], minlength=4) / 1000, w[3], atol=0.01)


def test_filter_keeps_mode_probabilities_a_distribution_and_weights_normalised():
    rng = np.random.default_rng(1)
    f = ImmPdaParticleFilter(CFG, rng)
    f.initialise(np.array([-0.5, 0.1]), np.array([-0.5, -0.1]))
    for k in range(60):
        f.predict(0.04)
        z = np.array([[-0.5 + 0.01 * np.sin(k / 5), 0.1], [-0.5, -0.1], [-1.0, 0.5]])[: 1 + k % 3]
        beta = f.update(z, np.full(len(z), 0.015))
        np.testing.assert_allclose(f.mu.sum(), 1.0)
        assert np.all(f.mu > 0)
        np.testing.assert_allclose(f.w.sum(axis=2), 1.0)
        np.testing.assert_allclose(beta.sum(axis=1), 1.0)
    # the far detection (index 2) lies outside both gates
    assert beta[:, 3].max() < 1e-6


def test_filter_with_no_detections_only_predicts():
    f = ImmPdaParticleFilter(CFG, np.random.default_rng(2))
    f.initialise(np.array([-0.5, 0.1]), np.array([-0.5, -0.1]))
    f.predict(0.04)
    c = f.c.copy()
    beta = f.update(np.zeros((0, 2)), np.zeros(0))
    np.testing.assert_allclose(f.mu, c / c.sum(), rtol=1e-6)
    assert beta.shape == (2, 1) and np.all(beta[:, 0] == 1.0)


def test_lateral_order_rules_out_exchanged_legs():
    from gaitstab_ros.legs.pda import lateral_order

    z = np.array([[-0.6, 0.10], [-0.7, -0.10], [-0.65, 0.08]])
    ok = lateral_order(z, 0.05)
    assert ok[0, 1] and not ok[1, 0]  # left at y=0.1 with right at -0.1, never the other way round
    assert ok[0, 2] and ok[2, 0]  # within the margin either way
    g = np.full((1, 2, 3), 1000.0)  # every detection explained equally well by both legs
    beta, _ = joint_association(g, np.ones((2, 3), bool), PD, PG, LAM, ok)
    assert beta[0, 0, 2] < beta[0, 0, 1]  # the left leg rather takes the left detection
    assert beta[0, 1, 1] < beta[0, 1, 2]  # and the right leg the right one
    np.testing.assert_allclose(beta.sum(axis=2), 1.0)


def test_double_support_is_named_after_the_leading_foot():
    from gaitstab_ros.legs.imm import name_double_support

    mu = np.array([0.3, 0.2, 0.3, 0.2])
    left_ahead = name_double_support(mu, 0.2, 0.05)
    assert left_ahead[GaitPhase.LEFT_DOUBLE_SUPPORT] > 0.58 and left_ahead[GaitPhase.RIGHT_DOUBLE_SUPPORT] < 0.02
    np.testing.assert_allclose(left_ahead[[1, 3]], mu[[1, 3]])  # single supports untouched
    np.testing.assert_allclose(left_ahead.sum(), 1.0)
    right_ahead = name_double_support(mu, -0.2, 0.05)
    assert right_ahead[GaitPhase.RIGHT_DOUBLE_SUPPORT] > 0.58
    np.testing.assert_allclose(name_double_support(mu, 0.2, 0.0), mu)


def _chain(terminal: bool, stay: float = 0.4):
    return GaitChain(CFG.transitions, terminal, stay)


def test_chain_without_terminal_swing_is_the_phase_chain():
    chain = _chain(False)
    assert chain.n_states == 4
    np.testing.assert_array_equal(chain.model, np.arange(4))
    np.testing.assert_array_equal(chain.phase, np.arange(4))
    mu = np.array([0.1, 0.5, 0.15, 0.25])
    c, c_models, mix = chain.model_mixing(mu, CFG.transitions)
    c_ref, mix_ref = mixing(mu, CFG.transitions)
    np.testing.assert_allclose(c, c_ref)
    np.testing.assert_allclose(c_models, c_ref)
    np.testing.assert_allclose(mix, mix_ref)


@settings(max_examples=40, deadline=None)
@given(mu=arrays(float, 6, elements=st.floats(0.0, 1.0)), dt=st.floats(0.0, 0.2),
       stay=st.floats(0.0, 0.95))
def test_chain_with_terminal_swing_keeps_distributions(mu, dt, stay):
    chain = _chain(True, stay)
    assert chain.n_states == 6
    P = transition_for_dt(chain.P, dt, CFG.transition_dt)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, atol=1e-12)
    mu = (mu + 1e-6) / (mu + 1e-6).sum()
    c, c_models, mix = chain.model_mixing(mu, P)
    np.testing.assert_allclose(c.sum(), 1.0)
    # states and models are each floored at 1e-9 (imm._FLOOR): an all-but-empty state adds up to one floor
    np.testing.assert_allclose(c_models, chain.models(c), atol=1e-8)
    np.testing.assert_allclose(mix.sum(axis=0), 1.0, atol=1e-9)
    np.testing.assert_allclose(chain.phases(mu).sum(), 1.0)


def test_terminal_swing_moves_like_the_next_double_support_and_counts_as_swing():
    chain = _chain(True)
    lsrs, rds = GaitPhase.LEFT_STANCE_RIGHT_SWING, GaitPhase.RIGHT_DOUBLE_SUPPORT
    rsls, lds = GaitPhase.RIGHT_STANCE_LEFT_SWING, GaitPhase.LEFT_DOUBLE_SUPPORT
    assert chain.model[4] == rds and chain.phase[4] == lsrs
    assert chain.model[5] == lds and chain.phase[5] == rsls
    # a single support reaches its double support only through its terminal state
    assert chain.P[lsrs, rds] == 0 and chain.P[lsrs, 4] == pytest.approx(CFG.transitions[lsrs, rds])
    assert chain.P[4, 4] == pytest.approx(0.4) and chain.P[4, rds] == pytest.approx(0.6)
    np.testing.assert_allclose(chain.P.sum(axis=1), 1.0)


def _double_support_scan(terminal: bool) -> int:
    """First scan named RDS by the chain's mode update when the motion models' likelihoods favour the right
    swing (LS/RSw) up to scan 9 and the right double support's model (both legs still) from scan 10 on."""
    chain = _chain(terminal)
    P = transition_for_dt(chain.P, 0.025, CFG.transition_dt)
    mu = chain.from_phases([0.0, 1.0, 0.0, 0.0])
    for k in range(30):
        lam = np.ones(4)
        lam[GaitPhase.LEFT_STANCE_RIGHT_SWING if k < 10 else GaitPhase.RIGHT_DOUBLE_SUPPORT] = 50.0
        c, _, _ = chain.model_mixing(mu, P)
        mu = update_mode_probabilities(c, chain.state_likelihood(lam))
        if int(np.argmax(chain.phases(mu))) == GaitPhase.RIGHT_DOUBLE_SUPPORT:
            return k
    return 99


def test_terminal_swing_names_the_double_support_a_scan_after_the_leg_stops():
    # a leg stops at laser height a little before its heel strikes: the plain chain names the double support
    # as soon as the leg moves like a stance leg, the chain with terminal swing only once that has lasted
    assert _double_support_scan(False) == 10
    assert 11 <= _double_support_scan(True) <= 12  # terminal_swing_stay 0.4 per 40 ms: 1-2 scans of 25 ms


def test_separation_term_down_weights_double_support_with_the_legs_side_by_side():
    from gaitstab_ros.legs.imm import weigh_double_support_by_separation
    mu = np.array([0.4, 0.1, 0.3, 0.2])  # LDS, LS/RSw, RDS, RS/LSw
    ds = np.array([True, False, True, False])
    # legs side by side (0): DS weighed by sigmoid(-0.15 / 0.03) = 0.006693; SS by 1
    f = 1.0 / (1.0 + np.exp(5.0))
    expect = mu * np.where(ds, f, 1.0)
    out = weigh_double_support_by_separation(mu, ds, 0.0, 0.15, 0.03)
    np.testing.assert_allclose(out, expect / expect.sum(), rtol=1e-9)
    # half weight at the threshold, in either direction of the lead
    for sep in (0.15, -0.15):
        out = weigh_double_support_by_separation(mu, ds, sep, 0.15, 0.03)
        expect = mu * np.where(ds, 0.5, 1.0)
        np.testing.assert_allclose(out, expect / expect.sum(), rtol=1e-9)
    # a step apart: (almost) unchanged; switched off: unchanged
    np.testing.assert_allclose(weigh_double_support_by_separation(mu, ds, 0.4, 0.15, 0.03), mu, atol=1e-3)
    assert weigh_double_support_by_separation(mu, ds, 0.0, 0.0, 0.03) is mu
