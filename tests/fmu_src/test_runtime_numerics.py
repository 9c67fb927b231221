"""doStep numerics on the toy model: RK4 against solve_ivp, the observed order, time keeping,
direct feedthrough, tunable parameters, independent instances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from runtime_harness import Slave
from runtime_toy import PARAMS, toy_spec

P0 = {v.name: v.start for v in PARAMS}


def reference(t_end: float, u: float, params: dict[str, float], x0=None, t0: float = 0.0):
    """x(t_end) by DOP853 at rtol = atol = 1e-12 on the spec's own CasADi function (evaluated
    by CasADi's virtual machine, not by the generated C)."""
    spec = toy_spec()
    p = np.array([params[v.name] for v in PARAMS])
    x0 = np.array([params["x1_0"], params["x2_0"]]) if x0 is None else np.asarray(x0)
    sol = solve_ivp(lambda t, x: np.array(spec.ode(t, x, u, p)).ravel(), (t0, t_end), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


@pytest.fixture
def slave(toy_dir):
    s = Slave(toy_dir)
    yield s
    s.free()


def run(slave, h: float, n: int, u: float = 0.7, max_step: float | None = None, **params):
    if max_step is not None:
        params["max_internal_step"] = max_step
    slave.initialize(**params)
    slave.set(u=u)
    for k in range(n):
        slave.fmu.doStep(k * h, h)
    return slave.get("x[1]", "x[2]")


def test_trajectory_matches_solve_ivp(slave):
    x = run(slave, 1e-2, 200, u=0.7)
    np.testing.assert_allclose(x, reference(2.0, 0.7, P0), rtol=0, atol=1e-9)


def test_rk4_order_when_internal_step_halves(toy_dir):
    ref = reference(2.0, 0.7, P0)
    errors = []
    for m in (4, 8, 16):
        s = Slave(toy_dir)
        x = run(s, 0.1, 20, u=0.7, max_step=0.1 / m)
        s.free()
        errors.append(np.max(np.abs(x - ref)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 4.0) < 0.3), (errors, orders)


@pytest.mark.parametrize("h, max_step, n_internal", [(1e-3, 1e-4, 10), (1e-3, 3e-4, 4),
                                                      (0.3, 0.1, 3), (1e-3, 1e-2, 1)])
def test_internal_step_count(toy_dir, h, max_step, n_internal):
    s = Slave(toy_dir)
    s.fmu.setDebugLogging(True, ["logStep"])
    s.initialize(max_internal_step=max_step)
    s.fmu.doStep(0.0, h)
    steps = [m[3] for m in s.messages if m[2] == "logStep"]
    s.free()
    assert len(steps) == 1 and f": {n_internal} RK4 steps of" in steps[0]


def test_time_from_integer_step_count(slave):
    slave.initialize(start_time=0.1)
    h = 1e-3
    for k in range(1000):
        slave.fmu.doStep(0.1 + k * h, h)
    assert slave.time() == 0.1 + 1000 * h
    naive = 0.1
    for _ in range(1000):
        naive += h
    assert naive != 0.1 + 1000 * h  # what t += h would have reported


def test_variable_communication_step_size(slave):
    slave.initialize()
    t = 0.0
    for h in (0.1, 0.05, 0.2, 0.013, 0.137):
        slave.fmu.doStep(t, h)
        t += h
    assert math.isclose(slave.time(), 0.5, rel_tol=0, abs_tol=1e-15)
    np.testing.assert_allclose(slave.get("x[1]", "x[2]"), reference(0.5, 0.0, P0), atol=1e-9)


def test_direct_feedthrough_at_the_communication_point(slave):
    slave.initialize()
    slave.fmu.doStep(0.0, 0.1)
    x2 = slave.get("x[2]")[0]
    slave.set(u=3.0)  # no step in between: the output sees the input just set
    assert slave.get("force")[0] == pytest.approx(P0["c"] * x2 + P0["d"] * 3.0, rel=1e-15)


def test_outputs_and_derivatives_match_the_functions(slave, rng):
    spec = toy_spec()
    slave.initialize()
    slave.fmu.doStep(0.0, 0.3)
    slave.set(u=float(rng.normal()))
    x = slave.get("x[1]", "x[2]")
    u = slave.get("u")[0]
    p = np.array([P0[v.name] for v in PARAMS])
    y = np.array(spec.output(0.3, x, u, p)).ravel()
    xdot = np.array(spec.ode(0.3, x, u, p)).ravel()
    np.testing.assert_allclose(slave.get("pos", "force", "energy"), y, rtol=1e-14)
    np.testing.assert_allclose(slave.get("der(x[1])", "der(x[2])"), xdot, rtol=1e-14)


def test_tunable_parameter_change_affects_next_steps(toy_dir):
    a, b = Slave(toy_dir), Slave(toy_dir)
    for s in (a, b):
        s.initialize()
        for k in range(50):
            s.fmu.doStep(k * 1e-2, 1e-2)
    np.testing.assert_array_equal(a.get("x[1]", "x[2]"), b.get("x[1]", "x[2]"))
    x_half = a.get("x[1]", "x[2]")
    a.set(c=2.0)
    for s in (a, b):
        for k in range(50, 100):
            s.fmu.doStep(k * 1e-2, 1e-2)
    xa, xb = a.get("x[1]", "x[2]"), b.get("x[1]", "x[2]")
    a.free()
    b.free()
    expected = reference(1.0, 0.0, {**P0, "c": 2.0}, x0=x_half, t0=0.5)
    np.testing.assert_allclose(xa, expected, atol=1e-9)
    assert np.max(np.abs(xa - xb)) > 1e-2


def test_many_instances_stay_independent(toy_dir):
    inputs = (0.0, 1.0, -2.0, 0.5)
    solo = []
    for u in inputs:
        s = Slave(toy_dir)
        solo.append(run(s, 1e-2, 30, u=u))
        s.free()
    together = [Slave(toy_dir, name=f"i{j}") for j in range(len(inputs))]
    for s, u in zip(together, inputs):
        s.initialize()
        s.set(u=u)
    for k in range(30):
        for s in together:
            s.fmu.doStep(k * 1e-2, 1e-2)
    for s, x in zip(together, solo):
        np.testing.assert_array_equal(s.get("x[1]", "x[2]"), x)
        s.free()


def test_reset_reproduces_the_run(slave):
    first = run(slave, 1e-2, 20, u=0.3, c=1.5)
    slave.fmu.reset()
    second = run(slave, 1e-2, 20, u=0.3, c=1.5)
    np.testing.assert_array_equal(first, second)
    slave.fmu.reset()
    slave.initialize()
    assert slave.get("c", "u").tolist() == [P0["c"], 0.0]  # start values are back
