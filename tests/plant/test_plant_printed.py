"""The paper's printed model: its G equals the derived tip-mass G term for term; literal transcription."""

from __future__ import annotations

import casadi
import numpy as np
import pytest

import plant
from plant.exact_algebra import vanishes_identically
from plant.lagrangian import lagrangian_expressions
from plant.printed import printed_model


def printed_G_typed_here(q, m, l, g):
    """The paper's G1, G2, G3, typed again from the paper (section 4), independent of plant.printed."""
    s1, s12, s123 = np.sin(q[0]), np.sin(q[0] + q[1]), np.sin(q[0] + q[1] + q[2])
    return np.array([
        (m[0] + m[1] + m[2]) * g * l[0] * s1 + (m[1] + m[2]) * g * l[1] * s12 + m[2] * g * l[2] * s123,
        (m[1] + m[2]) * g * l[1] * s12 + m[2] * g * l[2] * s123,
        m[2] * g * l[2] * s123,
    ])


def test_derived_tip_G_equals_printed_G_numerically(rng):
    for _ in range(10):
        m, l, g = rng.uniform(0.5, 5, 3), rng.uniform(0.1, 0.6, 3), rng.uniform(5, 12)
        model = plant.derive_model(plant.Manipulator([plant.Link.point_mass_at_tip(a, b) for a, b in zip(m, l)], g=g))
        q = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(np.array(model.G(q)).ravel(), printed_G_typed_here(q, m, l, g), rtol=1e-13, atol=1e-13)


def test_derived_tip_G_equals_printed_G_term_for_term():
    """Exact: derived G (r_c = l, I_c = 0, no payload, masses and lengths symbolic) minus printed G is the zero polynomial."""
    e = lagrangian_expressions(3)
    names = plant.parameter_names(3)
    p = {nm: e.p[i] for i, nm in enumerate(names)}
    tip = casadi.vertcat(*[p[f"l[{k}]"] for k in (1, 2, 3)], 0, 0, 0, 0)
    r_and_I = casadi.vertcat(*[p[f"r_c[{k}]"] for k in (1, 2, 3)], *[p[f"I_c[{k}]"] for k in (1, 2, 3)], p["payload"])
    G_tip = casadi.substitute(e.G, r_and_I, tip)
    pm = printed_model()
    pmp = dict(zip(pm.p_names, casadi.vertsplit(pm.p)))
    G_printed = casadi.substitute(
        pm.G_expr,
        casadi.vertcat(pm.q, *[pmp[nm] for nm in ("m[1]", "m[2]", "m[3]", "l[1]", "l[2]", "l[3]", "g")]),
        casadi.vertcat(e.q, *[p[nm] for nm in ("m[1]", "m[2]", "m[3]", "l[1]", "l[2]", "l[3]", "g")]),
    )
    diff = casadi.Function("G_diff", [e.q, e.p], [G_tip - G_printed])
    assert vanishes_identically(diff) == (True, 0)
    # and the check is not vacuous: a wrong term is detected
    wrong = casadi.Function("G_wrong", [e.q, e.p], [G_tip - 1.0001 * G_printed])
    assert vanishes_identically(wrong)[0] is False


def test_printed_M_C_literal_values():
    """Spot values of the literal transcription at a named pose, computed by hand from the printed formulas."""
    pm = printed_model()
    q = np.array([0.3, 0.7, -0.4])
    qd = np.array([0.5, -1.0, 2.0])
    p1, p2, p3, l1, l2, l3 = 4.5, 3.2, 1.6, 0.45, 0.34, 0.22
    c2, c3, c23 = np.cos(q[1]), np.cos(q[2]), np.cos(q[1] + q[2])
    M11 = p2 * (l1 + 0.5 * l2 * c2) ** 2 + p1 * l1**2 / 3 + 0.5 * l2 * (l1 + l3 * c23 + l2 * np.cos(q[1] ** 2))
    M22 = (p2 * l2**2 / 4 + p1 * l3**2 / 12 + p3 * l2**2 / 4 + p1 * l3**2 / 12 * c23**2
           + p1 * l2**2 / 12 * np.cos(q[1] ** 2) + p3 * l1 * l3 * c23 + 2 * p3 * l2 * l3 * c3)
    M23 = p1 * l3**2 / 12 + 0.25 * p3 * l2 * l3 * c3
    M33 = (p1 / 12 + p3 / 4) * l3**2
    expected_M = np.array([[M11, 0, 0], [0, M22, M23], [0, M23, M33]])
    np.testing.assert_allclose(np.array(pm.M(q)), expected_M, rtol=1e-14)
    s2, s3, s23 = np.sin(q[1]), np.sin(q[2]), np.sin(q[1] + q[2])
    C31 = (-p3 * l1 * l3 * s23 * (qd[1] + qd[2]) - p3 * l2 * l3 * s3 * qd[2]
           + p3 * l1 * l3 * s23 * (qd[1] + qd[0] + qd[2]) + p3 * l2 * l3 * s23 * (2 * qd[1] + qd[0] + qd[2]))
    C11 = -2 * (p2 + p3) * l1 * l2 * s2 * qd[1] - 2 * p3 * l2 * l3 * s3 * qd[2] - 2 * p3 * l1 * l3 * s23 * (qd[1] + qd[2])
    C = np.array(pm.C(q, qd))
    assert C[2, 0] == pytest.approx(C31, rel=1e-14)
    assert C[0, 0] == pytest.approx(C11, rel=1e-14)
    assert C[2, 2] == 0.0 and C[2, 1] == pytest.approx(p3 * l2 * l3 * s3 * qd[2], rel=1e-14)
