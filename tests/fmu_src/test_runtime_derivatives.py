"""fmi2GetDirectionalDerivative against finite differences, and ModelStructure dependencies."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from runtime_harness import ERROR, Slave, status
from runtime_toy import PARAMS, toy_spec

UNKNOWNS = ("pos", "force", "energy", "der(x[1])", "der(x[2])")
STATES = ("x[1]", "x[2]")


def model_values(spec, x, u, p):
    """(y, xdot) from the spec's CasADi functions (CasADi's VM, not the generated C)."""
    y = np.array(spec.output(0.0, x, u, p)).ravel()
    xdot = np.array(spec.ode(0.0, x, u, p)).ravel()
    return np.concatenate([y, xdot])


@pytest.fixture
def slave(toy_dir):
    s = Slave(toy_dir)
    s.initialize()
    s.set(u=0.4)
    s.fmu.doStep(0.0, 0.37)
    yield s
    s.free()


def test_directional_derivatives_match_central_differences(slave, rng):
    spec = toy_spec()
    x = slave.get(*STATES)
    u = slave.get("u")
    p = slave.get(*[v.name for v in PARAMS])
    knowns = [*STATES, "u", *[v.name for v in PARAMS]]
    z0 = np.concatenate([x, u, p])
    eps = 1e-6
    for _ in range(5):
        seed = rng.normal(size=len(knowns))
        zp, zm = z0 + eps * seed, z0 - eps * seed
        fd = (model_values(spec, zp[:2], zp[2:3], zp[3:]) -
              model_values(spec, zm[:2], zm[2:3], zm[3:])) / (2 * eps)
        dd = np.array(slave.fmu.getDirectionalDerivative(slave.refs(UNKNOWNS), slave.refs(knowns),
                                                         list(seed)))
        np.testing.assert_allclose(dd, fd, rtol=1e-7, atol=1e-8)


def test_input_derivative_matches_the_fmu_itself(slave):
    """Black box: perturb the input through fmi2SetReal and difference the FMU's own outputs."""
    u0 = slave.get("u")[0]
    eps = 1e-6
    slave.set(u=u0 + eps)
    plus = slave.get(*UNKNOWNS)
    slave.set(u=u0 - eps)
    minus = slave.get(*UNKNOWNS)
    slave.set(u=u0)
    dd = slave.fmu.getDirectionalDerivative(slave.refs(UNKNOWNS), slave.refs(["u"]), [1.0])
    np.testing.assert_allclose(dd, (plus - minus) / (2 * eps), rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("unknown, known, why", [
    ("u", "x[1]", "unknowns must be outputs"),
    ("pos", "pos", "knowns must be inputs, states or model parameters"),
    ("pos", "max_internal_step", "knowns must be"),
])
def test_bad_directional_derivative_references(slave, unknown, known, why):
    assert status(slave.fmu.getDirectionalDerivative, slave.refs([unknown]), slave.refs([known]),
                  [1.0]) == ERROR
    assert why in slave.last_error()


def test_directional_derivative_refuses_non_finite_seed(slave):
    assert status(slave.fmu.getDirectionalDerivative, slave.refs(["pos"]), slave.refs(["u"]),
                  [float("nan")]) == ERROR


def deps(md, section):
    names = {i + 1: v.name for i, v in enumerate(md.modelVariables)}
    return {u.variable.name: {d.name for d in u.dependencies} for u in getattr(md, section)}, names


def test_model_structure_dependencies(toy_fmu):
    md = read_model_description(str(toy_fmu))
    # by hand from the toy equations (runtime_toy.py): pos = x1, force = c x2 + d u,
    # der(x1) = x2, der(x2) = -k x1 - c x2 - eps x1^3 + b u
    outputs, _ = deps(md, "outputs")
    assert outputs == {"pos": {"x[1]"}, "force": {"x[2]", "u"}}
    derivatives, _ = deps(md, "derivatives")
    assert derivatives == {"der(x[1])": {"x[2]"}, "der(x[2])": {"x[1]", "x[2]", "u"}}
    initial, _ = deps(md, "initialUnknowns")
    assert initial == {
        "pos": {"x1_0"},
        "force": {"c", "x2_0", "d", "u"},
        "x[1]": {"x1_0"},
        "x[2]": {"x2_0"},
        "der(x[1])": {"x2_0"},
        "der(x[2])": {"k", "c", "epsilon", "b", "x1_0", "x2_0", "u"},
    }
    assert [u.variable.name for u in md.derivatives] == ["der(x[1])", "der(x[2])"]
    assert all(v.derivative.name == v.name[4:-1] for v in md.modelVariables
               if v.name.startswith("der("))
