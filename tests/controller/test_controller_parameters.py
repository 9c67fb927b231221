"""Parameter tables: defaults per the paper, names, and refusal of bad values with clear messages."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import DimensionError, ParameterError
from controller.parameters import (
    TABLES, ParameterSet, parameter_values, size, split, xi_from_weight_bounds,
)


def test_arnn_defaults_are_the_papers_gains():
    v = parameter_values("ARNNController")
    assert [v[f"L1[{i}]"] for i in (1, 2, 3)] == [80.0] * 3
    assert [v[f"L2[{i}]"] for i in (1, 2, 3)] == [60.0] * 3
    assert (v["k_M"], v["k_C"], v["k_G"], v["k_F"]) == (15.0, 25.0, 25.0, 20.0)
    assert (v["eta_M"], v["eta_C"], v["eta_G"], v["eta_F"]) == (0.5,) * 4
    assert [v[f"eta_P[{i}]"] for i in (1, 2, 3)] == [0.5, 0.07, 0.05]
    assert [v[f"rbf_centre[{j}]"] for j in range(1, 6)] == [-1.0, -0.5, 0.0, 0.5, 1.0]
    assert v["boundary_layer"] == 0.0 and v["tau_limit"] == 0.0
    assert [v[f"traj_amplitude[{i}]"] for i in (1, 2, 3)] == [1.0, 0.5, 1.0]
    assert [v[f"traj_omega[{i}]"] for i in (1, 2, 3)] == [1.5, 2.0, 1.5]


def test_joint_defaults_repeat_the_paper_pattern_for_six_joints():
    ps = ParameterSet.default("ARNNController", n=6)
    np.testing.assert_array_equal(ps["eta_P"], [0.5, 0.07, 0.05, 0.5, 0.07, 0.05])
    assert len(ps.flat()) == size("ARNNController", 6, 5)


@pytest.mark.parametrize("controller", sorted(TABLES))
def test_split_inverts_vector(controller):
    ps = ParameterSet.default(controller, n=2, m=4)
    pieces = split(controller, ps.vector(), 2, 4)
    for name, _ in ps.values:
        np.testing.assert_array_equal(np.atleast_1d(pieces[name]), ps[name])
    assert list(ps.flat().values()) == list(ps.vector())


@pytest.mark.parametrize("change, fragment", [
    ({"L2": -1.0}, "'L2[1]' = -1.0 is out of range: it must be >= 0"),
    ({"L1": [80.0, 0.0, 80.0]}, "'L1[2]' = 0.0 is out of range: it must be > 0"),
    ({"rbf_width": 0.0}, "'rbf_width' = 0.0 is out of range: it must be > 0"),
    ({"k_C": -25.0}, "'k_C' = -25.0 is out of range"),
    ({"eta_P": np.nan}, "'eta_P[1]' = nan is out of range"),
    ({"xi": float("inf")}, "'xi' = inf"),
    ({"L1": [1.0, 2.0]}, "'L1' has 2 values; it needs 3"),
    ({"k_W": 1.0}, "ARNNController has no parameter(s) ['k_W']"),
])
def test_bad_values_are_refused_with_the_name_and_range(change, fragment):
    with pytest.raises(ParameterError) as info:
        ParameterSet.default("ARNNController").replace(**change)
    assert fragment in str(info.value)


def test_bad_dimensions_and_unknown_controller_are_refused():
    with pytest.raises(DimensionError, match="n = 0"):
        ParameterSet.default("ARNNController", n=0)
    with pytest.raises(DimensionError, match="m = 0"):
        ParameterSet.default("ARNNController", m=0)
    with pytest.raises(ParameterError, match="unknown controller 'LQR'"):
        parameter_values("LQR")


def test_xi_from_weight_bounds_is_equation_37():
    assert xi_from_weight_bounds([0.5, 0.5, 0.5, 0.5], [2.0, 0.0, 4.0, 1.0]) == pytest.approx(
        0.5 * (4 + 16 + 1) / 4)
    with pytest.raises(ParameterError):
        xi_from_weight_bounds([0.5] * 3, [1.0] * 3)


def test_every_parameter_is_documented():
    from pathlib import Path

    import controller

    page = Path(controller.__file__).resolve().parents[1] / "docs" / "paper.md"
    if not page.exists():
        pytest.skip(f"{page} is not there (an installed copy of the package without its docs)")
    text = page.read_text()
    text = text[text.index("## The ARNN law"):]
    for defs in TABLES.values():
        for d in defs:
            assert f"`{d.name}" in text, f"{d.name} missing from the controller sections of docs/paper.md"
