"""``Manipulator.from_parameters``: the arm rebuilt from FMU parameter values (the plant owns its names)."""

from __future__ import annotations

import numpy as np
import pytest

from plant import ConfigurationError, ParameterError, paper_manipulator
from plant.arm import Manipulator, parameter_names


@pytest.mark.parametrize("link_model", ["tip", "rod"])
def test_round_trip_through_fmu_parameter_values(link_model):
    arm = paper_manipulator(link_model)
    values = dict(zip(parameter_names(arm.n), arm.parameter_vector()))
    again = Manipulator.from_parameters(values)
    np.testing.assert_array_equal(again.parameter_vector(), arm.parameter_vector())
    assert again.links == arm.links


def test_missing_unknown_and_ignored_names():
    arm = paper_manipulator("tip")
    values = dict(zip(parameter_names(arm.n), arm.parameter_vector()))
    with pytest.raises(ConfigurationError, match=r"missing \['g'\]"):
        Manipulator.from_parameters({k: v for k, v in values.items() if k != "g"})
    with pytest.raises(ConfigurationError, match="unknown \\['max_internal_step'\\]"):
        Manipulator.from_parameters({**values, "max_internal_step": 1e-4})
    relaxed = Manipulator.from_parameters({**values, "max_internal_step": 1e-4}, strict=False)
    assert relaxed.n == 3
    with pytest.raises(ConfigurationError, match="no link masses"):
        Manipulator.from_parameters({"g": 10.0})
    with pytest.raises(ParameterError, match="m\\[2\\]"):
        Manipulator.from_parameters({**values, "m[2]": -1.0})
