"""The RBFNN's weight law learns: known ideal weights, predicted rates, the leakage cap, what it can represent.

The weight law is driven through the controller's own CasADi ``ode`` function:
at each evaluation the measured velocity is chosen so that the filtered error
is ``r = gamma (W*^T Xi - W^T Xi)``, the quasi-static closed loop
``r ~ (f - y_hat) / K_v`` with a target ``f = W*^T Xi`` that the network can
represent exactly.  Then (``eta_W = 0``) each row obeys

    W~' = -k_W gamma Xi Xi^T W~,     W~ = W - W*,

so at a fixed input the output error decays as ``exp(-k_W gamma ||Xi||^2 t)``
and along a persistently exciting input ``W -> W*`` at the rate of the
averaged matrix ``k_W gamma <Xi Xi^T>``.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import DimensionError, ParameterError
from controller.parameters import ParameterSet
from controller.rbfnn import rbfnn_functions
from controller.reference import lattice_basis, trajectory
from controller_test_helpers import as_dict


def _driver(n, m, ps, W_star, gamma, q_of_t):
    """``W' = ode(t, W, u(t, W), p)`` with ``u`` chosen so that ``r = gamma (W* - W) Xi``."""
    f = rbfnn_functions(n, m)
    P = as_dict(ps)
    p = ps.vector()

    def rhs(t, x):
        q = q_of_t(t)
        Xi = lattice_basis((q - P["rbf_q_offset"]) / P["rbf_q_range"], P["rbf_centre"], P["rbf_width"][0])
        W = x.reshape(n, Xi.size)
        r = gamma * (W_star - W) @ Xi
        q_d, qd_d, _ = trajectory(t, P)
        qd = qd_d + P["L1"] * (q_d - q) - r  # so that r = z1' + L1 z1 takes the value above
        return f.ode(t, x, np.concatenate([q, qd]), p).full().ravel(), Xi

    return rhs


def _rk4(rhs, x, t0, t1, dt):
    steps = round((t1 - t0) / dt)
    t = t0
    for _ in range(steps):
        k1 = rhs(t, x)[0]
        k2 = rhs(t + dt / 2, x + dt / 2 * k1)[0]
        k3 = rhs(t + dt / 2, x + dt / 2 * k2)[0]
        k4 = rhs(t + dt, x + dt * k3)[0]
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    return x


def test_output_error_decays_at_the_predicted_rate_at_a_fixed_input(rng):
    """Fixed q: e = (W* - W) Xi obeys e' = -k_W gamma ||Xi||^2 e exactly (eta_W = 0)."""
    n, m = 2, 3
    ps = ParameterSet.default("RBFNNController", n, m).replace(eta_W=0.0)
    gamma = 1.0 / ps["L2"][0]
    q_fixed = np.array([0.3, -0.2])
    N = m**n
    W_star = rng.normal(0, 20, (n, N))
    rhs = _driver(n, m, ps, W_star, gamma, lambda t: q_fixed)
    Xi = rhs(0.0, np.zeros(n * N))[1]
    rate = ps["k_W"][0] * gamma * Xi @ Xi
    T = 1e-3 * round(3.0 / rate / 1e-3)  # about three time constants
    x = _rk4(rhs, np.zeros(n * N), 0.0, T, 1e-3)
    e0 = W_star @ Xi
    eT = (W_star - x.reshape(n, N)) @ Xi
    np.testing.assert_allclose(eT, e0 * np.exp(-rate * T), rtol=1e-8)


def test_weights_converge_to_the_ideal_weights_along_a_persistently_exciting_input(rng):
    """q(t) = 1.2 sin(5 t) sweeps the five nodes: W -> W*, as the linear ODE W~' = -k_W gamma Xi Xi^T W~ predicts.

    The prediction is independent of the controller code: the monodromy matrix of that ODE over
    one input period, integrated in numpy with a ten times finer step.  A narrower width than the
    default (0.25) keeps the slowest direction (the alternating pattern of neighbouring nodes,
    eigenvalue 0.09 /s of the averaged matrix here, 0.004 /s at the default width) short enough
    for a test.
    """
    n, m = 1, 5
    ps = ParameterSet.default("RBFNNController", n, m).replace(eta_W=0.0, rbf_width=0.25)
    P = as_dict(ps)
    gamma = 1.0 / ps["L2"][0]
    omega = 5.0
    period = 2 * np.pi / omega
    W_star = rng.normal(0, 20, (1, m))
    q_of_t = lambda t: np.array([1.2 * np.sin(omega * t)])  # noqa: E731
    rhs = _driver(n, m, ps, W_star, gamma, q_of_t)

    def A(t):
        Xi = lattice_basis(q_of_t(t), P["rbf_centre"], 0.25)
        return ps["k_W"][0] * gamma * np.outer(Xi, Xi)

    steps = 2000
    dt = period / steps
    Phi = np.eye(m)
    for i in range(steps):
        t = i * dt
        k1 = -A(t) @ Phi
        k2 = -A(t + dt / 2) @ (Phi + dt / 2 * k1)
        k3 = -A(t + dt / 2) @ (Phi + dt / 2 * k2)
        k4 = -A(t + dt) @ (Phi + dt * k3)
        Phi = Phi + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    rho = max(abs(np.linalg.eigvals(Phi)))
    assert rho < 1  # persistently exciting: every direction of W is learned
    periods = round(3.0 / (-np.log(rho) / period) / period)  # about three slowest time constants
    predicted = W_star.ravel() - np.linalg.matrix_power(Phi, periods) @ W_star.ravel()
    x = _rk4(rhs, np.zeros(m), 0.0, periods * period, period / 200)
    np.testing.assert_allclose(x, predicted, rtol=1e-5, atol=1e-5 * np.abs(W_star).max())
    assert np.linalg.norm(x - W_star.ravel()) < 0.1 * np.linalg.norm(W_star)


@pytest.mark.parametrize("eta_W, expect_cap", [(0.5, True), (None, False)])
def test_leakage_caps_the_output_at_norm_xi_squared_over_eta(eta_W, expect_cap):
    """e-modification: from W = 0 the weights stay parallel to Xi and y' = k_W gamma ||Xi||^2 e (1 - eta y/||Xi||^2).

    So a target above ||Xi||^2 / eta_W is never reached (the ARNN's eta = 0.5 caps the output near
    3.5 N m here), while the RBFNN's default eta_W lets the output reach a 40 N m target.
    """
    n, m = 1, 5
    ps = ParameterSet.default("RBFNNController", n, m)
    if eta_W is not None:
        ps = ps.replace(eta_W=eta_W)
    gamma = 1.0 / ps["L2"][0]
    q_fixed = np.array([0.1])
    rhs = _driver(n, m, ps, np.zeros((1, m)), gamma, lambda t: q_fixed)
    Xi = rhs(0.0, np.zeros(m))[1]
    target = 40.0
    W_star = (target * Xi / (Xi @ Xi)).reshape(1, m)
    rhs = _driver(n, m, ps, W_star, gamma, lambda t: q_fixed)
    x = _rk4(rhs, np.zeros(m), 0.0, 10.0, 5e-3)
    y = x @ Xi
    cap = Xi @ Xi / ps["eta_W"][0]
    if expect_cap:
        assert cap < target
        np.testing.assert_allclose(y, cap, rtol=1e-6)
    else:
        assert cap > 10 * target
        np.testing.assert_allclose(y, target, rtol=1e-6)


def test_default_lattice_represents_the_papers_nonlinear_term():
    """Least squares along the paper's trajectory: W Xi(q_d) fits M qdd_d + C qd_d + G to a few per cent.

    (1.4, 1.5, 3.4 % RMS on joints 1, 2, 3 when written; joint 3 carries the smallest torque.)

    This is what the network is asked to learn once q ~ q_d (the Coulomb friction and tau_d,
    which are no function of q, are left out; they go to K_v r + v).
    """
    import plant

    arm = plant.paper_arm()
    ps = ParameterSet.default("RBFNNController")
    P = as_dict(ps)
    ts = np.linspace(0.0, 4 * np.pi, 2001)  # the reference's full period
    rows, targets = [], []
    for t in ts:
        q, qd, qdd = trajectory(t, P)
        rows.append(lattice_basis((q - P["rbf_q_offset"]) / P["rbf_q_range"], P["rbf_centre"], 0.5))
        targets.append(np.asarray(arm.M(q)) @ qdd + np.asarray(arm.C(q, qd)) @ qd
                       + np.asarray(arm.G(q)).ravel())
    X, Y = np.array(rows), np.array(targets)
    W, *_ = np.linalg.lstsq(X, Y, rcond=None)
    rel = np.sqrt(np.mean((X @ W - Y) ** 2, axis=0)) / np.sqrt(np.mean(Y**2, axis=0))
    assert np.all(rel < [0.02, 0.02, 0.05]), rel


@pytest.mark.parametrize("name, value, message", [
    ("rbf_q_range", 0.0, "'rbf_q_range[1]' = 0.0 is out of range: it must be > 0"),
    ("rbf_width", -0.5, "'rbf_width' = -0.5 is out of range: it must be > 0"),
    ("k_W", -1.0, "'k_W' = -1.0 is out of range: it must be >= 0"),
    ("eta_W", -1e-3, "'eta_W' = -0.001 is out of range: it must be >= 0"),
    ("xi", float("nan"), "'xi' = nan is out of range: it must be >= 0"),
])
def test_bad_values_are_refused_naming_the_parameter_and_its_range(name, value, message):
    with pytest.raises(ParameterError, match="RBFNNController parameter " + message.replace("[", "\\[")
                       .replace("]", "\\]").replace(".", "\\.")):
        ParameterSet.default("RBFNNController").replace(**{name: value})


def test_a_lattice_too_large_is_refused_with_the_fix():
    with pytest.raises(DimensionError, match=r"n = 6 joints, m = 5 levels and the full lattice has n N = 93750 "
                                             r"weights.*use fewer levels m \(m <= 3 for n = 6\) or a truncated "
                                             r"lattice \(order=2: 1590 weights\)"):
        rbfnn_functions(6, 5, order=None)
    assert len(rbfnn_functions(6, 3).states) == 6 * 3**6  # the full lattice fits: the default keeps it
    assert len(rbfnn_functions(6, 5).states) == 6 * 265  # it does not: two-joint interactions
    with pytest.raises(DimensionError, match="odd number of levels"):
        rbfnn_functions(6, 4, order=2)
    with pytest.raises(DimensionError, match="order = 0"):
        rbfnn_functions(3, 5, order=0)
