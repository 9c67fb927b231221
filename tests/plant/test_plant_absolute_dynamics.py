"""The absolute-angle form of the dynamics against the Christoffel form it replaces in the FMU.

Both come from the same Lagrangian but share no code: :mod:`plant.lagrangian` differentiates the
kinetic energy of the link positions symbolically (``M`` as a Hessian, ``C`` from the Christoffel
symbols) and solves eq. (1) by CasADi's QR; :mod:`plant.absolute_dynamics` writes the closed form
in the absolute angles by hand and solves it by ``L D L^T``.  So agreement at random arms,
payloads and states is a check of the hand-written form.
"""

from __future__ import annotations

import casadi
import numpy as np
import pytest

from plant.absolute_dynamics import forward_dynamics_expr, joint_space_terms, ldl_solve
from plant.arm import Link, Manipulator
from plant.errors import ConfigurationError
from plant.lagrangian import derive_model
from plant.printed import printed_model


def _random_arm(rng, n: int) -> Manipulator:
    links = tuple(
        Link(m=rng.uniform(0.5, 5.0), l=rng.uniform(0.1, 0.6), r_c=rng.uniform(0.01, 0.6),
             I_c=rng.uniform(0.0, 0.2))
        for _ in range(n)
    )
    return Manipulator(links=links, g=9.81, F_c=tuple(rng.uniform(0.0, 2.0, n)),
                       F_v=tuple(rng.uniform(0.0, 3.0, n)), d_amp=tuple(rng.uniform(0.0, 5.0, n)),
                       d_omega=rng.uniform(0.5, 3.0), payload=rng.uniform(0.0, 2.0),
                       name=f"random {n}-link")


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_qdd_equals_the_christoffel_form(rng, n):
    model = derive_model(_random_arm(rng, n))
    fast = casadi.Function("fast", [model.t, model.q, model.qd, model.tau, model.p],
                           [forward_dynamics_expr(model)])
    p = model.p_values
    for _ in range(20):
        t = rng.uniform(0.0, 10.0)
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-4.0, 4.0, n)
        tau = rng.uniform(-50.0, 50.0, n)
        a = np.array(fast(t, q, qd, tau, p)).ravel()
        b = np.array(model.forward_dynamics_p(t, q, qd, tau, p)).ravel()
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * max(1.0, np.max(np.abs(b))))


@pytest.mark.parametrize("n", [2, 3, 5])
def test_joint_space_terms_rebuild_M_and_the_bias(rng, n):
    """``L^T H L = M`` and ``L^T b = C qd + G`` of the Lagrangian derivation."""
    model = derive_model(_random_arm(rng, n))
    M_abs, bias_abs = joint_space_terms(model)
    diff = casadi.Function("diff", [model.q, model.qd, model.p],
                           [M_abs - model.M_expr,
                            bias_abs - casadi.mtimes(model.C_expr, model.qd) - model.G_expr])
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-4.0, 4.0, n)
        dM, dbias = (np.array(v) for v in diff(q, qd, model.p_values))
        assert np.max(np.abs(dM)) < 1e-13
        assert np.max(np.abs(dbias)) < 1e-11


def test_ldl_solve_solves_a_symmetric_positive_definite_system(rng):
    n = 5
    B = rng.normal(size=(n, n))
    A = B @ B.T + n * np.eye(n)
    rhs = rng.normal(size=n)
    A_sx = [[casadi.SX(A[i, j]) for j in range(n)] for i in range(n)]
    x = np.array([float(casadi.evalf(v)) for v in ldl_solve(A_sx, [casadi.SX(r) for r in rhs])])
    np.testing.assert_allclose(x, np.linalg.solve(A, rhs), rtol=1e-13)


@pytest.mark.parametrize("n", [3, 6])
def test_fewer_operations_than_the_christoffel_form(n, rng):
    """What the FMU evaluates per stage once the parameter-only parts are hoisted out."""
    model = derive_model(_random_arm(rng, n))
    p = casadi.SX.sym("p", model.p.numel())

    def ops(expr):
        expr = casadi.cse(casadi.substitute(expr, model.p, p))
        body, held, _ = casadi.extract_parametric(expr, p)
        f = casadi.Function("f", [model.t, model.q, model.qd, model.tau, p, casadi.vertcat(*held)],
                            [body], {"cse": True})
        return f.n_instructions()

    assert ops(forward_dynamics_expr(model)) < ops(model.qdd_expr) / 3


def test_refuses_the_printed_model():
    with pytest.raises(ConfigurationError, match="derived from a plant.Manipulator"):
        forward_dynamics_expr(printed_model())
