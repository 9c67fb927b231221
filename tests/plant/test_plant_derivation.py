"""The derived M, C, G, F, tau_d and forward dynamics against independent references.

The reference is recursive Newton-Euler in numpy (``plant_rnea_reference``),
which shares no code and no method with the Lagrangian derivation.
"""

from __future__ import annotations

import casadi
import numpy as np
import pytest

import plant
from plant_rnea_reference import coriolis_vector, gravity_vector, mass_matrix, rnea


def random_arm(rng: np.random.Generator, n: int) -> plant.Manipulator:
    """An arm with generic (all different, nonzero) link data, so no term can hide."""
    links = [
        plant.Link(m=rng.uniform(0.5, 5.0), l=rng.uniform(0.1, 0.6), r_c=rng.uniform(0.05, 0.5),
                   I_c=rng.uniform(0.001, 0.1))
        for _ in range(n)
    ]
    return plant.Manipulator(
        links, g=rng.uniform(5.0, 12.0), F_c=rng.uniform(0.1, 3.0, n), F_v=rng.uniform(0.0, 1.0, n),
        d_amp=rng.uniform(-2.0, 2.0, n), d_omega=rng.uniform(0.5, 3.0), name=f"random n={n}",
    )


def link_data(arm: plant.Manipulator):
    return ([lk.m for lk in arm.links], [lk.l for lk in arm.links],
            [lk.r_c for lk in arm.links], [lk.I_c for lk in arm.links])


@pytest.mark.parametrize("n", [2, 3, 6])
def test_M_C_G_equal_recursive_newton_euler(rng, n):
    arm = random_arm(rng, n)
    model = plant.derive_model(arm)
    data = link_data(arm)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.uniform(-3.0, 3.0, n)
        M = np.array(model.M(q))
        np.testing.assert_allclose(M, mass_matrix(*data, q), rtol=1e-12, atol=1e-12)
        Cqd = np.array(model.C(q, qd)) @ qd
        np.testing.assert_allclose(Cqd, coriolis_vector(*data, q, qd), rtol=1e-11, atol=1e-11)
        G = np.array(model.G(q)).ravel()
        np.testing.assert_allclose(G, gravity_vector(*data, q, arm.g), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("link_model", ["tip", "rod"])
def test_paper_arm_against_recursive_newton_euler(rng, link_model):
    model = plant.paper_arm(link_model)
    arm = plant.paper_manipulator(link_model)
    data = link_data(arm)
    for _ in range(10):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3), rng.uniform(-10, 10, 3)
        lhs = np.array(model.M(q)) @ qdd + np.array(model.C(q, qd)) @ qd + np.array(model.G(q)).ravel()
        np.testing.assert_allclose(lhs, rnea(*data, q, qd, qdd, 10.0), rtol=1e-12, atol=1e-11)


def test_single_link_closed_form(rng):
    m, l, r, I, g = 2.0, 0.5, 0.3, 0.04, 9.81
    model = plant.derive_model(plant.Manipulator([plant.Link(m, l, r, I)], g=g))
    for q in rng.uniform(-np.pi, np.pi, 5):
        assert float(model.M([q])) == pytest.approx(m * r**2 + I, rel=1e-14)
        assert float(model.G([q])) == pytest.approx(m * g * r * np.sin(q), rel=1e-13, abs=1e-14)
        assert float(model.C([q], [1.7])) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_M_symmetric_positive_definite_and_M_dot_equals_C_plus_CT(rng, n):
    """Identities of any Lagrangian arm: M = M^T > 0 and M' = C + C^T (Christoffel C)."""
    model = plant.derive_model(random_arm(rng, n))
    M_dot = casadi.Function("M_dot", [model.q, model.qd, model.p], [model.M_dot_expr])
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)
        M = np.array(model.M(q))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0
        C = np.array(model.C(q, qd))
        np.testing.assert_allclose(np.array(M_dot(q, qd, model.p_values)), C + C.T, atol=1e-12)
        # M' by central differences along qd, independent of casadi's AD
        e = 1e-6
        fd = (np.array(model.M(q + e * qd)) - np.array(model.M(q - e * qd))) / (2 * e)
        np.testing.assert_allclose(fd, C + C.T, atol=1e-7)


@pytest.mark.parametrize("n", [2, 3, 6])
def test_forward_dynamics_solves_equation_of_motion(rng, n):
    arm = random_arm(rng, n)
    model = plant.derive_model(arm)
    data = link_data(arm)
    for _ in range(10):
        t = rng.uniform(0, 10)
        q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
        qdd = np.array(model.forward_dynamics(t, q, qd, tau)).ravel()
        F = np.array(arm.F_c) * np.sign(qd) + np.array(arm.F_v) * qd
        tau_d = np.array(arm.d_amp) * np.sin(arm.d_omega * t)
        np.testing.assert_allclose(rnea(*data, q, qd, qdd, arm.g) + F + tau_d, tau, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(np.array(model.F(qd)).ravel(), F, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(np.array(model.tau_d(t)).ravel(), tau_d, rtol=1e-14, atol=1e-15)


def test_energy_balance(rng):
    """dE/dt = qd^T (tau - F - tau_d): the power balance of eq. (1), an identity of the Lagrangian."""
    arm = random_arm(rng, 3)
    model = plant.derive_model(arm)
    q, qd = model.q, model.qd
    E = model.energy(q, qd)
    dE = casadi.Function("dE", [q, qd], [casadi.jacobian(E, q), casadi.jacobian(E, qd)])
    for _ in range(10):
        t = rng.uniform(0, 5)
        qv, qdv, tau = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
        qdd = np.array(model.forward_dynamics(t, qv, qdv, tau)).ravel()
        Eq, Eqd = (np.array(a).ravel() for a in dE(qv, qdv))
        power = np.dot(qdv, tau - np.array(model.F(qdv)).ravel() - np.array(model.tau_d(t)).ravel())
        assert Eq @ qdv + Eqd @ qdd == pytest.approx(power, rel=1e-9, abs=1e-9)


def test_paper_arm_values():
    arm = plant.paper_manipulator()
    assert [lk.m for lk in arm.links] == [4.5, 3.2, 1.6]
    assert [lk.l for lk in arm.links] == [0.45, 0.34, 0.22]
    assert [lk.r_c for lk in arm.links] == [0.45, 0.34, 0.22]
    assert arm.g == 10.0 and arm.F_c == (2.0, 2.0, 2.0) and arm.d_amp == (2.0, 2.0, 2.0)
    assert arm.q0 == (0.1, 0.0, -0.1) and arm.qd0 == (0.0, 0.0, 0.0)
    rod = plant.paper_manipulator("rod")
    assert [lk.r_c for lk in rod.links] == [0.225, 0.17, 0.11]
    assert rod.links[0].I_c == pytest.approx(4.5 * 0.45**2 / 12)


def test_parametric_functions_match_substituted(rng):
    model = plant.paper_arm()
    q, qd = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    np.testing.assert_allclose(np.array(model.M_p(q, model.p_values)), np.array(model.M(q)), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(np.array(model.C_p(q, qd, model.p_values)), np.array(model.C(q, qd)), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(np.array(model.G_p(q, model.p_values)), np.array(model.G(q)), rtol=1e-13, atol=1e-15)
