"""RBFNN, backstepping and PD baselines against their numpy references and their defining identities."""

from __future__ import annotations

import numpy as np
import pytest

from controller.backstepping import backstepping_functions
from controller.pd import pd_functions
from controller.parameters import ParameterSet
from controller.rbfnn import rbfnn_functions
from controller.reference import backstepping_reference, pd_reference, rbfnn_reference
from controller_test_helpers import as_dict, assert_close, evaluate, random_inputs


@pytest.fixture(scope="module")
def arm():
    import plant

    return plant.paper_arm()


@pytest.mark.parametrize("n, m", [(1, 5), (3, 5), (6, 2)])
@pytest.mark.parametrize("variant", [{}, {"boundary_layer": 0.3, "tau_limit": 40.0, "xi": 1.5,
                                          "rbf_q_offset": 0.2, "rbf_q_range": 0.7}])
def test_rbfnn_equals_reference(rng, n, m, variant):
    f = rbfnn_functions(n, m)
    ps = ParameterSet.default("RBFNNController", n, m).replace(**variant)
    for _ in range(10):
        t, q, qd = random_inputs(rng, n)
        x = rng.normal(0, 3, n * m**n)
        xdot, sig = evaluate(f, t, x, q, qd, ps)
        xdot_ref, sig_ref = rbfnn_reference(t, x, q, qd, as_dict(ps))
        assert_close(xdot, xdot_ref, what="RBFNN weight derivatives")
        for s in f.signals:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


def test_rbfnn_learning_term_is_the_lyapunov_cross_term(rng):
    """eta_W = 0: <W, W'> / k_W = r^T W Xi (Lewis's tr(W~^T F^-1 W~') cancellation).

    The torque is the PD baseline's L2 z2 + z1 plus the network and the ARNN's robust term.
    """
    f = rbfnn_functions(3)
    ps = ParameterSet.default("RBFNNController").replace(eta_W=0.0)
    t, q, qd = random_inputs(rng, 3)
    x = rng.normal(0, 1, 375)
    xdot, sig = evaluate(f, t, x, q, qd, ps)
    assert_close(x @ xdot / ps["k_W"][0], sig["z2"] @ sig["y_hat"], what="cross term")
    assert_close(sig["tau"], sig["y_hat"] + 60.0 * sig["z2"] + sig["z1"] + sig["tau_smc"],
                 what="Lewis tau with the z1 term")


@pytest.mark.parametrize("variant", [{}, {"xi": 1.5, "boundary_layer": 0.1}])
def test_backstepping_equals_reference_with_the_plant_model(rng, arm, variant):
    f = backstepping_functions(arm)
    ps = ParameterSet.default("BacksteppingController", 3, 1).replace(**variant)
    model = {k: (lambda *a, _f=getattr(arm, k): np.asarray(_f(*a)).reshape(_f.size_out(0)))
             for k in "MCGF"}
    for _ in range(10):
        t, q, qd = random_inputs(rng, 3)
        _, sig = evaluate(f, t, np.zeros(0), q, qd, ps)
        _, sig_ref = backstepping_reference(t, np.zeros(0), q, qd, as_dict(ps), model)
        for s in f.signals:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


def test_backstepping_cancels_the_true_dynamics(arm, rng):
    """With tau from law (18) and no disturbance, the plant obeys M z2' = -(C + L2) z2 - z1 - tau_smc.

    This is eq. (11) with (18) substituted; qdd comes from the plant's
    M qdd = tau - C qd - G - F and z2' = alpha1' - qdd.
    """
    f = backstepping_functions(arm)
    ps = ParameterSet.default("BacksteppingController", 3, 1)
    for _ in range(5):
        t, q, qd = random_inputs(rng, 3)
        _, sig = evaluate(f, t, np.zeros(0), q, qd, ps)
        M = np.asarray(arm.M(q))
        C = np.asarray(arm.C(q, qd))
        G = np.asarray(arm.G(q)).ravel()
        F = np.asarray(arm.F(qd)).ravel()
        qdd = np.linalg.solve(M, sig["tau"] - C @ qd - G - F)
        omega, a = np.array([1.5, 2.0, 1.5]), np.array([1.0, 0.5, 1.0])
        qdd_d = -a * omega**2 * np.sin(omega * t)
        qd_d = a * omega * np.cos(omega * t)
        alpha1_dot = qdd_d + 80.0 * (qd_d - qd)
        z2 = sig["z2"]
        lhs = M @ (alpha1_dot - qdd)
        rhs = -C @ z2 - 60.0 * z2 - sig["z1"] - sig["tau_smc"]
        assert_close(lhs, rhs, rtol=1e-9, what="closed loop (11)+(18)")


@pytest.mark.parametrize("n", [1, 3, 6])
def test_pd_equals_reference_and_formula(rng, n):
    f = pd_functions(n)
    ps = ParameterSet.default("PDController", n, 1).replace(L2=40.0)
    for _ in range(10):
        t, q, qd = random_inputs(rng, n)
        _, sig = evaluate(f, t, np.zeros(0), q, qd, ps)
        _, sig_ref = pd_reference(t, np.zeros(0), q, qd, as_dict(ps))
        for s in f.signals:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)
        # K_P = L2 L1 + 1, K_D = L2 on z1 = q_d - q
        L1 = ps["L1"]
        assert_close(sig["tau"], (40.0 * L1 + 1) * sig["z1"] + 40.0 * (sig["z2"] - L1 * sig["z1"]),
                     what="PD gains")
