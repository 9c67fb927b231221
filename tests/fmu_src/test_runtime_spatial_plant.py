"""The plant FMU of every named robot: built by the same packager, validated, and run against
independent references.

* ``fmpy.validation`` finds no problem; the variables carry the chain's names, units and
  descriptions; FMPy's ``simulate_fmu`` runs it.
* Free response against Pinocchio: with no torque, friction or disturbance, the FMU's state after
  0.3 s (communication step 10 ms, internal RK4 step 1e-4 s, the default) of a swing from rest
  (velocities up to 10 rad/s) equals classical RK4 of Pinocchio's ``aba`` at the same step within
  1e-10.  Both integrate the same ODE with the same scheme and step, so they differ only by the
  rounding of the right-hand sides (1e-14 relative, ``tests/plant/test_plant_spatial_pinocchio.py``)
  carried through 3,000 steps: about 3e3 x 1e-4 s x |qdd| (~50) x 1e-14 = 1.5e-13, grown by how
  fast nearby motions of the free arm separate.  That growth, measured with Pinocchio alone (two
  runs 1e-12 apart), is at most 11 over 0.3 s for these arms, so 1e-10 has a margin of 50; over
  1 s it reaches 1e7 for the xArm (a free 7-axis arm tumbles chaotically), which would make any
  comparison of two codes a measure of that chaos rather than of the codes.
* Energy: without friction, disturbance and torque the FMU's ``energy`` output stays constant to
  RK4's error (order dt^4: below 1e-9 relative over the swing here).
* Prescribed torque against ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) of the
  spec's own ODE, restarted at every communication point (the held-input semantics): the error
  falls with the internal step at RK4's order 4 (internal steps 2.5e-3 to 6.25e-4 s), and on to
  the default 1e-4 s (1e-13 for the UR5, 3e-7 for the Kinova Jaco 2, whose light wrist moves
  fastest).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

import plant
from fmu_src import build_fmu
from plant.fmu_spec import manipulator_spec

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "plant"))
from pinocchio_reference import configuration, pin, pinocchio_model  # noqa: E402

pytestmark = pytest.mark.slow

H = 1e-2          # s, communication step
T_FREE = 0.3      # s, see the module docstring
DT = 1e-4         # s, the default max_internal_step


@pytest.fixture(scope="module", params=plant.robot_names())
def robot_fmu(request, tmp_path_factory):
    name = request.param
    chain = plant.robot(name)
    spec = manipulator_spec(chain, model_identifier=f"{name.capitalize()}Plant")
    fmu = build_fmu(spec, tmp_path_factory.mktemp(f"{name}_fmu"))
    return name, chain, spec, fmu


class Run:
    """One instance of the FMU, stepped with held torques."""

    def __init__(self, fmu: Path, start: dict[str, float]):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="spatial")
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.setReal([self.vr[k] for k in start], list(start.values()))
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def run(self, n: int, steps: int, torque) -> np.ndarray:
        taus = [self.vr[f"tau[{i}]"] for i in range(1, n + 1)]
        for k in range(steps):
            self.slave.setReal(taus, list(torque(k * H)))
            self.slave.doStep(k * H, H)
        out = self.slave.getReal([self.vr[f"{s}[{i}]"] for s in ("q", "qd") for i in range(1, n + 1)])
        self.slave.terminate()
        self.slave.freeInstance()
        return np.array(out)


def free_start(chain) -> dict[str, float]:
    """A swing from rest under gravity: every joint 0.3 rad from the chain's default q0 (towards
    the middle of its range), no friction."""
    lo, hi = chain.position_limits
    bounded = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)), 0.0)
    q0 = np.array(chain.q0) + np.where(mid >= np.array(chain.q0), 0.3, -0.3)
    start = {f"q0[{k}]": float(v) for k, v in enumerate(q0, start=1)}
    start.update({f"{kind}[{k}]": 0.0 for kind in ("F_c", "F_v", "d_amp") for k in range(1, chain.n + 1)})
    return start


def test_robot_fmu_validates_and_declares_its_variables(robot_fmu):
    name, chain, spec, fmu = robot_fmu
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    by = {v.name: v for v in md.modelVariables}
    n = chain.n
    for k, joint in enumerate(chain.joints, start=1):
        assert by[f"tau[{k}]"].causality == "input" and by[f"tau[{k}]"].unit == joint.units["tau"]
        assert by[f"q[{k}]"].causality == "output" and joint.name in by[f"q[{k}]"].description
        assert by[f"qdd[{k}]"].causality == "local"
        assert chain.bodies[k - 1].name in by[f"m[{k}]"].description
    assert float(by["m[1]"].start) == chain.bodies[0].mass
    assert by["payload"].variability == "tunable" and by["I_xx[2]"].unit == "kg.m2"
    assert sum(v.causality == "input" for v in md.modelVariables) == n
    assert name in md.description and "composite rigid bodies" in md.description
    assert md.defaultExperiment.stepSize == "0.001" or float(md.defaultExperiment.stepSize) == 1e-3


def test_robot_fmu_free_response_equals_rk4_of_pinocchio_aba(robot_fmu):
    name, chain, spec, fmu = robot_fmu
    start = free_start(chain)
    n = chain.n
    out = Run(fmu, start).run(n, round(T_FREE / H), lambda t: np.zeros(n))

    model = pinocchio_model(name)
    data = model.createData()
    zero = np.zeros(n)

    def f(x):
        return np.concatenate([x[n:], pin.aba(model, data, configuration(model, x[:n]), x[n:], zero)])

    x = np.concatenate([[start[f"q0[{k}]"] for k in range(1, n + 1)], chain.qd0])
    x_start = x.copy()
    dt = H / round(H / DT)  # the FMU's internal step: h / ceil(h / max_internal_step)
    for _ in range(round(T_FREE / dt)):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.max(np.abs(out[:n] - x_start[:n])) > 1e-2  # it moved
    np.testing.assert_allclose(out, x, rtol=0, atol=1e-10)


def test_robot_fmu_conserves_energy_when_free(robot_fmu):
    name, chain, spec, fmu = robot_fmu
    result = simulate_fmu(str(fmu), stop_time=T_FREE, output_interval=H, start_values=free_start(chain),
                          output=["energy", "q[2]"])
    e = result["energy"]
    assert np.ptp(result["q[2]"]) > 1e-2
    # RK4 at dt = 1e-4 s over 1 s: relative energy drift of order (dt omega)^4 omega T, < 1e-9 here
    assert np.max(np.abs(e - e[0])) < 1e-9 * max(1.0, abs(e[0]))


def test_robot_fmu_prescribed_torque_matches_solve_ivp_at_order_4(robot_fmu):
    name, chain, spec, fmu = robot_fmu
    n = chain.n
    start = free_start(chain)
    p = np.array([start.get(v.name, v.start) for v in spec.parameters])
    x0 = np.array(spec.initial_state(p)).ravel()
    model = plant.derive_model(chain)
    tau_g = np.array(model.G(x0[:n])).ravel()
    inertia = np.diag(np.array(model.M(x0[:n])))

    def torque(t):  # gravity at the start pose plus a sinusoid of about 5 rad/s2 on each joint
        return tau_g + 5.0 * inertia * np.sin(3.0 * t + np.arange(n))

    h, steps = 0.04, 10
    x = x0.copy()
    for k in range(steps):
        tau = torque(k * h)
        sol = solve_ivp(lambda t, y: np.array(spec.ode(t, y, tau, p)).ravel(), (k * h, (k + 1) * h), x,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
    errors = []
    for m in (16, 32, 64, 400):  # internal steps 2.5e-3 ... 6.25e-4 s for the order; 1e-4 s, the default
        run = Run(fmu, {**start, "max_internal_step": h / m})
        taus = [run.vr[f"tau[{i}]"] for i in range(1, n + 1)]
        for k in range(steps):
            run.slave.setReal(taus, list(torque(k * h)))
            run.slave.doStep(k * h, h)
        out = np.array(run.slave.getReal([run.vr[f"{s}[{i}]"] for s in ("q", "qd") for i in range(1, n + 1)]))
        run.slave.terminate()
        run.slave.freeInstance()
        errors.append(np.max(np.abs(out - x)))
    orders = np.log2(np.array(errors[:2]) / np.array(errors[1:3]))
    assert errors[2] > 1e-11, errors  # above the reference's own error
    assert np.all(np.abs(orders - 4.0) < 0.3), (errors, orders)
    # and still fourth order down to the default step 1e-4 s (6.25 times smaller than h / 64), or
    # down to the reference's own error (DOP853 at rtol = atol = 1e-12)
    assert errors[3] < max(2.0 * errors[2] / 6.25**4, 1e-12), errors
