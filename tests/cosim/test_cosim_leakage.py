"""The e-modification's cap on the ARNN's weights, checked along a co-simulated run, and the model
the networks hold against the plant's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controller.parameters import ParameterSet
from cosim.experiments import leakage

#: The step of the run the invariant is checked on, and its length: the paper's step, long enough
#: for the start-up (where the weights grow fastest) and the first 0.3 s of tracking.
H, T_STOP = 1e-5, 0.3

#: Tolerance of the step-by-step invariant |w(t+h)| <= max(|w(t)|, r): the FMU's closed-form RK4
#: step of w' = -a w + b is a convex combination of w and the stage values b/a for a*dt < 1 (here
#: a*dt <= eta k ||z2|| h < 1e-2), exact up to its truncation (a dt)^5 / 120 < 1e-12 relative and a
#: few ulp of round-off; 1e-9 leaves three orders beyond both, on any IEEE-754 CPU.
TOL = 1e-9


@pytest.fixture(scope="module")
def run(paper_fmus):
    """The paper's ARNN run (with the disturbance) recorded at every communication point."""
    from cosim.experiments.experiment import cosimulation_for, record_for
    from cosim.experiments.scenarios import ARNN_DIST

    with cosimulation_for(ARNN_DIST, paper_fmus) as sim:
        res = sim.run(h=H, t_stop=T_STOP, record=record_for(sim) + leakage.weight_names(3, 5), record_every=1,
                      progress=False)
    params = res.metadata["parameters_in_effect"]["controller"]
    return res, params, leakage.signals_of(res, params, 3)


def test_every_weight_obeys_the_e_modification_cap_step_by_step(run):
    """|w(t_{i+1})| <= max(|w(t_i)|, r_i), r_i the bound on Xi_l |s_j| |z2_k| / (eta ||z2||) over the
    step: what (38) implies, from any instant on."""
    _, params, sig = run
    checks = leakage.cap_check(sig, leakage.step_slack(params, H))
    for block, c in checks.items():
        assert c.worst <= 1 + TOL, c
        assert c.largest > 0, c
    # the G network's weights stay within 1/eta of 0 (s_j = 1, Xi <= 1)
    assert checks["W_G"].largest <= 1 / 0.5


def test_the_cap_check_sees_a_law_whose_leakage_is_not_the_papers(run):
    """The same weights judged with a leakage 1 % or 2x larger than the FMU's violate the cap:
    the check is sharp enough to tell the law's eta."""
    _, params, sig = run
    slack = leakage.step_slack(params, H)
    for factor in (1.01, 2.0):
        wrong = dataclasses.replace(sig, eta={b: factor * v for b, v in sig.eta.items()})
        assert max(c.worst for c in leakage.cap_check(wrong, slack).values()) > 1 + 1e-7, factor


def test_the_pointwise_bound_is_not_implied(run):
    """The weights lag their moving fixed point: many instants have |w(t)| > r(t)."""
    _, params, sig = run
    checks = leakage.cap_check(sig, leakage.step_slack(params, H))
    assert checks["W_M"].pointwise > 0.1 and checks["W_F"].pointwise > 0.01


def test_the_fixed_point_of_frozen_inputs_is_where_the_law_stops(rng):
    """With the inputs and the time frozen, W* = Xi_l s_j z2_k / (eta ||z2||) makes (38) zero."""
    from controller.arnn import arnn_functions
    from controller.reference import _errors, basis

    f = arnn_functions(3, 5, servo=True)  # the build with a rate per row (k_joint), techniques off
    ps = ParameterSet.default("ARNNServoController").replace(k_joint=(1.0, 3.0, 0.5))
    P = {d: ps[d] for d, _ in ps.values}
    for _ in range(5):
        t, q, qd = rng.uniform(0, 5), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        _, _, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
        c, d = P["rbf_centre"], float(P["rbf_width"][0])
        Xi_M, Xi_C, Xi_F = basis(q, c, d), basis(np.r_[q, qd], c, d), basis(qd, c, d)
        nz, eta = np.linalg.norm(z2), 0.5
        W_M = np.einsum("l,j,k->kjl", Xi_M, alpha1_dot, z2) / (eta * nz)
        W_C = np.einsum("l,j,k->kjl", Xi_C, alpha1, z2) / (eta * nz)
        W_G, W_F = np.outer(z2, Xi_M) / (eta * nz), np.outer(z2, Xi_F) / (eta * nz)
        x = np.concatenate([W_M.ravel(), W_C.ravel(), W_G.ravel(), W_F.ravel(), np.zeros(9)])  # + inert filter
        xdot = np.asarray(f.ode(t, x, np.r_[q, qd], ps.vector())).ravel()[:-9]
        scale = 25 * 3.0 * nz * np.abs(x).max()  # the size of each of the law's two terms
        assert np.abs(xdot).max() <= 1e-13 * scale


def test_learned_model_compares_the_estimates_with_the_plants_model(run):
    """M_hat and G_hat are the weights against the bases; the true M, G those of the plant's model."""
    import plant

    res, params, sig = run
    M_hat, G_hat = leakage.estimates(sig)
    k = len(sig.t) // 2
    assert M_hat[k, 0, 1] == pytest.approx(float(sig.W["W_M"][k, 0, 1] @ sig.Xi["W_M"][k]), rel=1e-14)
    M, G = leakage.true_model(sig.q[k:k + 1], res.metadata["parameters_in_effect"]["plant"])
    arm = plant.paper_arm("tip")
    assert np.allclose(M[0], np.asarray(arm.M(sig.q[k])), rtol=1e-12)
    assert np.allclose(G[0], np.asarray(arm.G(sig.q[k])).ravel(), rtol=1e-12)
    model = leakage.learned_model(sig, res.metadata["parameters_in_effect"]["plant"], 0.15)
    assert model.G_cap == 10.0 and np.all(model.G_hat_max <= model.G_cap)
    assert model.M_mean[0, 0] == pytest.approx(4.5, abs=0.3)  # M_11 of the tip arm near its pose
