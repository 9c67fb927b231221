"""Controllers built with trajectory inputs (``trajectory="inputs"``) against the built-in trajectory.

Fed the paper's sinusoid, computed by the same CasADi expression the built-in trajectory is, a
controller with inputs evaluates the same floating-point operations at a communication point as
the built-in one: its outputs and derivatives are equal bit for bit (tested on the CasADi
functions of every controller, and on the FMUs of PD, which has no state).  Over a run the weights
of an adaptive law differ by the hold: the built-in reference advances inside each RK4 step, the
input is held at its sample, so the difference is first order in the step (tested as the observed
order of the ARNN FMU's weights).
"""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest

from controller import fmu_spec
from controller.errors import ParameterError
from controller.trajectory import desired_trajectory

fmpy = pytest.importorskip("fmpy")
import fmpy.validation  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

N = 3
CONTROLLERS = ("ARNNController", "ARNNServoController", "RBFNNController", "PDController",
               "BacksteppingController")


def _sinusoid(spec):
    """``t -> (q_d, qd_d, qdd_d)`` stacked, the paper's sinusoid of ``spec``'s ``traj_*`` starts,
    as a CasADi function (the expression the built-in trajectory evaluates)."""
    start = {v.name: v.start for v in spec.parameters}
    col = [casadi.DM([start[f"{k}[{i}]"] for i in range(1, N + 1)])
           for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase")]
    t = casadi.SX.sym("t")
    f = casadi.Function("ref", [t], [casadi.vertcat(*desired_trajectory(t, *col))])
    return lambda time: np.asarray(f(time)).ravel()


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_inputs_fed_the_sinusoid_give_the_builtin_outputs_and_derivatives_bit_for_bit(controller, rng):
    paper = fmu_spec.controller_spec(controller)
    inputs = fmu_spec.controller_spec(controller, trajectory="inputs")
    assert inputs.model_identifier == controller + "TrajectoryInputs"
    assert [v.name for v in inputs.inputs][2 * N:] == [f"{b}[{i}]" for b in ("q_d", "qd_d", "qdd_d")
                                                       for i in range(1, N + 1)]
    assert not [v for v in inputs.parameters if v.name.startswith("traj_")]
    ref = _sinusoid(paper)
    p_paper = np.array([v.start for v in paper.parameters])
    p_inputs = np.array([v.start for v in inputs.parameters])
    names = [v.name for v in inputs.outputs]
    at = [[v.name for v in paper.outputs].index(name) for name in names]
    for _ in range(5):
        t = float(rng.uniform(0.0, 10.0))
        x = rng.normal(0.0, 0.3, len(paper.states))
        u = rng.uniform(-1.5, 1.5, 2 * N)
        u_in = np.concatenate([u, ref(t)])
        y_p = np.asarray(paper.output(t, x, u, p_paper)).ravel()[at]
        y_i = np.asarray(inputs.output(t, x, u_in, p_inputs)).ravel()
        assert np.array_equal(y_p, y_i), f"{controller} outputs at t = {t}: {np.abs(y_p - y_i).max()}"
        f_p = np.asarray(paper.ode(t, x, u, p_paper)).ravel()
        f_i = np.asarray(inputs.ode(t, x, u_in, p_inputs)).ravel()
        assert np.array_equal(f_p, f_i), f"{controller} derivatives at t = {t}"


def test_an_unknown_trajectory_source_is_refused():
    with pytest.raises(ParameterError, match="'paper'.*'inputs'"):
        fmu_spec.pd_spec(trajectory="spline")


@pytest.fixture(scope="session")
def built(fmu_cache):
    from fmu_src import build_fmu

    specs = {"pd": fmu_spec.pd_spec(), "pd_in": fmu_spec.pd_spec(trajectory="inputs"),
             "arnn": fmu_spec.arnn_spec(), "arnn_in": fmu_spec.arnn_spec(trajectory="inputs")}
    return {key: build_fmu(spec, fmu_cache / "trajectory_inputs") for key, spec in specs.items()}, specs


class _Slave:
    def __init__(self, path):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="c")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, names, values):
        self.fmu.setReal([self.vr[k] for k in names], list(values))

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[k] for k in names]))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _run(paths, specs, key, h, t_stop, read):
    """Drive the built-in FMU and the one with inputs (fed the sinusoid at every communication
    point) with the same measured ``q, qd`` (the desired trajectory plus a fixed offset, a smooth
    tracking error); return the values of ``read`` of both at ``t_stop``."""
    ref = _sinusoid(specs[key])
    a, b = _Slave(paths[key]), _Slave(paths[key + "_in"])
    q_names = [f"{s}[{i}]" for s in ("q", "qd") for i in range(1, N + 1)]
    traj_names = [f"{s}[{i}]" for s in ("q_d", "qd_d", "qdd_d") for i in range(1, N + 1)]
    offset = np.array([0.05, -0.03, 0.02])
    try:
        for k in range(round(t_stop / h)):
            t = k * h
            r = ref(t)
            u = np.concatenate([r[:N] + offset * math.cos(t), r[N:2 * N] - offset * math.sin(t)])
            a.set(q_names, u)
            b.set(q_names + traj_names, np.concatenate([u, r]))
            ya, yb = a.get(["tau[1]", "tau[2]", "tau[3]"]), b.get(["tau[1]", "tau[2]", "tau[3]"])
            if key == "pd":  # no state: every sample is bit for bit the built-in one
                assert np.array_equal(ya, yb), f"PD tau at t = {t}: {ya} != {yb}"
            a.fmu.doStep(t, h)
            b.fmu.doStep(t, h)
        return a.get(read), b.get(read)
    finally:
        a.close()
        b.close()


def test_fmus_with_trajectory_inputs_validate(built):
    paths, _ = built
    for key in ("pd_in", "arnn_in"):
        assert fmpy.validation.validate_fmu(str(paths[key])) == []


def test_pd_fmu_fed_the_sinusoid_gives_the_builtin_torque_bit_for_bit(built):
    paths, specs = built
    _run(paths, specs, "pd", 1e-3, 0.5, ["tau[1]"])


def test_arnn_fmu_fed_the_held_sinusoid_differs_from_the_builtin_by_first_order_in_h(built):
    """The built-in reference advances inside each step, the input is held: the weights differ by
    O(h).  Halving h halves the difference: observed order log2(e_h / e_{h/2}) in [0.9, 1.1]
    (measured 1.008 for 5e-4 -> 2.5e-4 s over 0.2 s, 1.004 one halving further).  The differences
    (about 1e-2 of weights of order 1) are thirteen orders above the rounding of the two runs, so
    the order does not depend on the CPU."""
    paths, specs = built
    weights = [v.name for v in specs["arnn"].states]
    errors = []
    for h in (5e-4, 2.5e-4):
        wa, wb = _run(paths, specs, "arnn", h, 0.2, weights)
        errors.append(np.max(np.abs(wa - wb)))
        assert errors[-1] > 1e-6 * np.max(np.abs(wa))
    order = math.log2(errors[0] / errors[1])
    assert 0.9 <= order <= 1.1, f"observed order {order:.3f} of the hold's difference ({errors})"
