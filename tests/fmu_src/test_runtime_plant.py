"""The plant FMU ``ManipulatorPlant`` (paper arm) and other arms built by the same generator.

Reference: ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) of the same symbolic ODE
(``spec.ode`` evaluated by CasADi, not the generated C), restarted at every communication point
with the torque held, exactly the held-input semantics of doStep.  Coulomb friction is switched
off (``F_c = 0``) in the accuracy tests: sign(qd) makes the solution non-smooth at qd = 0, which
would cap the observed order of any fixed-step method below 4.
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


def prescribed_torque(t: float, tau_g: np.ndarray) -> np.ndarray:
    """Gravity compensation at the initial pose plus a sinusoid, per joint phase-shifted."""
    n = len(tau_g)
    return tau_g + A_TAU * np.sin(OMEGA_TAU * t + np.arange(n))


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


def fmu_run(plant_dir, spec, overrides, h, n_steps, tau_g, max_step=None) -> np.ndarray:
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
    for k in range(n_steps):
        s.set_names(taus, prescribed_torque(k * h, tau_g))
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
    h, n_steps = 0.04, 10
    p = parameter_vector(plant_spec, no_friction)
    ref = reference_run(plant_spec, p, h, n_steps, tau_g)
    errors = [np.max(np.abs(fmu_run(plant_dir, plant_spec, no_friction, h, n_steps, tau_g,
                                    max_step=h / m) - ref))
              for m in (4, 8, 16, 32)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] > 1e-11  # still above the reference's own error
    assert np.all(np.abs(orders - 4.0) < 0.25), (errors, orders)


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
