"""``fmu_src.rk4``: the closed-form RK4 step of affine-diagonal laws against the staged rule,
its coefficients against the RK4 stability polynomial, and which models get it."""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest

from fmu_src import rk4
from fmu_src.codegen import build_functions


def _staged_scalar(a, b, x, t, dt):
    """Classical RK4 on x' = a(t) x + b(t) in plain floats (independent of CasADi)."""
    f = lambda s, y: a(s) * y + b(s)  # noqa: E731
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _coefficients(a1, a2, a3, dt):
    syms = [casadi.SX.sym(s) for s in ("a1", "a2", "a3", "dt")]
    a1s, a2s, a3s, dts = syms
    out = rk4.affine_coefficients(a1s, a2s, a3s, dts, 0.5 * dts, dts / 6.0)
    return [float(v) for v in casadi.Function("c", syms, list(out))(a1, a2, a3, dt)]


@pytest.mark.parametrize("z", [-2.5, -1.0, -0.1, 0.0, 0.3])
def test_constant_rate_gives_the_rk4_stability_polynomial(z):
    """For a constant a, 1 + D = R(a dt) = 1 + z + z^2/2 + z^3/6 + z^4/24 and the response to a
    constant b is b dt (1 + z/2 + z^2/6 + z^3/24)."""
    dt = 0.01
    a = z / dt
    D, w1, w2, w3 = _coefficients(a, a, a, dt)
    assert 1.0 + D == pytest.approx(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24, rel=1e-14, abs=1e-15)
    assert w1 + w2 + w3 == pytest.approx(dt * (1 + z / 2 + z**2 / 6 + z**3 / 24), rel=1e-14)
    assert w3 == pytest.approx(dt / 6, rel=1e-15)


def test_coefficients_reproduce_staged_rk4_of_a_time_varying_scalar_equation():
    a = lambda s: -3.0 - 2.0 * math.sin(5.0 * s)  # noqa: E731
    b = lambda s: math.cos(7.0 * s) + 0.5  # noqa: E731
    for t, x, dt in [(0.0, 1.0, 0.1), (0.37, -2.0, 0.05), (2.0, 0.3, 1e-4)]:
        D, w1, w2, w3 = _coefficients(a(t), a(t + dt / 2), a(t + dt), dt)
        closed = x + (D * x + w1 * b(t) + w2 * b(t + dt / 2) + w3 * b(t + dt))
        assert closed == pytest.approx(_staged_scalar(a, b, x, t, dt), rel=1e-14)


def _toy(kind: str) -> casadi.Function:
    t, x, u, p = casadi.SX.sym("t"), casadi.SX.sym("x", 3), casadi.SX.sym("u", 2), casadi.SX.sym("p", 2)
    if kind == "diagonal":  # a weight law: gain * basis(u) * error(t, u) - leakage(t, u) * x
        e = casadi.sin(3 * t) - u[0]
        xdot = (p[0] * casadi.exp(-u[1] ** 2) * casadi.vertcat(1.0, 2.0, u[0])) * e \
            - p[1] * casadi.fabs(e) * x
    elif kind == "coupled":  # linear, but x[1] drives x[0]
        xdot = casadi.vertcat(-x[0] + x[1], -x[1], -x[2] + t)
    else:  # nonlinear in x
        xdot = casadi.vertcat(-x[0] ** 3, -x[1], -x[2])
    return casadi.Function("toy", [t, x, u, p], [xdot])


@pytest.mark.parametrize("kind, closed", [("diagonal", True), ("coupled", False), ("cubic", False)])
def test_closed_form_only_for_affine_diagonal_laws(kind, closed):
    assert rk4.is_affine_diagonal(_toy(kind)) is closed
    assert rk4.step_function(_toy(kind))[1] is closed


def _staged_function(ode: casadi.Function) -> casadi.Function:
    syms = [casadi.SX.sym("t"), casadi.SX.sym("x", ode.size1_in(1)), casadi.SX.sym("u", ode.size1_in(2)),
            casadi.SX.sym("p", ode.size1_in(3)), casadi.SX.sym("dt"), casadi.SX.sym("half"),
            casadi.SX.sym("sixth")]
    t, x, u, p, dt, half, sixth = syms
    return casadi.Function("staged", syms, [rk4.staged(ode, t, x, ode(t, x, u, p), u, p, dt, half, sixth)])


def _worst_increment_error(ode, p, rng, samples=20):
    """Largest |closed - staged| relative to the largest increment |x_next - x|."""
    step, closed = rk4.step_function(ode)
    assert closed
    staged = _staged_function(ode)
    worst = 0.0
    for _ in range(samples):
        x = rng.normal(size=ode.size1_in(1)) * rng.uniform(0.0, 5.0)
        u = rng.normal(size=ode.size1_in(2))
        t, dt = rng.uniform(0.0, 10.0), 10.0 ** rng.uniform(-6, -2)
        args = (t, x, u, p, dt, 0.5 * dt, dt / 6.0)
        a = np.asarray(step(*args)).ravel()
        b = np.asarray(staged(*args)).ravel()
        worst = max(worst, np.max(np.abs(a - b)) / np.max(np.abs(b - x)))
    return worst


def test_toy_closed_form_equals_staged_rk4(rng):
    assert _worst_increment_error(_toy("diagonal"), np.array([2.0, 0.7]), rng) < 1e-13


@pytest.mark.parametrize("identifier", ["ARNNController", "RBFNNController"])
def test_weight_laws_step_in_closed_form_equal_to_staged_rk4(identifier, rng):
    from controller.fmu_spec import controller_spec
    from controller.parameters import ParameterSet

    ode = controller_spec(identifier).ode
    p = ParameterSet.default(identifier).vector()
    assert _worst_increment_error(ode, p, rng) < 1e-12
    # the point of it: fewer operations than the four stages (after common subexpressions)
    step = rk4.step_function(ode)[0]
    staged = _staged_function(ode)
    cost = [casadi.Function("f", f.sx_in(), [casadi.cse(f(*f.sx_in()))]).n_instructions()
            for f in (step, staged)]
    assert cost[0] < 0.5 * cost[1], cost


def test_staged_rule_for_the_plant_and_the_servo_variant():
    from controller.fmu_spec import arnn_servo_spec
    from plant.fmu_spec import manipulator_spec

    for spec in (manipulator_spec(), arnn_servo_spec()):
        assert not rk4.is_affine_diagonal(spec.ode), spec.model_identifier


def _generated_step(spec, rng):
    """out, rk4 and rk4k of the generated functions at a random point (with c from param, hold)."""
    funs, _, _ = build_functions(spec)
    nx, nu, np_ = (spec.ode.size1_in(i) for i in (1, 2, 3))
    from controller.parameters import ParameterSet

    p = ParameterSet.default(spec.model_identifier).vector()
    x, u, t, dt = rng.normal(size=nx), rng.normal(size=nu), 0.7, 1e-3
    c_p = funs["param"](p)
    c = casadi.vertcat(c_p, funs["hold"](u, p, c_p)) if funs["hold"].size1_out(0) else c_p
    y_out, first = funs["out"](t, x, u, p, c)
    step = (dt, 0.5 * dt, dt / 6.0)
    return funs, np.asarray(funs["rk4"](t, x, u, p, c, *step)), \
        np.asarray(funs["rk4k"](t, x, u, p, c, first, *step)), first


# distinct first-stage values: a rate per block (4; 1), an error product per row (ARNN: 9 rows of
# W_M, 9 of W_C, and z2_k for W_G and W_F alike; RBFNN: r_k)
@pytest.mark.parametrize("identifier, distinct", [("ARNNController", 4 + 9 + 9 + 3), ("RBFNNController", 1 + 3)])
def test_out_hands_the_closed_form_its_first_stage_values_bit_for_bit(identifier, distinct, rng):
    """For a closed-form law, out gives the distinct time-t values of the step (a rate per block,
    an error product per row) instead of k1, and the step from them is the step from scratch, bit
    for bit (as k1 is for the staged rule); explicit Euler may not take them for a derivative."""
    from controller.fmu_spec import controller_spec

    funs, full, given, first = _generated_step(controller_spec(identifier), rng)
    assert funs["out"].name_out(1) == "stage1" and first.numel() == distinct
    assert np.array_equal(full, given)


def test_out_gives_k1_to_the_staged_rule_and_nothing_without_outputs(rng):
    from controller.fmu_spec import arnn_servo_spec
    from plant.fmu_spec import manipulator_spec

    funs, _, _ = build_functions(manipulator_spec())
    assert funs["out"].size1_out(1) == 0  # the plant's outputs are its states: no y_out, no k1
    funs, full, given, first = _generated_step(arnn_servo_spec(), rng)
    assert funs["out"].name_out(1) == "k1" and first.numel() == funs["f"].size1_out(0)
    assert np.array_equal(full, given)


def test_the_build_cache_hash_covers_every_generator_module():
    """A change of a module that shapes the generated code (as fmu_src.rk4 does) must rebuild the
    cached FMUs: every fmu_src module a generator module imports is hashed, except the data
    definitions a spec is made of (their content is hashed through the spec)."""
    import ast
    from pathlib import Path

    from fmu_src.package import GENERATOR_FILES

    root = Path(__file__).resolve().parents[2] / "fmu_src"
    data_only = {"spec.py", "errors.py"}
    for name in GENERATOR_FILES:
        tree = ast.parse((root / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("fmu_src"):
                modules = ([f"{a.name}.py" for a in node.names] if node.module == "fmu_src"
                           else [node.module.split(".", 1)[1] + ".py"])
                for module in modules:
                    assert module in GENERATOR_FILES or module in data_only, (name, module)
