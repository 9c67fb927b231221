"""Modelica-style parameter declarations: name, value, unit, description, accepted range.

A :class:`Parameter` is the plant's equivalent of a Modelica declaration
``parameter Real m(unit="kg", min=0) = 4.5 "mass of link 1"``.  The same
table feeds the Modelica writer (:mod:`plant.modelica`) and the FMU variable
table (:mod:`plant.fmu_spec`), so the three views of a parameter cannot
disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmu_src.ranges import Range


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
    variability
        ``"fixed"`` (set before the simulation starts) or ``"tunable"`` (a master may change it
        during a run: the FMU variability, a Modelica parameter without ``fixed = true``).
    """

    name: str
    value: float
    unit: str
    description: str
    lower: float | None = None
    upper: float | None = None
    lower_strict: bool = False
    variability: str = "fixed"

    def __post_init__(self) -> None:
        check_value(self.name, self.value, self.lower, self.upper, self.lower_strict)

    def range_text(self) -> str:
        """The accepted range in words (``"> 0"``, ``">= 0"``, ``"finite"``)."""
        return range_text(self.lower, self.upper, self.lower_strict)


def range_text(lower: float | None, upper: float | None, lower_strict: bool = False) -> str:
    """Describe the range ``[lower, upper]`` for an error message (:meth:`fmu_src.ranges.Range.text`)."""
    return Range(lower, upper, lower_strict).text()


def check_value(
    name: str,
    value: object,
    lower: float | None = None,
    upper: float | None = None,
    lower_strict: bool = False,
) -> float:
    """Return ``value`` as a float, or raise :class:`~fmu_src.errors.ParameterError` naming ``name`` and its range.

    The project's one range check, :meth:`fmu_src.ranges.Range.check`.
    """
    return Range(lower, upper, lower_strict).check(name, value)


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
