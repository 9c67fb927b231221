"""The plant FMU ``ManipulatorPlant`` (paper arm) and other arms built by the same generator.

Reference: ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) of the same symbolic ODE
(``spec.ode`` evaluated by CasADi, not the generated C), restarted at every communication point
with the torque held, exactly the held-input semantics of doStep.

Coulomb friction ``F_c sign(qd)`` makes the solution non-smooth where a ``qd_i`` crosses zero.  The
smooth accuracy and order tests switch it off (``F_c = 0``).  The friction-on test integrates
piecewise: between crossings the sign pattern ``s`` is fixed and the ODE smooth; ``solve_ivp``
stops at each event ``qd_i = 0``, the sign ``s_i`` flips and the integration restarts there.  The
torque is large enough that every crossing is transversal (the joint keeps accelerating through
zero in both modes, so it never sticks), which the test checks at each crossing.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

import plant
from runtime_harness import Slave

A_TAU = 1.0      # N.m, amplitude of the sinusoid on top of gravity compensation
OMEGA_TAU = 3.0  # rad/s


#: Friction-on case: a sinusoid large against F_c = 2 N.m (the paper arm's), so every qd_i = 0
#: crossing is transversal, fast enough for three crossings per joint in T_FRICTION; qd0 != 0 so
#: the initial sign pattern is defined.
A_TAU_FRICTION = 20.0       # N.m
OMEGA_TAU_FRICTION = 30.0   # rad/s
QD0_FRICTION = {"qd0[1]": 0.3, "qd0[2]": -0.4, "qd0[3]": 0.5}
T_FRICTION = 0.3            # s
#: Guards so the piecewise reference can never hang: ODE evaluations and crossings.
MAX_ODE_CALLS = 200_000
MAX_CROSSINGS = 100


def prescribed_torque(t: float, tau_g: np.ndarray, amplitude: float = A_TAU,
                      omega: float = OMEGA_TAU) -> np.ndarray:
    """Gravity compensation at the initial pose plus a sinusoid, per joint phase-shifted."""
    n = len(tau_g)
    return tau_g + amplitude * np.sin(omega * t + np.arange(n))


def parameter_vector(spec, overrides: dict[str, float]) -> np.ndarray:
    return np.array([overrides.get(v.name, v.start) for v in spec.parameters])


def reference_run(spec, p: np.ndarray, h: float, n_steps: int, tau_g: np.ndarray) -> np.ndarray:
    x = np.array(spec.initial_state(p)).ravel()
    for k in range(n_steps):
        tau = prescribed_torque(k * h, tau_g)
        sol = solve_ivp(lambda t, x: np.array(spec.ode(t, x, tau, p)).ravel(),
                        (k * h, (k + 1) * h), x, method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
    return x


def friction_free(spec, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(F_c, p with F_c = 0)``: the Coulomb amplitudes and the parameters without them."""
    names = [v.name for v in spec.parameters]
    idx = [names.index(f"F_c[{i}]") for i in range(1, len(spec.inputs) + 1)]
    p0 = p.copy()
    p0[idx] = 0.0
    return p[idx], p0


def mode_ode(spec, f_c, p0):
    """The ODE with the sign pattern s fixed: ``f(t, x, tau, p) = f(t, x, tau - F_c s, p|F_c=0)``
    where ``s = sign(qd)`` (the friction enters the dynamics as ``F_c sign(qd)`` next to tau;
    test_friction_enters_next_to_the_torque checks the identity)."""
    def f(t, x, tau, s):
        return np.array(spec.ode(t, x, tau - f_c * s, p0)).ravel()
    return f


def reference_run_with_friction(spec, p, h, n_steps, torque):
    """Held-input piecewise-smooth reference: returns ``x(n_steps h)`` and the crossings
    ``(t, joint index, qdd_i before the flip, qdd_i after the flip)``."""
    n = len(spec.inputs)
    f_c, p0 = friction_free(spec, p)
    smooth = mode_ode(spec, f_c, p0)
    calls = [0]

    def f(t, x, tau, s):
        calls[0] += 1
        if calls[0] > MAX_ODE_CALLS:
            pytest.fail(f"the piecewise reference took more than {MAX_ODE_CALLS} ODE evaluations")
        return smooth(t, x, tau, s)

    def crossing(i, direction):
        def g(t, x, tau, s):
            return x[n + i]
        g.terminal, g.direction = True, direction
        return g

    x = np.array(spec.initial_state(p)).ravel()
    s = np.sign(x[n:])
    assert np.all(s != 0), "the friction reference needs qd0 != 0 (sign(0) is no mode)"
    crossings = []
    for k in range(n_steps):
        tau, t, t_end = torque(k * h), k * h, (k + 1) * h
        while True:
            # qd_i moving with sign s_i can next cross zero only in the direction -s_i
            events = [crossing(i, -s[i]) for i in range(n)]
            sol = solve_ivp(f, (t, t_end), x, method="DOP853", rtol=1e-12, atol=1e-12,
                            events=events, args=(tau, s.copy()))
            assert sol.status >= 0, sol.message
            if sol.status == 0:
                x = sol.y[:, -1]
                break
            i = next(j for j in range(n) if len(sol.t_events[j]))
            t, x = sol.t_events[i][0], sol.y_events[i][0].copy()
            x[n + i] = 0.0
            before = smooth(t, x, tau, s)[n + i]
            s[i] = -s[i]
            crossings.append((t, i, before, smooth(t, x, tau, s)[n + i]))
            if len(crossings) > MAX_CROSSINGS:
                pytest.fail(f"more than {MAX_CROSSINGS} crossings of qd = 0: the joint sticks "
                            "or chatters; raise the torque amplitude")
    return x, crossings


def fmu_run(plant_dir, spec, overrides, h, n_steps, tau_g, max_step=None, torque=None) -> np.ndarray:
    s = Slave(plant_dir)
    n = len(spec.inputs)
    s.fmu.setupExperiment(startTime=0.0)
    values = dict(overrides)
    if max_step is not None:
        values["max_internal_step"] = max_step
    s.set_names(list(values), list(values.values()))
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    taus = [f"tau[{i}]" for i in range(1, n + 1)]
    torque = torque or (lambda t: prescribed_torque(t, tau_g))
    for k in range(n_steps):
        s.set_names(taus, torque(k * h))
        s.fmu.doStep(k * h, h)
    out = s.get(*[f"q[{i}]" for i in range(1, n + 1)], *[f"qd[{i}]" for i in range(1, n + 1)])
    s.free()
    return out


@pytest.fixture(scope="module")
def no_friction(plant_spec):
    return {v.name: 0.0 for v in plant_spec.parameters if v.name.startswith("F_c[")}


@pytest.fixture(scope="module")
def tau_g(plant_spec):
    arm = plant.paper_arm()
    p = parameter_vector(plant_spec, {})
    q0 = np.array(plant_spec.initial_state(p)).ravel()[: arm.n]
    return np.array(arm.G(q0)).ravel()


def test_plant_fmu_validates(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_plant_fmu_variables(plant_fmu, plant_spec):
    md = read_model_description(str(plant_fmu))
    assert md.coSimulation.modelIdentifier == "ManipulatorPlant"
    by_name = {v.name: v for v in md.modelVariables}
    for i in (1, 2, 3):
        assert by_name[f"tau[{i}]"].causality == "input" and by_name[f"tau[{i}]"].unit == "N.m"
        assert by_name[f"q[{i}]"].causality == "output" and by_name[f"q[{i}]"].unit == "rad"
        assert by_name[f"qd[{i}]"].causality == "output"
        assert by_name[f"qdd[{i}]"].causality == "local"
    assert by_name["energy"].causality == "local"
    assert by_name["max_internal_step"].start == "0.0001" or \
        float(by_name["max_internal_step"].start) == 1e-4
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    assert all(v.description for v in params)
    # q[i] depends on the state x[i] only, qd[i] on x[n + i] only (no feedthrough of tau)
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    for i in (1, 2, 3):
        assert deps[f"q[{i}]"] == {f"x[{i}]"} and deps[f"qd[{i}]"] == {f"x[{3 + i}]"}


def test_fmpy_simulate_runs_the_plant(plant_fmu):
    result = simulate_fmu(str(plant_fmu), stop_time=1.0, output_interval=1e-3,
                          output=["q[1]", "q[2]", "q[3]", "energy"])
    assert len(result) == 1001
    assert np.all(np.isfinite(result["q[1]"])) and np.ptp(result["q[1]"]) > 1e-3


def test_energy_conserved_without_friction_disturbance_torque(plant_fmu, plant_spec):
    start = {v.name: 0.0 for v in plant_spec.parameters if v.name.startswith(("F_c[", "d_amp["))}
    start.update({"q0[1]": 0.8, "q0[2]": -0.5, "q0[3]": 0.3})
    result = simulate_fmu(str(plant_fmu), stop_time=1.0, output_interval=1e-3,
                          start_values=start, output=["energy", "q[1]"])
    e = result["energy"]
    assert np.ptp(result["q[1]"]) > 0.1                # it swings
    assert np.max(np.abs(e - e[0])) < 1e-9 * max(1.0, abs(e[0]))


def test_prescribed_torque_matches_solve_ivp(plant_dir, plant_spec, no_friction, tau_g):
    h, n_steps = 1e-2, 100
    p = parameter_vector(plant_spec, no_friction)
    ref = reference_run(plant_spec, p, h, n_steps, tau_g)
    out = fmu_run(plant_dir, plant_spec, no_friction, h, n_steps, tau_g)
    # stated tolerance: 1e-8 rad and rad/s after 1 s at the default max_internal_step 1e-4 s
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-8)
    assert np.max(np.abs(ref[:3] - np.array(plant_spec.initial_state(p)).ravel()[:3])) > 1e-2


def test_prescribed_torque_rk4_order(plant_dir, plant_spec, no_friction, tau_g):
    # Friction off: with F_c sign(qd) the right-hand side jumps at qd = 0, RK4 integrates the jump
    # with an error of order dt (first order), which would hide the fourth order of smooth steps.
    h, n_steps = 0.04, 10
    p = parameter_vector(plant_spec, no_friction)
    ref = reference_run(plant_spec, p, h, n_steps, tau_g)
    errors = [np.max(np.abs(fmu_run(plant_dir, plant_spec, no_friction, h, n_steps, tau_g,
                                    max_step=h / m) - ref))
              for m in (4, 8, 16, 32)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] > 1e-11  # still above the reference's own error
    assert np.all(np.abs(orders - 4.0) < 0.25), (errors, orders)


def test_friction_enters_next_to_the_torque(plant_spec, rng):
    """The identity behind the piecewise reference: with F_c on,
    f(t, x, tau, p) = f(t, x, tau - F_c sign(qd), p with F_c = 0), away from qd = 0."""
    p = parameter_vector(plant_spec, {})
    f_c, p0 = friction_free(plant_spec, p)
    assert np.all(f_c > 0)
    f = mode_ode(plant_spec, f_c, p0)
    for _ in range(5):
        t, x, tau = rng.uniform(0, 1), rng.normal(size=6), rng.normal(scale=5.0, size=3)
        direct = np.array(plant_spec.ode(t, x, tau, p)).ravel()
        np.testing.assert_allclose(f(t, x, tau, np.sign(x[3:])), direct, rtol=1e-12, atol=1e-12)
        # and the friction is really there: without it the acceleration differs
        assert np.max(np.abs(f(t, x, tau, 0.0 * x[3:]) - direct)) > 1e-3


def test_prescribed_torque_with_coulomb_friction_matches_piecewise_solve_ivp(
        plant_dir, plant_spec, tau_g):
    """Friction on: the FMU against the event-restarted reference, to a tolerance from the RK4 step.

    Tolerance: a crossing inside an internal step of size dt makes qdd_i jump by da; RK4 samples
    the right-hand side at t, t + dt/2 and t + dt with weights summing to 1, so its increment of
    qd over that step is off by at most dt |da| (q by dt^2 |da|).  The tolerance is the sum of
    dt |da| over all crossings, i.e. the first-order error with no growth over T_FRICTION = 0.3 s;
    the observed errors are 10-100 times smaller (8e-4 and 7e-5 here for dt = 1e-4 and 2.5e-5).
    """
    h = 1e-2
    n_steps = round(T_FRICTION / h)
    p = parameter_vector(plant_spec, QD0_FRICTION)

    def torque(t):
        return prescribed_torque(t, tau_g, A_TAU_FRICTION, OMEGA_TAU_FRICTION)

    ref, crossings = reference_run_with_friction(plant_spec, p, h, n_steps, torque)
    joints = [c[1] for c in crossings]
    assert all(joints.count(i) >= 2 for i in range(3)), f"too few qd = 0 crossings: {crossings}"
    for t, i, before, after in crossings:   # transversal: qd_i goes through zero in both modes
        assert before * after > 0 and min(abs(before), abs(after)) > 1.0, (t, i, before, after)
    jumps = sum(abs(after - before) for _, _, before, after in crossings)
    errors = []
    for dt in (1e-4, 2.5e-5):
        out = fmu_run(plant_dir, plant_spec, QD0_FRICTION, h, n_steps, tau_g, max_step=dt,
                      torque=torque)
        errors.append(np.max(np.abs(out - ref)))
        assert errors[-1] <= dt * jumps, (dt, errors[-1], dt * jumps)
    assert errors[1] < errors[0]            # and it converges with the internal step


@pytest.fixture(scope="module", params=[2, 6])
def other_arm(request, fmu_dir):
    from fmu_src import build_fmu
    from plant.fmu_spec import manipulator_spec

    n = request.param
    spec = manipulator_spec(plant.example_arm(n), model_identifier=f"ManipulatorPlant{n}")
    return n, spec, build_fmu(spec, fmu_dir)


def test_other_arms_build_validate_simulate(other_arm):
    n, spec, fmu = other_arm
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert sum(v.causality == "input" for v in md.modelVariables) == n
    start = {v.name: 0.0 for v in spec.parameters if v.name.startswith(("F_c[", "d_amp["))}
    start["q0[1]"] = 0.5
    result = simulate_fmu(str(fmu), stop_time=0.5, output_interval=1e-3, start_values=start,
                          output=["energy", f"q[{n}]"])
    e = result["energy"]
    assert np.ptp(result[f"q[{n}]"]) > 1e-3
    assert np.max(np.abs(e - e[0])) < 1e-8 * max(1.0, abs(e[0]))
