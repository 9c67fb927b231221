"""A model without states (like the PD and backstepping controllers): y = g(t, u, p) only."""

from __future__ import annotations

import casadi
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_src import build_fmu
from fmu_src.spec import ModelSpec, Variable
from runtime_harness import Slave, unzip


def gain_spec() -> ModelSpec:
    """y = k * u + sin(t): direct feedthrough, time dependence, no state."""
    t = casadi.SX.sym("t")
    x = casadi.SX.sym("x", 0)
    u = casadi.SX.sym("u", 2)
    p = casadi.SX.sym("p", 1)
    y = p[0] * u + casadi.sin(t)
    names = ["t", "x", "u", "p"]
    return ModelSpec(
        model_identifier="StatelessGain",
        description="static gain plus sin(t), no state",
        parameters=(Variable("k", 2.0, "", "gain", variability="tunable"),),
        inputs=(Variable("u[1]", 0.0), Variable("u[2]", 0.0)),
        outputs=(Variable("y[1]"), Variable("y[2]")),
        states=(),
        ode=casadi.Function("ode", [t, x, u, p], [casadi.SX(0, 1)], names, ["xdot"]),
        output=casadi.Function("output", [t, x, u, p], [y], names, ["y"]),
        initial_state=casadi.Function("x0", [p], [casadi.SX(0, 1)], ["p"], ["x0"]),
    )


@pytest.fixture(scope="module")
def gain_dir(fmu_dir, tmp_path_factory):
    return unzip(build_fmu(gain_spec(), fmu_dir), tmp_path_factory.mktemp("gain"))


def test_stateless_fmu_validates(gain_dir):
    assert validate_fmu(str(gain_dir)) == []
    md = read_model_description(str(gain_dir))
    assert md.derivatives == []
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps == {"y[1]": {"u[1]"}, "y[2]": {"u[2]"}}


def test_stateless_fmu_steps_and_round_trips(gain_dir):
    s = Slave(gain_dir)
    s.initialize()
    for k in range(10):
        s.set_names(["u[1]", "u[2]"], [k, -k])
        s.fmu.doStep(k * 0.1, 0.1)
    s.set_names(["u[1]", "u[2]"], [1.0, 3.0])
    np.testing.assert_allclose(s.get("y[1]", "y[2]"), 2.0 * np.array([1.0, 3.0]) + np.sin(1.0),
                               rtol=1e-15)
    state = s.fmu.getFMUstate()
    blob = s.serialize(state)
    s.fmu.freeFMUstate(state)
    restored = s.deserialize(blob)
    s.fmu.setFMUstate(restored)
    s.fmu.freeFMUstate(restored)
    dd = s.fmu.getDirectionalDerivative(s.refs(["y[1]", "y[2]"]), s.refs(["u[2]", "k"]), [1.0, 1.0])
    np.testing.assert_allclose(dd, [1.0, 2.0 + 3.0], rtol=1e-15)
    s.free()
