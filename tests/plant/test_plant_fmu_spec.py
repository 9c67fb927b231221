"""The plant's FMU model spec: the contract of fmu_src.spec, equal to the derived dynamics."""

from __future__ import annotations

import re

import casadi
import numpy as np
import pytest

import plant
from plant.errors import ConfigurationError
from plant.examples import example_arm
from plant.fmu_spec import DEFAULT_MAX_INTERNAL_STEP, MAX_INTERNAL_STEP_REASON, manipulator_spec, parameter_values
from plant.printed import printed_model


def test_spec_matches_derived_dynamics(rng):
    model = plant.paper_arm()
    spec = manipulator_spec()
    p = np.array(list(parameter_values().values()))
    np.testing.assert_array_equal(p, model.p_values)
    assert [v.name for v in spec.parameters] == list(parameter_values())
    for _ in range(10):
        t = rng.uniform(0, 5)
        q, qd, tau = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3), rng.uniform(-10, 10, 3)
        x = np.concatenate([q, qd])
        xdot = np.array(spec.ode(t, x, tau, p)).ravel()
        qdd = np.array(model.forward_dynamics(t, q, qd, tau)).ravel()
        np.testing.assert_allclose(xdot, np.concatenate([qd, qdd]), rtol=1e-12, atol=1e-13)
        y = np.array(spec.output(t, x, tau, p)).ravel()
        np.testing.assert_allclose(y[:9], np.concatenate([q, qd, qdd]), rtol=1e-12, atol=1e-13)
        assert y[9] == pytest.approx(float(model.energy(q, qd)), rel=1e-14)
    np.testing.assert_array_equal(np.array(spec.initial_state(p)).ravel(), [0.1, 0.0, -0.1, 0, 0, 0])


def test_energy_output_closed_form():
    """E at rest hanging straight down: V = -g sum_k m_k y_k with y_k the depth of mass k."""
    spec = manipulator_spec()
    p = np.array(list(parameter_values().values()))
    E = float(np.array(spec.output(0, np.zeros(6), np.zeros(3), p)).ravel()[-1])
    depth = np.cumsum([0.45, 0.34, 0.22])
    assert E == pytest.approx(-10.0 * np.dot([4.5, 3.2, 1.6], depth), rel=1e-14)


def test_variable_table():
    spec = manipulator_spec()
    names = [v.name for v in spec.outputs]
    assert names == [f"q[{k}]" for k in (1, 2, 3)] + [f"qd[{k}]" for k in (1, 2, 3)] + \
        [f"qdd[{k}]" for k in (1, 2, 3)] + ["energy"]
    assert spec.local_outputs == frozenset({"qdd[1]", "qdd[2]", "qdd[3]", "energy"})
    assert [v.name for v in spec.inputs] == ["tau[1]", "tau[2]", "tau[3]"]
    assert all(v.start == 0.0 and v.unit == "N.m" for v in spec.inputs)
    assert [v.description for v in spec.states] == [f"state q[{k}]" for k in (1, 2, 3)] + \
        [f"state qd[{k}]" for k in (1, 2, 3)]
    by = {v.name: v for v in spec.parameters}
    assert by["m[2]"].lower == 0 and by["m[2]"].lower_strict and by["m[2]"].unit == "kg"
    assert not by["m[2]"].accepts(0.0) and by["r_c[1]"].accepts(0.0) and not by["F_c[3]"].accepts(-1.0)
    assert by["I_c[1]"].unit == "kg.m2" and by["F_v[1]"].unit == "N.m.s/rad" and by["d_omega"].unit == "rad/s"
    tunable = {v.name for v in spec.parameters if v.variability == "tunable"}
    assert tunable == {"payload", "d_omega", "d_amp[1]", "d_amp[2]", "d_amp[3]"}  # a master may change them
    assert by["payload"].start == 0.0 and by["payload"].unit == "kg" and not by["payload"].accepts(-0.1)
    for f in (spec.ode, spec.output, spec.initial_state):
        assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", f.name())
    # direct feedthrough: qdd depends on tau, q and qd do not
    x, u, p, t = (casadi.SX.sym(s, n) for s, n in (("x", 6), ("u", 3), ("p", 30), ("t", 1)))
    J = casadi.jacobian(spec.output(t, x, u, p), u)
    assert casadi.depends_on(spec.output(t, x, u, p)[6:9], u) and not casadi.depends_on(spec.output(t, x, u, p)[:6], u)
    assert J.shape == (10, 3)


@pytest.mark.parametrize("n", [2, 6])
def test_other_arms(n):
    arm = example_arm(n)
    spec = manipulator_spec(arm, f"Arm{n}")
    assert spec.ode.size1_in(1) == 2 * n and spec.ode.size1_in(3) == 9 * n + 3
    assert spec.ode.name() == f"Arm{n}_ode"
    assert parameter_values(arm)["m[1]"] == 4.5


def test_printed_model_refused():
    with pytest.raises(ConfigurationError, match="not derived"):
        manipulator_spec(printed_model())
    with pytest.raises(ConfigurationError):
        manipulator_spec("paper")


def test_max_internal_step_justification():
    """The frequencies quoted in the reason, recomputed by finite differences of G."""
    assert DEFAULT_MAX_INTERNAL_STEP == 1e-4
    for link_model, quoted in (("tip", 10.8), ("rod", 15.4)):
        model = plant.paper_arm(link_model)
        e = 1e-6
        K = np.column_stack([(np.array(model.G(e * np.eye(3)[j])) - np.array(model.G(-e * np.eye(3)[j]))).ravel() / (2 * e)
                             for j in range(3)])
        w = np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(np.array(model.M(np.zeros(3))), K)).real))
        assert w == pytest.approx(quoted, abs=0.05)
        assert f"{quoted} rad/s" in MAX_INTERNAL_STEP_REASON
        assert DEFAULT_MAX_INTERNAL_STEP * w < 2.8 / 100  # deep inside RK4's stability interval
    M33 = float(plant.paper_arm().M(np.zeros(3))[2, 2])
    assert DEFAULT_MAX_INTERNAL_STEP * 2.0 / M33 == pytest.approx(3e-3, rel=0.15)


def test_signal_declarations():
    arm = plant.paper_manipulator()
    sig = {s.name: s for s in arm.signals()}
    assert sig["q[3]"].start == -0.1 and sig["q[3]"].is_state and sig["q[3]"].start_parameter == "q0[3]"
    assert sig["qd[1]"].causality == "output" and sig["qd[1]"].unit == "rad/s"
    assert sig["tau[2]"].causality == "input" and sig["tau[2]"].start == 0.0 and not sig["tau[2]"].is_state
    spec_desc = {v.name: v.description for v in manipulator_spec().outputs}
    assert spec_desc["q[2]"] == sig["q[2]"].description


def test_spatial_spec_matches_the_chain_model(rng):
    chain = plant.robot("panda", payload=0.4, F_c=0.3)
    model = plant.derive_model(chain)
    spec = manipulator_spec(chain, "PandaPlant")
    n = chain.n
    p = np.array([v.start for v in spec.parameters])
    np.testing.assert_array_equal(p, model.p_values)
    assert [v.name for v in spec.parameters] == list(model.p_names)
    for q in chain.sample_positions(rng, 5):
        t, qd, tau = rng.uniform(0, 5), rng.uniform(-2, 2, n), rng.uniform(-10, 10, n)
        x = np.concatenate([q, qd])
        xdot = np.array(spec.ode(t, x, tau, p)).ravel()
        qdd = np.array(model.forward_dynamics(t, q, qd, tau)).ravel()
        np.testing.assert_array_equal(xdot, np.concatenate([qd, qdd]))  # the same expression
        y = np.array(spec.output(t, x, tau, p)).ravel()
        assert y[-1] == pytest.approx(float(model.energy(q, qd)), rel=1e-14)
    assert spec.default_step == 1e-3 and "composite rigid bodies" in spec.description
    assert "panda.urdf" in spec.description


def test_spatial_spec_units_of_a_prismatic_joint():
    from plant.chain import Body, Joint, SerialChain

    chain = SerialChain([Joint("turn"), Joint("slide", "prismatic", translation=(0.3, 0, 0), axis=(1, 0, 0))],
                        [Body("arm", 2.0, (0.15, 0, 0), (0.001, 0, 0, 0.01, 0, 0.01)),
                         Body("carriage", 1.0, (0.05, 0, 0), (0.001, 0, 0, 0.001, 0, 0.001))])
    spec = manipulator_spec(chain, "TurnSlide")
    units = {v.name: v.unit for v in (*spec.inputs, *spec.outputs, *spec.states, *spec.parameters)}
    assert (units["tau[1]"], units["tau[2]"]) == ("N.m", "N")
    assert (units["q[2]"], units["qd[2]"], units["qdd[2]"], units["x[2]"], units["x[4]"]) == ("m", "m/s", "m/s2", "m", "m/s")
    assert units["F_v[2]"] == "N.s/m" and units["q0[2]"] == "m"


def test_spatial_max_internal_step_justification():
    """The rates quoted in the spatial reason, recomputed: sqrt(max |eig(M^-1 dG/dq)|) over each
    arm's joint ranges (500 seeded samples here; the quoted bounds hold over 20,000)."""
    from plant.fmu_spec import SPATIAL_MAX_INTERNAL_STEP_REASON

    quoted = {"ur5": 9.6, "panda": 22, "kinova": 50}
    for name, rate in quoted.items():
        chain = plant.robot(name)
        model = plant.derive_model(chain)
        q = casadi.SX.sym("q", chain.n)
        dG = casadi.Function("dG", [q], [casadi.jacobian(model.G(q), q)])
        worst = 0.0
        for qq in chain.sample_positions(np.random.default_rng(0), 500):
            ev = np.linalg.eigvals(np.linalg.solve(np.array(model.M(qq)), np.array(dG(qq))))
            worst = max(worst, float(np.sqrt(np.max(np.abs(ev)))))
        assert worst <= rate, (name, worst)
        assert DEFAULT_MAX_INTERNAL_STEP * worst < 2.8 / 100
    assert "below 50 rad/s" in SPATIAL_MAX_INTERNAL_STEP_REASON and "UR5 9.5" in SPATIAL_MAX_INTERNAL_STEP_REASON
