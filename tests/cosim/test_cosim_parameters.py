"""The parameter vocabulary: one strict number parser, names expanded and checked, applied to loops."""

from __future__ import annotations

import pytest

from cosim.errors import ParameterError
from cosim.experiments.parameters import Assignment, Catalogue, parse, parse_all, parse_number, resolve
from cosim.experiments.scenarios import ARNN_DIST, PD_DIST
from fmu_src.ranges import Range


@pytest.mark.parametrize("text, value", [
    ("3.2", 3.2), ("-40", -40.0), ("+2.5E+2", 250.0), (".5", 0.5), ("5.", 5.0), (" 1e-3 ", 1e-3),
    ("0.000000000000000000000000000000000001", 1e-36),  # leading zeros are not significant digits
    ("1" * 25, float("1" * 25)),
])
def test_decimal_numbers_are_read_as_python_reads_them(text, value):
    assert parse_number(text, "x") == value


@pytest.mark.parametrize("text, why", [
    ("1_5", "is not a number; write decimal numbers"),  # float() reads 15
    ("0x10", "is not a number"),
    ("inf", "is not a finite number"), ("-Infinity", "is not a finite number"), ("nan", "is not a finite number"),
    ("1.5.2", "is not a number"), ("", "is not a number"), ("3,2", "is not a number"), ("½", "is not a number"),
    ("1e400", "beyond the range of a double"),
    ("1" * 401, "has 401 significant digits; a value has at most 25"),
])
def test_anything_else_is_refused_with_what_is_accepted(text, why):
    with pytest.raises(ParameterError, match=why):
        parse_number(text, "x")


def test_an_assignment_names_itself_and_the_accepted_forms():
    with pytest.raises(ParameterError) as e:
        parse("plant.m[3]=1_5")
    assert str(e.value) == ("parameter assignment 'plant.m[3]=1_5': '1_5' is not a number; write decimal "
                            "numbers such as 3.2, -40, 1e-3 or 2.5E+2 (no underscores, hex, inf or nan)")
    assert parse("controller.L2=40,60,60") == Assignment("controller", "L2", (40.0, 60.0, 60.0),
                                                         "controller.L2=40,60,60")
    with pytest.raises(ParameterError, match=r"'controller\.L2=40,0x3C': '0x3C' is not a number"):
        parse("controller.L2=40,0x3C")


def test_a_name_assigned_twice_is_refused():
    with pytest.raises(ParameterError, match=r"plant\.g is assigned twice \('plant\.g=9' and 'plant\.g=10'\)"):
        parse_all(["plant.g=9", "plant.g=10"])


def test_a_vector_base_name_expands_to_every_entry_or_one_per_entry():
    cat = Catalogue("Owner", {"L2[1]": Range(0.0), "L2[2]": Range(0.0), "g": Range()}, {"tau[1]": "output"})
    assert cat.expand(parse("c.L2=4")) == {"L2[1]": 4.0, "L2[2]": 4.0}
    assert cat.expand(parse("c.L2=4,5")) == {"L2[1]": 4.0, "L2[2]": 5.0}
    with pytest.raises(ParameterError, match="has 2 entries .*give 1 value .* or 2, not 3"):
        cat.expand(parse("c.L2=4,5,6"))
    with pytest.raises(ParameterError, match="'tau\\[1\\]' is an output of Owner, not a parameter"):
        cat.expand(parse("c.tau[1]=1"))
    with pytest.raises(ParameterError, match="out of range: it must be >= 0"):
        cat.expand(parse("c.L2[1]=-1"))


def test_assignments_apply_to_the_loops_that_take_them():
    """PD has no k_M: the ARNN loop takes it, the PD loop is named in a note; plant values go to both."""
    values, notes = resolve(parse_all(["controller.k_M=10", "plant.m[3]=3.2"]), [ARNN_DIST, PD_DIST])
    assert values[ARNN_DIST.key] == {"plant": {"m[3]": 3.2}, "controller": {"k_M": 10.0}}
    assert values[PD_DIST.key] == {"plant": {"m[3]": 3.2}, "controller": {}}
    assert notes == [f"note: controller.k_M=10 is not a parameter of PDController; runs {PD_DIST.key} keep "
                     "their value"]
    with pytest.raises(ParameterError, match="no selected run uses 'rbfnn'"):
        resolve(parse_all(["rbfnn.k_M=1"]), [ARNN_DIST, PD_DIST])
    with pytest.raises(ParameterError, match="unknown instance 'arm'"):
        resolve(parse_all(["arm.m[1]=1"]), [ARNN_DIST])
