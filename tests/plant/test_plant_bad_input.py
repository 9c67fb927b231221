"""Bad input gives the plant's own errors, naming the parameter and its accepted range."""

from __future__ import annotations

import math

import pytest

import plant
from plant.errors import ConfigurationError, ParameterError, PlantError
from plant.lagrangian import lagrangian_expressions


def paper_links():
    return list(plant.paper_manipulator().links)


@pytest.mark.parametrize(
    "field, value, name, accepted",
    [
        ("m", 0.0, "m[2]", "> 0"),
        ("m", -1.0, "m[2]", "> 0"),
        ("l", 0.0, "l[2]", "> 0"),
        ("l", -0.3, "l[2]", "> 0"),
        ("r_c", -0.1, "r_c[2]", ">= 0"),
        ("I_c", -0.01, "I_c[2]", ">= 0"),
        ("m", math.nan, "m[2]", "> 0"),
        ("l", math.inf, "l[2]", "> 0"),
        ("m", "heavy", "m[2]", "> 0"),
    ],
)
def test_bad_link_values(field, value, name, accepted):
    links = paper_links()
    kw = dict(m=links[1].m, l=links[1].l, r_c=links[1].r_c, I_c=links[1].I_c)
    kw[field] = value
    links[1] = plant.Link(**kw)
    with pytest.raises(ParameterError) as err:
        plant.Manipulator(links)
    msg = str(err.value)
    assert repr(name) in msg and accepted in msg


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(g=-9.81), "g"),
        (dict(g=math.nan), "g"),
        (dict(F_c=-2.0), "F_c[1]"),
        (dict(F_v=(0.0, -1.0, 0.0)), "F_v[2]"),
        (dict(d_omega=math.inf), "d_omega"),
        (dict(d_amp=(1.0, math.nan, 1.0)), "d_amp[2]"),
        (dict(q0=(0.0, 0.0, math.inf)), "q0[3]"),
        (dict(qd0=math.nan), "qd0[1]"),
    ],
)
def test_bad_arm_values(kwargs, name):
    with pytest.raises(ParameterError, match=name.replace("[", r"\[").replace("]", r"\]")) as err:
        plant.paper_manipulator().with_values(**kwargs)
    assert "must be" in str(err.value)


def test_wrong_lengths_and_empty_arm():
    with pytest.raises(ConfigurationError, match="n >= 1"):
        plant.Manipulator([])
    with pytest.raises(ConfigurationError, match="2 entries but the arm has n = 3"):
        plant.paper_manipulator().with_values(F_c=(1.0, 2.0))
    with pytest.raises(ConfigurationError, match=r"links\[1\]"):
        plant.Manipulator([1.0, 2.0])
    with pytest.raises(ConfigurationError, match="unknown Manipulator argument"):
        plant.paper_manipulator().with_values(mass=3)


@pytest.mark.parametrize("n", [0, -2, 1.5, True])
def test_bad_n(n):
    with pytest.raises(ConfigurationError, match="n"):
        lagrangian_expressions(n)


def test_unknown_link_model():
    with pytest.raises(ConfigurationError, match=r"unknown link_model 'rods'.*'tip', 'rod'"):
        plant.paper_arm("rods")
    with pytest.raises(ConfigurationError, match=r"unknown link_model 'beam'"):
        plant.example_arm(4, "beam")
    with pytest.raises(ConfigurationError, match="n must be an integer >= 1, not 0"):
        plant.example_arm(0)


def test_singular_link_refused():
    links = paper_links()
    links[2] = plant.Link(m=1.0, l=0.2, r_c=0.0, I_c=0.0)
    with pytest.raises(ParameterError, match="r_c\\[3\\] = 0 and I_c\\[3\\] = 0"):
        plant.Manipulator(links)


def test_errors_share_the_project_root():
    from fmu_src.errors import ArnnCosimError, ParameterError as OneParameterError

    assert ParameterError is OneParameterError
    assert issubclass(PlantError, ArnnCosimError) and issubclass(PlantError, ValueError)
    assert issubclass(ParameterError, ArnnCosimError) and issubclass(ParameterError, ValueError)
