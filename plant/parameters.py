"""The plant's declarations beside its parameters: signals, and the range check for plant data.

A parameter of the plant is declared once as the project's one parameter-definition type,
:class:`fmu_src.parameters.ParameterDef` (:data:`plant.arm.PARAMETER_KINDS`); an arm's values
make :class:`fmu_src.spec.Variable` objects of them (:meth:`plant.arm.Manipulator.parameters`),
which feed the Modelica writer (:mod:`plant.modelica`) and the FMU variable table
(:mod:`plant.fmu_spec`), so the views of a parameter cannot disagree.  A :class:`Signal` declares
a state, input or output the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fmu_src.ranges import Range
from plant.errors import ConfigurationError, ParameterError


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


def per_joint(name: str, value: float | Sequence[float], n: int, owner: str = "arm") -> tuple[object, ...]:
    """A per-joint value as ``n`` entries: one number applies to every joint, a sequence must have
    length ``n`` (else :class:`~plant.errors.ConfigurationError` naming ``name`` and the ``owner``'s n)."""
    if isinstance(value, (str, bytes)):
        raise ParameterError(f"parameter {name!r} = {value!r} must be a number or {n} numbers")
    if np.ndim(value) == 0:
        return (value,) * n
    seq = tuple(np.asarray(value, dtype=object).ravel())
    if len(seq) != n:
        raise ConfigurationError(
            f"parameter {name!r} has {len(seq)} entries but the {owner} has n = {n} joints; "
            f"give one number (used for every joint) or {n} numbers"
        )
    return seq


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
        As for a parameter (:class:`fmu_src.parameters.ParameterDef`).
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
