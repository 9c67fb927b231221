"""Model Exchange, FMI 2.0 and 3.0: in the same .fmu as Co-Simulation for every model with states.

* The right-hand side is the model's own: with every switching point's mode equal to the sign of
  its argument, der(x) of a Model Exchange instance is bit for bit der(x) of a Co-Simulation one.
* The plant's Coulomb friction is held between events: its event indicators are the joint
  velocities; a joint at rest whose other torques stay below F_c sticks (mode 0, its velocity
  held at 0, the indicator 1 - |s| > 0) where Co-Simulation's RK4, which evaluates sign(qd)
  inside its stages, chatters around 0 with an amplitude of the order of dt F_c / M.
* FMPy integrates every such FMU with CVODE (its own Model Exchange loop: initialisation, event
  iteration, root finding on the indicators).  Against Co-Simulation: the controllers' weight
  ODE (inputs held) agrees to the RK4 error; the plant at rest converges to the Model Exchange
  solution linearly in the internal step, the order of a sign evaluated inside the stages.
* A model without states is a Co-Simulation FMU only and says so at instantiation.
"""

from __future__ import annotations

import numpy as np
import pytest

import fmpy
from fmi3_harness import built, unzipped
from harness import ERROR, OK, Instance

#: The models with states (Model Exchange offered) and without (Co-Simulation only).
WITH_STATES = ("ManipulatorPlant", "ARNNController", "RBFNNController")
STATELESS = ("BacksteppingController", "PDController")


def _dir(tmp_path_factory, identifier: str, version: int):
    return unzipped(tmp_path_factory, built(tmp_path_factory, identifier, version))


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", WITH_STATES)
def test_both_interfaces_declared_and_valid(tmp_path_factory, identifier, version):
    from fmpy.validation import validate_fmu

    fmu = built(tmp_path_factory, identifier, version)
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
    if identifier == "ManipulatorPlant":  # one event indicator per joint: its friction's qd
        n = md.numberOfEventIndicators if version == 2 else len(md.eventIndicators)
        assert n == (3 if version == 2 else 1)  # FMI 3.0: one array variable of 3 elements


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", STATELESS)
def test_a_model_without_states_is_co_simulation_only(tmp_path_factory, identifier, version):
    md = fmpy.read_model_description(str(built(tmp_path_factory, identifier, version)))
    assert md.modelExchange is None
    s = Instance(_dir(tmp_path_factory, identifier, version), version, "me", instantiate=False)
    assert not s.instantiate()
    assert "has no continuous states" in s.last_error() and "Co-Simulation FMU only" in s.last_error()


@pytest.mark.parametrize("version", [2, 3])
def test_derivatives_are_the_models_when_every_mode_is_the_sign(tmp_path_factory, version):
    """Plant in motion (every qd away from 0): der(x) of ME equals der(x) of CS bit for bit, at
    several states, and the event indicators are the joint velocities moved by the hysteresis,
    ``qd + sign(qd) 0.5e-8 nominal(qd)`` (the crossing lies just past zero, inside the band where
    the mode is decided by the acceleration: ``fmu_runtime.c``)."""
    where = _dir(tmp_path_factory, "ManipulatorPlant", version)
    me, cs = Instance(where, version, "me"), Instance(where, version, "cs")
    rng = np.random.default_rng(3)
    x_names = [f"x[{i}]" for i in range(1, 7)]
    d_names = [f"der(x[{i}])" for i in range(1, 7)]
    md = fmpy.read_model_description(str(where))
    by_name = {v.name: v for v in md.modelVariables}  # FMI 3.0: one array variable x
    nominal = np.array([float((by_name.get(n) or by_name["x"]).nominal or 1.0) for n in x_names[3:]])
    for trial in range(5):
        q0, qd0 = rng.uniform(-1, 1, 3), rng.choice([-1, 1], 3) * rng.uniform(0.2, 2, 3)
        tau = rng.normal(0, 20, 3)
        start = {**{f"q0[{i + 1}]": q0[i] for i in range(3)}, **{f"qd0[{i + 1}]": qd0[i] for i in range(3)},
                 **{f"tau[{i + 1}]": tau[i] for i in range(3)}}
        for s in (me, cs):
            s.reset()
            s.initialize(**start)
        assert np.array_equal(me.get(*x_names), cs.get(*x_names))
        st, dx = me.derivatives()
        assert st == OK
        assert np.array_equal(dx, cs.get(*d_names)), trial
        st, z = me.event_indicators(3)
        assert st == OK and np.array_equal(z, qd0 + np.sign(qd0) * 0.5e-8 * nominal)
    me.free()
    cs.free()


@pytest.mark.parametrize("version", [2, 3])
def test_a_joint_held_by_friction_sticks(tmp_path_factory, version):
    """The paper arm at q0 = 0 without torque: gravity does not overcome F_c = 2 N.m on joints 2
    and 3 at rest, so their modes are 0 (sticking): qdd = 0 there, indicator 1 - |s| > 0 with
    |s| < 1 the friction that balances; joint 1 (no gravity torque) too."""
    s = Instance(_dir(tmp_path_factory, "ManipulatorPlant", version), version, "me")
    s.initialize()
    st, dx = s.derivatives()
    assert st == OK
    st, e = s.event_indicators(3)
    assert st == OK
    stuck = e > 0
    assert stuck.any()
    for j in np.flatnonzero(stuck):
        assert abs(dx[3 + j]) < 1e-12, (j, dx)  # held at rest: the sticking value balances
        assert 0 < e[j] <= 1
    s.free()


@pytest.mark.parametrize("version", [2, 3])
def test_modes_are_part_of_the_fmu_state(tmp_path_factory, version):
    """A state taken with the modes chosen, restored into an instance whose modes differ: the
    derivatives of the restored state are those of the saved one, bit for bit."""
    where = _dir(tmp_path_factory, "ManipulatorPlant", version)
    a = Instance(where, version, "me")
    a.initialize()
    state = a.get_state()
    blob = a.serialize(state)
    _, dx_saved = a.derivatives()
    b = Instance(where, version, "me")
    b.initialize(**{"qd0[1]": 1.0, "qd0[2]": -1.0, "qd0[3]": 1.0})  # other modes: slipping
    restored = b.deserialize(blob)
    b.set_state(restored)  # the saved machine state too: Continuous-Time Mode
    _, dx = b.derivatives()
    assert np.array_equal(dx, dx_saved)
    a.free()
    b.free()


def _fmpy(fmu, fmi_type: str, **kwargs):
    return fmpy.simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=kwargs.pop("stop_time", 1.0),
                             output_interval=1e-3, **kwargs)


def _outputs(version: int, names: tuple[str, ...], n: int = 3) -> list[str]:
    return [f"{b}[{i}]" for b in names for i in range(1, n + 1)] if version == 2 else list(names)


def _column(result, name: str, version: int) -> np.ndarray:
    return np.asarray(result[name]).reshape(len(result), -1)


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_cvode_plant_at_rest_converges_linearly(tmp_path_factory, version):
    """The plant released at rest (q0[1] = 0.1, no torque): FMPy's CVODE (rtol 1e-10) on the
    Model Exchange interface against FMPy's Co-Simulation at two internal steps.  Co-Simulation's
    sign(qd) inside the RK4 stages chatters around qd = 0 with an amplitude of order dt F_c / M
    (F_c = 2 N.m, M of order 0.1-1 kg.m2), so its difference from the sticking solution of Model
    Exchange shrinks linearly with dt: by at least 5 from dt = 1e-4 to 1e-5 s (10 for exactly
    first order), and is below 1e-3 (rad, rad/s) at 1e-5 s over 1 s."""
    fmu = built(tmp_path_factory, "ManipulatorPlant", version)
    out = _outputs(version, ("q", "qd"))
    if version == 2:
        start = {"q0[1]": 0.1}
    else:  # an FMI 3.0 array is set whole: the other elements keep their start values
        q0 = next(v for v in fmpy.read_model_description(str(fmu)).modelVariables if v.name == "q0")
        start = {"q0": [0.1, *map(float, str(q0.start).split()[1:])]}
    me = _fmpy(fmu, "ModelExchange", solver="CVode", relative_tolerance=1e-10, output=out, record_events=False,
               start_values=start)
    errors = []
    for dt in (1e-4, 1e-5):
        cs = _fmpy(fmu, "CoSimulation", output=out, start_values={**start, "max_internal_step": dt})
        errors.append(max(np.max(np.abs(_column(me, n, version) - _column(cs, n, version))) for n in out))
    assert np.all(np.isfinite(errors))
    assert errors[1] < errors[0] / 5 and errors[1] < 1e-3, errors


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", ["ARNNController", "RBFNNController"])
def test_fmpy_cvode_controller_equals_co_simulation(tmp_path_factory, identifier, version):
    """A controller with its inputs held at a pose off its trajectory: the weight ODE is smooth in
    the weights, so CVODE (rtol 1e-10) and RK4 at dt = 1e-4 s (local error ~ (k dt)^5 with the
    leakage rate k ||z2|| < 1e3 1/s) agree to 1e-7 of the weights' scale over 0.5 s."""
    fmu = built(tmp_path_factory, identifier, version)
    md = fmpy.read_model_description(str(fmu))
    out = [v.name for v in md.modelVariables if v.causality == "output"]
    if version == 2:
        start = {f"q[{i}]": 0.2 * i for i in (1, 2, 3)} | {f"qd[{i}]": -0.5 for i in (1, 2, 3)}
    else:
        start = {"q": [0.2, 0.4, 0.6], "qd": [-0.5, -0.5, -0.5]}
    me = _fmpy(fmu, "ModelExchange", solver="CVode", relative_tolerance=1e-10, output=out, record_events=False,
               stop_time=0.5, start_values=start)
    cs = _fmpy(fmu, "CoSimulation", output=out, stop_time=0.5, start_values={**start, "max_internal_step": 1e-4})
    for n in out:
        a, b = _column(me, n, version), _column(cs, n, version)
        scale = max(1.0, float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) <= 1e-7 * scale, n
