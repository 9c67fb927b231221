"""The runtime parameter ``integrator`` (an Enumeration: rk4 = 0, the default; euler = 1) and the
lazy evaluation of the communication step: independent references, orders, refusals, FMU state;
every test for FMI 2.0 and 3.0 Co-Simulation (one harness, ``harness.py``)."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from harness import CallFailed, uints
from runtime_toy import PARAMS, toy_spec

P0 = {v.name: v.start for v in PARAMS}


def _f(x: np.ndarray, u: float, p: dict[str, float]) -> np.ndarray:
    """The toy's right-hand side written out in numpy (module docstring of runtime_toy)."""
    return np.array([x[1], -p["k"] * x[0] - p["c"] * x[1] - p["epsilon"] * x[0] ** 3 + p["b"] * u])


def _euler(x0, u: float, h: float, n_steps: int, n_internal: int) -> np.ndarray:
    """Explicit Euler in plain Python floats: x + dt f(x), dt = h / n_internal."""
    x = np.array(x0, dtype=float)
    dt = h / n_internal
    for _ in range(n_steps * n_internal):
        x = x + dt * _f(x, u, P0)
    return x


@pytest.fixture
def slave(make_cs):
    return make_cs()


def _run(slave, h: float, n: int, u: float = 0.7, read_outputs: bool = False, **params):
    slave.initialize(**params)
    slave.set(u=u)
    for k in range(n):
        if read_outputs:
            slave.get("force")  # a read of y_out before the step: k1 is taken from it
        assert slave.step(k * h, h) == 0
    return slave.get("x[1]", "x[2]")


def test_integrator_is_a_tunable_enumeration_defaulting_to_rk4(slave):
    var = next(v for v in slave.md.modelVariables if v.name == "integrator")
    assert (var.type, var.causality, var.variability, int(var.start)) == \
        ("Enumeration", "parameter", "tunable", 0)
    items = {i.name: int(i.value) for i in var.declaredType.items}
    assert items == {"rk4": 0, "euler": 1}
    assert "explicit Euler" in var.description
    slave.initialize()
    assert slave.get("integrator").tolist() == [0.0]


@pytest.mark.parametrize("n_internal", [1, 3])
def test_euler_matches_plain_python_euler(make_cs, n_internal):
    s = make_cs()
    x = _run(s, 0.01, 50, integrator=1, max_internal_step=0.01 / n_internal)
    np.testing.assert_allclose(x, _euler([P0["x1_0"], P0["x2_0"]], 0.7, 0.01, 50, n_internal),
                               rtol=1e-13, atol=1e-15)


def test_euler_is_first_order(make_cs):
    p = np.array([P0[v.name] for v in PARAMS])
    spec = toy_spec()
    ref = solve_ivp(lambda t, x: np.array(spec.ode(t, x, 0.7, p)).ravel(), (0.0, 1.0),
                    [P0["x1_0"], P0["x2_0"]], method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    errors = []
    for m in (8, 16, 32):
        s = make_cs()
        errors.append(np.max(np.abs(_run(s, 0.1, 10, integrator=1, max_internal_step=0.1 / m)
                                    - ref)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 1.0) < 0.15), (errors, orders)


@pytest.mark.parametrize("integrator", [0, 1])
def test_reading_the_outputs_before_a_step_changes_nothing(make_cs, integrator):
    """k1 from the output evaluation (a read of y_out) is the k1 the step would compute."""
    a, b = make_cs(), make_cs()
    xa = _run(a, 0.01, 30, integrator=integrator, read_outputs=False)
    xb = _run(b, 0.01, 30, integrator=integrator, read_outputs=True)
    assert np.array_equal(xa, xb)


def test_switching_the_integrator_between_steps(slave):
    slave.initialize()
    slave.set(u=0.7)
    assert slave.step(0.0, 0.01) == 0
    x1 = slave.get("x[1]", "x[2]")
    slave.set(integrator=1)
    assert slave.step(0.01, 0.01) == 0
    expected = _euler(x1, 0.7, 0.01, 1, 10)
    np.testing.assert_allclose(slave.get("x[1]", "x[2]"), expected, rtol=1e-13)


@pytest.mark.parametrize("value", [2, -1, 7])
def test_other_values_are_refused(slave, value):
    slave.initialize()
    with pytest.raises(CallFailed):
        slave.set(integrator=value)
    msg = slave.last_error()
    assert "integrator" in msg and f"= {value} refused" in msg and "rk4 (0) or euler (1)" in msg, msg
    assert slave.get("integrator").tolist() == [0.0]


def test_the_integrator_is_not_a_real(slave):
    """Written through the Real setter, the Enumeration is refused with the setter's name."""
    slave.initialize()
    vr = uints([slave.element("integrator").vr])
    one = (ctypes.c_double * 1)(1.0)
    args = (vr, ctypes.c_size_t(1), one) + ((ctypes.c_size_t(1),) if slave.version == 3 else ())
    assert slave("SetReal", *args) == 3
    msg = slave.last_error()
    assert slave.f("SetReal") in msg and "integrator" in msg, msg
    assert slave.get("integrator").tolist() == [0.0]


def test_fmu_state_keeps_the_integrator(slave):
    slave.initialize(integrator=1)
    state = slave.get_state()
    blob = slave.serialize(state)
    slave.free_state(state)
    slave.set(integrator=0)
    restored = slave.deserialize(blob)
    slave.set_state(restored)
    slave.free_state(restored)
    assert slave.get("integrator").tolist() == [1.0]


@pytest.mark.slow
def test_euler_cosimulation_equals_the_monolithic_reference_with_euler():
    """integrator = 1 in both FMUs of the ARNN loop against cosim.master.reference with the same rule."""
    from pathlib import Path

    from cosim.experiments.experiment import build_fmus, cosimulation_for, record_for, reference_for
    from cosim.master.cosimulation import CoSimulation
    from cosim.experiments.scenarios import ARNN_DIST, loop_connections

    fmus = build_fmus(["ManipulatorPlant", "ARNNController"],
                      Path(__file__).resolve().parents[2] / "build" / "test-fmus")
    euler = {"plant": {"integrator": 1.0}, "controller": {"integrator": 1.0}}
    params = ARNN_DIST.parameters()
    for inst, values in euler.items():
        params[inst].update(values)
    h, t_stop = 1e-5, 0.005
    with CoSimulation({"plant": fmus["ManipulatorPlant"], "controller": fmus["ARNNController"]},
                      loop_connections(), params, stepper="fast") as sim:
        record = record_for(sim)
        res = sim.run(h=h, t_stop=t_stop, record=record)
    ref = reference_for(ARNN_DIST, jit=False, extra_parameters=euler).run(h=h, t_stop=t_stop, record=record)
    with cosimulation_for(ARNN_DIST, fmus, stepper="fast") as sim:
        rk4 = sim.run(h=h, t_stop=t_stop, record=record)
    assert res.complete and len(res) == len(ref) == round(t_stop / h) + 1
    differs = False
    for name in record:
        scale = max(np.max(np.abs(ref[name])), 1e-300)
        assert np.max(np.abs(res[name] - ref[name])) <= 1e-12 * scale, name
        differs |= not np.array_equal(res[name], rk4[name])
    assert differs  # the rule is applied: Euler is not RK4
