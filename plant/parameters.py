"""Modelica-style parameter declarations: name, value, unit, description, accepted range.

A :class:`Parameter` is the plant's equivalent of a Modelica declaration
``parameter Real m(unit="kg", min=0) = 4.5 "mass of link 1"``.  The same
table feeds the Modelica writer (:mod:`plant.modelica`) and the FMU variable
table (:mod:`plant.fmu_spec`), so the three views of a parameter cannot
disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant.errors import ParameterError


@dataclass(frozen=True)
class Parameter:
    """One scalar parameter.

    Parameters
    ----------
    name
        Structured name, ``"m[1]"``, ``"g"``, as used in the FMU and in Modelica.
    value
        Value in SI units.
    unit
        SI unit in FMI/Modelica notation (``"kg"``, ``"N.m"``, ``"kg.m2"``), ``""``
        when dimensionless.
    description
        One sentence saying what the parameter is.
    lower, upper
        Accepted range; ``None`` means unbounded.  ``lower_strict`` makes
        ``lower`` exclusive.
    """

    name: str
    value: float
    unit: str
    description: str
    lower: float | None = None
    upper: float | None = None
    lower_strict: bool = False

    def __post_init__(self) -> None:
        check_value(self.name, self.value, self.lower, self.upper, self.lower_strict)

    def range_text(self) -> str:
        """The accepted range in words (``"> 0"``, ``">= 0"``, ``"finite"``)."""
        return range_text(self.lower, self.upper, self.lower_strict)


def range_text(lower: float | None, upper: float | None, lower_strict: bool = False) -> str:
    """Describe the range ``[lower, upper]`` for an error message."""
    if lower is None and upper is None:
        return "a finite real number"
    if upper is None:
        return f"a finite real number {'>' if lower_strict else '>='} {lower:g}"
    if lower is None:
        return f"a finite real number <= {upper:g}"
    return f"a real number in {'(' if lower_strict else '['}{lower:g}, {upper:g}]"


def check_value(
    name: str,
    value: object,
    lower: float | None = None,
    upper: float | None = None,
    lower_strict: bool = False,
) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterError` naming ``name`` and its range."""
    accepted = range_text(lower, upper, lower_strict)
    if isinstance(value, bool):
        raise ParameterError(f"parameter {name!r} = {value!r} is a bool; it must be {accepted}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(
            f"parameter {name!r} = {value!r} is not a number; it must be {accepted}"
        ) from None
    if not math.isfinite(x):
        raise ParameterError(f"parameter {name!r} = {x!r} is not finite; it must be {accepted}")
    if lower is not None and (x < lower or (lower_strict and x == lower)):
        raise ParameterError(f"parameter {name!r} = {x:g} is out of range; it must be {accepted}")
    if upper is not None and x > upper:
        raise ParameterError(f"parameter {name!r} = {x:g} is out of range; it must be {accepted}")
    return x


@dataclass(frozen=True)
class Signal:
    """One scalar state, input or output, declared Modelica-style.

    Parameters
    ----------
    name
        Structured name (``"q[1]"``, ``"tau[2]"``).
    causality
        ``"input"`` or ``"output"``.
    unit, description
        As for :class:`Parameter`.
    start
        Start value: the initial state for states (taken from the parameter
        named in ``start_parameter``), ``0`` for inputs.
    is_state
        Whether the signal is a state (``der(name)`` appears in the model).
    start_parameter
        Name of the parameter that holds the start value (``"q0[1]"``), or ``""``.
    """

    name: str
    causality: str
    unit: str
    description: str
    start: float | None = None
    is_state: bool = False
    start_parameter: str = ""
