"""The Modelica source: written from the derivation, read back by pymoca, dynamics equal to 1e-12."""

from __future__ import annotations

import re

import numpy as np
import pytest

import plant
from plant.errors import ConfigurationError, ModelicaError
from plant.examples import example_arm
from plant.modelica import (PAPER_MODELICA, load_modelica_dynamics, modelica_declarations, modelica_source,
                            write_modelica)

CASES = {
    "tip": lambda: plant.paper_arm("tip"),
    "rod": lambda: plant.paper_arm("rod"),
    "n2": lambda: plant.derive_model(example_arm(2, "tip")),
}


@pytest.fixture(scope="session")
def modelica_round_trip(tmp_path_factory):
    """Write each case once per session and read it back with pymoca (about 2 s each)."""
    out = {}
    for key, make in CASES.items():
        model = make()
        folder = tmp_path_factory.mktemp(f"mo_{key}")
        write_modelica(model, folder, f"Plant_{key}")
        out[key] = (model, folder, load_modelica_dynamics(folder, f"Plant_{key}", model.n))
    return out


@pytest.mark.parametrize("key", list(CASES))
def test_pymoca_dynamics_equal_derived(modelica_round_trip, rng, key):
    model, _, qdd_mo = modelica_round_trip[key]
    n = model.n
    for _ in range(20):
        t = rng.uniform(0, 10)
        q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
        qd[rng.integers(n)] = 0.0  # sign(0) = 0 in both
        a = np.array(qdd_mo(t, q, qd, tau, model.p_values)).ravel()
        b = np.array(model.forward_dynamics(t, q, qd, tau)).ravel()
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_pymoca_dynamics_follow_parameters(modelica_round_trip, rng):
    """p is an input of the Modelica dynamics: other parameter values give the other arm's dynamics."""
    model, _, qdd_mo = modelica_round_trip["tip"]
    other = plant.derive_model(plant.paper_manipulator("rod").with_values(g=9.81, F_v=0.3, d_omega=2.0))
    q, qd, tau = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)
    a = np.array(qdd_mo(0.4, q, qd, tau, other.p_values)).ravel()
    np.testing.assert_allclose(a, np.array(other.forward_dynamics(0.4, q, qd, tau)).ravel(), rtol=1e-12, atol=1e-12)


def test_declarations_read_back(modelica_round_trip):
    model, folder, _ = modelica_round_trip["tip"]
    decl = modelica_declarations(folder, "Plant_tip")
    for name, value in zip(model.p_names, model.p_values):
        assert decl[name]["value"] == value
    assert decl["m[1]"]["min"] == 0.0 and decl["g"]["min"] == 0.0
    for k in (1, 2, 3):
        assert decl[f"q[{k}]"] == {"start": f"q0[{k}]", "fixed": True, "output": True}
        assert decl[f"qd[{k}]"]["start"] == f"qd0[{k}]" and decl[f"qd[{k}]"]["output"]
        assert decl[f"tau[{k}]"] == {"input": True}


def test_text_units_descriptions_and_equations():
    model = plant.paper_arm()
    text = modelica_source(model)
    for pd in model.manipulator.parameters():
        symbol = pd.name.split("[")[0]
        decl = re.search(rf"parameter Real {re.escape(symbol)}(\[3\])?\((.*?)\)", text)
        assert decl and f'unit="{pd.unit}"' in decl.group(2), pd.name
    assert "der(q) = qd;" in text
    assert "M[3,1]*der(qd[1]) + M[3,2]*der(qd[2]) + M[3,3]*der(qd[3]) + Cqd[3] + G[3] + F[3] + tau_d[3] = tau[3];" in text
    assert "F[2] = F_c[2]*sign(qd[2]) + F_v[2]*qd[2];" in text
    assert "tau_d[1] = d_amp[1]*sin(d_omega*time);" in text
    # G of the tip arm as printed in the paper (r_c = l is a parameter value, so r_c appears), plus the
    # payload's term (a point mass at the tip, l[3] from joint 3; 0 by default)
    assert "G[3] = m[3]*r_c[3]*g*sin(q[1] + q[2] + q[3]) + l[3]*g*payload*sin(q[1] + q[2] + q[3]);" in text


def test_shipped_source_is_current():
    assert PAPER_MODELICA.read_text() == modelica_source(plant.paper_arm()), (
        "plant/ManipulatorPlant.mo is stale: regenerate it with "
        "python -c 'import plant; from plant.modelica import write_modelica; write_modelica(plant.paper_arm(), \"plant\")'"
    )


def test_bad_modelica_input(tmp_path):
    from plant.printed import printed_model

    with pytest.raises(ConfigurationError, match="derived model"):
        modelica_source(printed_model())
    with pytest.raises(ConfigurationError, match="identifier"):
        modelica_source(plant.paper_arm(), "not an identifier")
    (tmp_path / "Broken.mo").write_text("model Broken\n  Real x\nend Broken;\n")
    with pytest.raises(ModelicaError, match="pymoca could not read Broken"):
        load_modelica_dynamics(tmp_path, "Broken", 1)
