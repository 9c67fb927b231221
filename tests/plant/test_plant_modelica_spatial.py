"""The spatial arm's Modelica source: the derivation's operations as equations, read back by pymoca.

Tolerance 1e-12 relative: the source holds the derivation's own operations on the same constants,
so pymoca's ``M`` and ``b`` are the derivation's; the two ``qdd`` differ only by the solve
(CasADi's QR in :func:`plant.modelica.load_modelica_dynamics`, ``L D L^T`` in the model), each
backward stable, so by at most cond(M) (below 1e3 for these arms) times a few ulp: 1e-13.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import plant
from plant.modelica import load_modelica_dynamics, modelica_declarations, modelica_source, write_modelica

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module", params=["ur5", "panda"])
def round_trip(request, tmp_path_factory):
    model = plant.derive_model(plant.robot(request.param, F_c=0.5, d_amp=0.3))
    folder = tmp_path_factory.mktemp(f"mo_{request.param}")
    name = f"{request.param.capitalize()}Plant"
    write_modelica(model, folder, name)
    return model, folder, name, load_modelica_dynamics(folder, name, model.n, model.p_names)


def test_pymoca_dynamics_equal_the_derivation(round_trip, rng):
    model, _, _, qdd_mo = round_trip
    chain = model.manipulator
    for q in chain.sample_positions(rng, 20):
        t, qd, tau = rng.uniform(0, 10), rng.uniform(-2, 2, chain.n), rng.uniform(-1, 1, chain.n) * chain.effort_limits
        qd[rng.integers(chain.n)] = 0.0  # sign(0) = 0 in both
        a = np.array(qdd_mo(t, q, qd, tau, model.p_values)).ravel()
        b = np.array(model.forward_dynamics(t, q, qd, tau)).ravel()
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)))


def test_pymoca_dynamics_follow_the_parameters(round_trip, rng):
    model, _, _, qdd_mo = round_trip
    chain = model.manipulator
    heavier = chain.with_values(payload=2.0, g=9.7)
    other = plant.derive_model(heavier)
    q = chain.sample_positions(rng, 1)[0]
    qd, tau = rng.uniform(-1, 1, chain.n), rng.uniform(-5, 5, chain.n)
    a = np.array(qdd_mo(0.2, q, qd, tau, other.p_values)).ravel()
    b = np.array(other.forward_dynamics(0.2, q, qd, tau)).ravel()
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)))
    assert np.max(np.abs(a - np.array(model.forward_dynamics(0.2, q, qd, tau)).ravel())) > 1e-3


def test_declarations_and_text(round_trip):
    model, folder, name, _ = round_trip
    decl = modelica_declarations(folder, name)
    for p_name, value in zip(model.p_names, model.p_values):
        assert decl[p_name]["value"] == value, p_name
    n = model.n
    assert decl["m[1]"]["min"] == 0.0 and decl[f"q[{n}]"] == {"start": f"q0[{n}]", "fixed": True, "output": True}
    text = modelica_source(model, name)
    assert re.search(r'parameter Real I_xy\[\d\]\(each unit="kg.m2"\)', text)
    assert model.manipulator.bodies[0].name in text and "composite rigid bodies" in text
    assert f"M[{n},{n}]*der(qd[{n}]) + b[{n}] + F[{n}] + tau_d[{n}] = tau[{n}];" in text
