"""The symbolic ARNN law against the numpy reference, and the identities of eqs. (33)-(38)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from controller.arnn import SIGNALS, arnn_functions, state_names, weight_count
from controller.parameters import ParameterSet
from controller.reference import arnn_reference, basis
from controller_test_helpers import as_dict, assert_close, evaluate, random_inputs

ID = "ARNNController"


@pytest.fixture(scope="module")
def functions():
    return {n: arnn_functions(n) for n in (1, 2, 3, 6)}


def test_weight_count_is_120_for_three_joints(functions):
    assert weight_count(3) == 120
    assert functions[3].ode.size1_in(1) == 120
    assert len(state_names(3)) == 120


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_state_names_are_unique_structured_names(functions, n):
    names = state_names(n)
    assert len(set(names)) == len(names) == 2 * 5 * n * (n + 1)
    assert all(re.fullmatch(r"W_[MCGF]\[[0-9]+(,[0-9]+)+\]", s) for s in names)
    assert names[0] == "W_M[1,1,1]" and names[-1] == f"W_F[{n},5]"
    assert functions[n].output.size1_out(0) == 6 * n + 4  # tau q_d z1 z2 y_hat tau_smc, 4 norms


@pytest.mark.parametrize("n", [1, 2, 3, 6])
@pytest.mark.parametrize("variant", [{}, {"boundary_layer": 0.3}, {"tau_limit": 50.0},
                                     {"xi": 2.0, "rbf_width": 0.6, "L2": 40.0}])
def test_symbolic_law_equals_numpy_reference(functions, rng, n, variant):
    ps = ParameterSet.default(ID, n).replace(**variant)
    P = as_dict(ps)
    for _ in range(10):
        t, q, qd = random_inputs(rng, n)
        x = rng.normal(0.0, 2.0, weight_count(n))
        xdot, sig = evaluate(functions[n], t, x, q, qd, ps)
        xdot_ref, sig_ref = arnn_reference(t, x, q, qd, P)
        assert_close(xdot, xdot_ref, what="weight derivatives")
        for s in SIGNALS:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


def test_tau_is_law_33_of_the_observables(functions, rng):
    """tau = y_hat + L2 z2 + z1 + tau_smc with each term recomputed by hand."""
    ps = ParameterSet.default(ID)
    L1, L2, eta_P, xi = ps["L1"], ps["L2"], ps["eta_P"], ps["xi"][0]
    for _ in range(10):
        t, q, qd = random_inputs(rng, 3)
        x = rng.normal(0.0, 1.0, 120)
        _, sig = evaluate(functions[3], t, x, q, qd, ps)
        q_d = np.array([np.sin(1.5 * t), 0.5 * np.sin(2 * t), np.sin(1.5 * t)])
        qd_d = np.array([1.5 * np.cos(1.5 * t), np.cos(2 * t), 1.5 * np.cos(1.5 * t)])
        z1 = q_d - q
        z2 = qd_d + L1 * z1 - qd
        tau_smc = xi * z2 / np.linalg.norm(z2) + eta_P * np.sign(z2)
        assert_close(sig["z1"], z1, what="z1")
        assert_close(sig["z2"], z2, what="z2")
        assert_close(sig["tau_smc"], tau_smc, what="tau_smc")
        assert_close(sig["tau"], sig["y_hat"] + L2 * z2 + z1 + tau_smc, what="tau (33)")


def test_y_hat_from_single_weights_is_the_basis_function(functions, rng):
    """One weight 1 and all others 0 picks one basis value into one place of (35)."""
    ps = ParameterSet.default(ID)
    t, q, qd = random_inputs(rng, 3)
    names = state_names(3)
    centres, d = ps["rbf_centre"], ps["rbf_width"][0]
    _, sig0 = evaluate(functions[3], t, np.zeros(120), q, qd, ps)
    alpha1 = sig0["z2"] + qd
    qd_d = alpha1 - 80.0 * sig0["z1"]
    alpha1_dot = (-np.array([1.5**2 * np.sin(1.5 * t), 0.5 * 4 * np.sin(2 * t), 1.5**2 * np.sin(1.5 * t)])
                  + 80.0 * (qd_d - qd))

    def gauss(s, c):
        return np.exp(-np.sum((s - c) ** 2) / (2 * d * d))

    cases = {
        "W_M[2,3,4]": (1, gauss(q, centres[3]) * alpha1_dot[2]),
        "W_C[3,1,2]": (2, gauss(np.r_[q, qd], centres[1]) * alpha1[0]),
        "W_G[1,5]": (0, gauss(q, centres[4])),
        "W_F[2,1]": (1, gauss(qd, centres[0])),
    }
    for name, (row, value) in cases.items():
        x = np.zeros(120)
        x[names.index(name)] = 1.0
        _, sig = evaluate(functions[3], t, x, q, qd, ps)
        expected = np.zeros(3)
        expected[row] = value
        assert_close(sig["y_hat"], expected, what=name)


def test_learning_terms_are_the_lyapunov_cross_terms(functions, rng):
    """With eta = 0: sum_i <W_i, W_i'> / k_i = z2^T y_hat (what cancels in (41)-(42))."""
    ps = ParameterSet.default(ID).replace(eta_M=0, eta_C=0, eta_G=0, eta_F=0)
    k = np.repeat([15.0, 25.0, 25.0, 20.0], [45, 45, 15, 15])
    for _ in range(5):
        t, q, qd = random_inputs(rng, 3)
        x = rng.normal(0.0, 1.0, 120)
        xdot, sig = evaluate(functions[3], t, x, q, qd, ps)
        assert_close(np.sum(x * xdot / k), sig["z2"] @ sig["y_hat"], what="cross terms")


def test_e_modification_is_the_leakage_with_norm_of_z2(functions, rng):
    """W' (W) - W' (0) = -eta k ||z2|| W per block, eq. (38)."""
    ps = ParameterSet.default(ID).replace(eta_M=0.1, eta_C=0.2, eta_G=0.3, eta_F=0.4)
    eta_k = np.repeat([0.1 * 15, 0.2 * 25, 0.3 * 25, 0.4 * 20], [45, 45, 15, 15])
    t, q, qd = random_inputs(rng, 3)
    x = rng.normal(0.0, 1.0, 120)
    xdot, sig = evaluate(functions[3], t, x, q, qd, ps)
    xdot0, _ = evaluate(functions[3], t, np.zeros(120), q, qd, ps)
    assert_close(xdot - xdot0, -eta_k * np.linalg.norm(sig["z2"]) * x, rtol=1e-11, what="leakage")


def test_robust_term_is_zero_where_z2_is_zero(functions):
    """On q = q_d, qd = alpha1 the errors vanish and tau = y_hat exactly."""
    ps = ParameterSet.default(ID)
    t = 0.8
    q = np.array([np.sin(1.5 * t), 0.5 * np.sin(2 * t), np.sin(1.5 * t)])
    qd = np.array([1.5 * np.cos(1.5 * t), np.cos(2 * t), 1.5 * np.cos(1.5 * t)])
    x = np.linspace(-1, 1, 120)
    xdot, sig = evaluate(functions[3], t, x, q, qd, ps)
    assert np.all(np.abs(sig["z2"]) < 1e-15)
    assert np.all(np.isfinite(xdot)) and np.all(np.isfinite(sig["tau"]))
    assert np.all(sig["tau_smc"] == 0.0)
    assert_close(sig["tau"], sig["y_hat"], what="tau at z2 = 0")


def test_boundary_layer_is_continuous_and_exact_outside(functions):
    """phi > 0: tau_smc -> 0 linearly as z2 -> 0; equals the paper's term for |z2_i| >= phi."""
    ps = ParameterSet.default(ID).replace(boundary_layer=0.2, xi=1.0)
    t = 0.0
    z2_dir = np.array([1.0, -2.0, 0.5])
    eta_P = ps["eta_P"]
    for scale, inside in ((1e-6, True), (10.0, False)):
        qd = np.array([1.5, 1.0, 1.5]) - scale * z2_dir       # q = q_d(0) = 0, so z2 = qd_d - qd
        _, sig = evaluate(functions[3], t, np.zeros(120), np.zeros(3), qd, ps)
        z2 = scale * z2_dir
        if inside:
            expected = z2 / 0.2 + eta_P * z2 / 0.2
        else:
            expected = z2 / np.linalg.norm(z2) + eta_P * np.sign(z2)
        assert_close(sig["tau_smc"], expected, what=f"tau_smc at |z2| ~ {scale}")


def test_torque_limit_clips_and_zero_means_none(functions, rng):
    t, q, qd = random_inputs(rng, 3)
    x = rng.normal(0, 5, 120)
    _, free = evaluate(functions[3], t, x, q, qd, ParameterSet.default(ID))
    limit = 0.5 * np.max(np.abs(free["tau"]))
    _, clipped = evaluate(functions[3], t, x, q, qd, ParameterSet.default(ID).replace(tau_limit=limit))
    assert_close(clipped["tau"], np.clip(free["tau"], -limit, limit), what="clipped tau")
    assert_close(clipped["y_hat"], free["y_hat"], what="y_hat is reported unclipped")


def test_basis_matches_equation_22():
    s = np.array([0.3, -0.2, 1.1])
    c = np.array([-1.0, 0.0, 0.5])
    expected = [np.exp(-(1.3**2 + 0.8**2 + 2.1**2) / 2), np.exp(-(0.09 + 0.04 + 1.21) / 2),
                np.exp(-(0.04 + 0.49 + 0.36) / 2)]
    np.testing.assert_allclose(basis(s, c, 1.0), expected, rtol=1e-14)


def test_initial_weights_are_zero_and_dense(functions):
    f = functions[3]
    x0 = f.initial_state(ParameterSet.default(ID).vector())
    assert x0.shape == (120, 1) and f.initial_state.sparsity_out(0).is_dense()
    assert np.all(x0.full() == 0.0)
    assert f.ode.sparsity_out(0).is_dense() and f.output.sparsity_out(0).is_dense()
