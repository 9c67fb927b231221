"""One number syntax: a parameter assignment (``-p``) and an experiment file accept the same numbers."""

from __future__ import annotations

import pytest

from cosim.errors import ParameterError
from cosim.experiments.experiment_file import ExperimentFileError, load
from cosim.experiments.number_syntax import is_decimal, parse_number

#: (``.5`` and ``5.`` are decimal numbers too, which ``-p`` reads; TOML itself refuses them)
ACCEPTED = ["15", "1.5", "-2e-3", "+3", "2.5E+2", "0.001"]
REFUSED = ["1_5", "0x10", "0o17", "0b101", "inf", "-inf", "nan", "1e", "1.2.3"]


@pytest.mark.parametrize("text", ACCEPTED)
def test_both_readers_accept_decimal_numbers(tmp_path, text):
    assert is_decimal(text)
    assert parse_number(text, "x") == float(text)
    path = tmp_path / "e.toml"
    path.write_text(f"h = {text}\n")
    # h must be > 0: a negative one is refused for its sign, not for its syntax
    if float(text) > 0:
        assert load(path).h == float(text)
    else:
        with pytest.raises(ExperimentFileError, match="> 0"):
            load(path)


@pytest.mark.parametrize("text", REFUSED)
def test_both_readers_refuse_other_numbers(tmp_path, text):
    assert not is_decimal(text)
    with pytest.raises(ParameterError, match="number"):
        parse_number(text, "x")
    path = tmp_path / "e.toml"
    path.write_text(f"h = {text}\n")
    # TOML reads some of these (1_5, 0x10, inf, nan) and refuses the others as not TOML
    with pytest.raises(ExperimentFileError, match="not a number as arnn-cosim reads them|not valid TOML"):
        load(path)
