"""The exact polynomial engine behind the Property 2 proof: it proves zeros and never invents them."""

from __future__ import annotations

import casadi
import pytest

from plant.exact_algebra import NotPolynomialError, polynomial_outputs, vanishes_identically


def _f(*exprs, x):
    return casadi.Function("f", [x], [casadi.vertcat(*exprs)])


def test_zero_and_nonzero():
    x = casadi.SX.sym("x", 2)
    a = casadi.sin(x[0] + x[1]) * (x[0] - x[1])
    b = x[0] * casadi.sin(x[1] + x[0]) - casadi.sin(x[0] + x[1]) * x[1]  # same polynomial, other graph
    assert vanishes_identically(_f(a - b, x=x)) == (True, 0)
    assert vanishes_identically(_f(a - 1.000001 * b, x=x)) == (False, 1)


def test_division_by_constants_and_powers():
    x = casadi.SX.sym("x", 1)
    R, out, atoms = polynomial_outputs(_f(x[0] ** 3 / 4 - 0.25 * x[0] * x[0] * x[0], x=x))
    assert out[0][0] == 0
    with pytest.raises(NotPolynomialError, match="division"):
        polynomial_outputs(_f(1 / (1 + x[0] ** 2), x=x))
    with pytest.raises(NotPolynomialError, match="OP_SQRT"):
        polynomial_outputs(_f(casadi.sqrt(1 + x[0] ** 2), x=x))
    with pytest.raises(NotPolynomialError, match="trigonometric function of a trigonometric"):
        polynomial_outputs(_f(casadi.sin(casadi.cos(x[0])), x=x))


def test_pythagorean_reduction():
    x = casadi.SX.sym("x", 2)
    # casadi itself folds (sin^2 + cos^2) into 1; spread over a product it survives
    e = casadi.sin(x[0]) ** 2 * x[1] + casadi.cos(x[0]) ** 2 * x[1] - x[1]
    assert vanishes_identically(_f(e, x=x)) == (False, 1)
    assert vanishes_identically(_f(e, x=x), pythagorean=True) == (True, 0)
