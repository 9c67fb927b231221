"""The controller ModelSpecs: one interface for all four, ranges from the parameter table."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import ParameterError
from controller.fmu_spec import arnn_spec, backstepping_spec, pd_spec, rbfnn_spec
from controller.parameters import ParameterSet


@pytest.fixture(scope="module")
def specs():
    return {"ARNNController": arnn_spec(), "RBFNNController": rbfnn_spec(),
            "BacksteppingController": backstepping_spec(), "PDController": pd_spec()}


def test_all_controllers_share_inputs_and_outputs(specs):
    for identifier, spec in specs.items():
        assert spec.model_identifier == identifier
        assert [v.name for v in spec.inputs] == ["q[1]", "q[2]", "q[3]", "qd[1]", "qd[2]", "qd[3]"]
        connected = [v.name for v in spec.outputs if v.name not in spec.local_outputs]
        assert connected == ["tau[1]", "tau[2]", "tau[3]"]
        assert {"q_d[1]", "z1[3]", "z2[2]"} <= spec.local_outputs


def test_state_counts(specs):
    assert len(specs["ARNNController"].states) == 120
    assert len(specs["RBFNNController"].states) == 3 * 5**3  # W[k,l]: n m^n, a lattice of 5 levels over 3 positions
    assert len(specs["BacksteppingController"].states) == 0
    assert len(specs["PDController"].states) == 0


def test_arnn_observables_for_the_papers_figures(specs):
    names = {v.name for v in specs["ARNNController"].outputs}
    for base in ("q_d", "z1", "z2", "y_hat", "tau_smc"):
        assert {f"{base}[{i}]" for i in (1, 2, 3)} <= names
    assert {"W_norm_M", "W_norm_C", "W_norm_G", "W_norm_F"} <= names


def test_parameter_ranges_reach_the_spec(specs):
    p = {v.name: v for v in specs["ARNNController"].parameters}
    assert p["rbf_width"].lower == 0.0 and p["rbf_width"].lower_strict
    assert not p["rbf_width"].accepts(0.0) and p["rbf_width"].accepts(1e-3)
    assert not p["k_M"].accepts(-1.0) and p["k_M"].accepts(0.0)
    assert not p["L1[2]"].accepts(0.0)
    assert p["L2[1]"].start == 60.0 and p["eta_P[3]"].start == 0.05
    assert all(v.variability == "fixed" and v.description for v in p.values())


def test_start_values_follow_the_given_parameter_set():
    ps = ParameterSet.default("ARNNController").replace(L2=40.0)
    spec = arnn_spec(params=ps)
    assert {v.name: v.start for v in spec.parameters}["L2[2]"] == 40.0
    with pytest.raises(ParameterError, match="does not fit ARNNController"):
        arnn_spec(n=2, params=ps)


@pytest.mark.parametrize("n", [1, 2, 6])
def test_any_number_of_joints_builds(n):
    spec = arnn_spec(n)
    assert len(spec.states) == 10 * n * (n + 1)
    assert len(spec.inputs) == 2 * n
    assert pd_spec(n).output.size1_out(0) == 4 * n


def test_initial_state_is_zero(specs):
    spec = specs["ARNNController"]
    p = np.array([v.start for v in spec.parameters])
    np.testing.assert_array_equal(spec.initial_state(p).full().ravel(), np.zeros(120))


def test_controller_spec_dispatches_by_identifier():
    from controller.errors import DimensionError
    from controller.fmu_spec import controller_spec

    assert controller_spec("PDController", 2).model_identifier == "PDController"
    assert len(controller_spec("ARNNController", 2).states) == 60
    with pytest.raises(DimensionError, match="backstepping_spec\\(arm=...\\)"):
        controller_spec("BacksteppingController", 6)
    with pytest.raises(ParameterError, match="unknown controller 'LQR'"):
        controller_spec("LQR")


def test_parameter_values_name_exactly_the_fmu_parameters(specs):
    """The master sets parameter_values(...) by name: the keys are the spec's parameter names."""
    from controller.parameters import parameter_values

    for identifier, spec in specs.items():
        m = 5 if identifier in ("ARNNController", "RBFNNController") else 1
        values = parameter_values(identifier, 3, m)
        assert list(values) == [v.name for v in spec.parameters]
        assert [values[v.name] for v in spec.parameters] == [v.start for v in spec.parameters]
