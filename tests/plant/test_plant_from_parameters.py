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


@pytest.mark.parametrize("link_model", ["tip", "rod"])
def test_payload_is_a_point_mass_at_the_tip(link_model, rng):
    """An arm with a payload m_p at the tip equals the arm whose last link carries it: mass
    m_n + m_p, centre of mass at their mean position, inertia by the parallel-axis theorem."""
    import plant

    arm = paper_manipulator(link_model)
    m_p = 1.6
    loaded = plant.derive_model(arm.with_values(payload=m_p))
    last = arm.links[-1]
    m = last.m + m_p
    r = (last.m * last.r_c + m_p * last.l) / m
    inertia = last.I_c + last.m * (last.r_c - r) ** 2 + m_p * (last.l - r) ** 2
    merged = plant.derive_model(arm.with_values(links=(*arm.links[:-1], plant.Link(m, last.l, r, inertia))))
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(np.array(loaded.M(q)), np.array(merged.M(q)), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(np.array(loaded.C(q, qd)), np.array(merged.C(q, qd)), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.array(loaded.G(q)), np.array(merged.G(q)), rtol=1e-13, atol=1e-13)
    with pytest.raises(ParameterError, match="payload"):
        arm.with_values(payload=-1.0)
