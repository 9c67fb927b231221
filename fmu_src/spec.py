"""What a model must provide to become an FMU: the variable table and the symbolic functions.

Every FMU this project builds hosts a *held-input ODE*

.. math::

    \\dot x = f(t, x, u, p), \\qquad y = g(t, x, u, p), \\qquad x(t_0) = x_0(p),

where ``u`` is held constant over each communication step.  A :class:`ModelSpec`
carries the three CasADi functions and one table of variables.  That one table is
the single source of truth: the packager derives from it both the C value
references and ``modelDescription.xml``, so the two cannot disagree.

Value references are assigned by the packager in table order:
parameters, then inputs, then outputs (the entries of ``y``), then states.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import casadi

from fmu_src.errors import SpecError
from fmu_src.ranges import Choice, Range

#: The FMI types of a variable; every value is held as a double by the runtime (a Boolean as 0
#: or 1, an Integer or Enumeration as an integral value).
TYPES = ("Real", "Integer", "Boolean", "Enumeration")

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?$")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable.

    Parameters
    ----------
    name
        Structured FMI name, for example ``"q[1]"``, ``"L1[2]"``, ``"W_norm_M"``.
    start
        Start value (SI units).  Required for parameters and inputs; for
        outputs and states it is informative only (the FMU computes them).
    unit
        SI unit string, ``""`` when dimensionless.
    description
        One sentence a user of another FMI tool can act on.
    lower, upper
        Accepted range.  ``lower_strict`` makes ``lower`` exclusive (for example
        a width that must be > 0); the FMU refuses values outside the range
        with ``fmi2Error`` and a message naming the variable and the range.
    variability
        For parameters: ``"fixed"`` (settable only before initialisation) or
        ``"tunable"``.  Inputs, outputs and states are ``"continuous"``.
    type
        ``"Real"`` (default), ``"Integer"``, ``"Boolean"`` (start 0 or 1) or ``"Enumeration"``
        (start an item value).  A discrete choice is never a Real: a tool then offers its
        values, not a slider.
    items
        An Enumeration's items ``(name, value, description)``, values consecutive integers.
    type_name
        An Enumeration's type name in ``<TypeDefinitions>`` (for example ``"Integrator"``).
    nominal
        A state's nominal value (its typical magnitude, Model Exchange solvers scale their
        tolerances by it); ``None``: 1.
    """

    name: str
    start: float | None = None
    unit: str = ""
    description: str = ""
    lower: float | None = None
    upper: float | None = None
    lower_strict: bool = False
    variability: str = "fixed"
    type: str = "Real"
    items: tuple[tuple[str, int, str], ...] = ()
    type_name: str = ""
    nominal: float | None = None

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise SpecError(
                f"variable name {self.name!r} is not a structured FMI name like 'q' or 'q[1]'"
            )
        if self.start is not None and not math.isfinite(self.start):
            raise SpecError(f"variable {self.name!r} has a non-finite start value {self.start!r}")
        if self.variability not in ("fixed", "tunable", "continuous"):
            raise SpecError(
                f"variable {self.name!r}: variability must be 'fixed', 'tunable' or "
                f"'continuous', not {self.variability!r}"
            )
        if self.type not in TYPES:
            raise SpecError(f"variable {self.name!r}: type must be one of {TYPES}, not {self.type!r}")
        if self.type == "Enumeration":
            values = sorted(v for _, v, _ in self.items)
            if not values or values != list(range(values[0], values[0] + len(values))) or not self.type_name:
                raise SpecError(f"variable {self.name!r}: an Enumeration needs a type_name and items "
                                "(name, value, description) with consecutive integer values")
        elif self.items:
            raise SpecError(f"variable {self.name!r}: only an Enumeration has items")
        if self.nominal is not None and not (math.isfinite(self.nominal) and self.nominal > 0):
            raise SpecError(f"variable {self.name!r}: the nominal value must be finite and > 0")

    @property
    def discrete(self) -> bool:
        """Whether the type is Boolean or Enumeration (the values are a choice)."""
        return self.type in ("Boolean", "Enumeration")

    def accepts(self, value: float) -> bool:
        """Whether ``value`` is finite and inside ``[lower, upper]`` (``lower`` exclusive if strict);
        of a discrete type, one of its values."""
        return self.range.accepts(value) and (self.type != "Integer" or float(value).is_integer())

    def range_text(self) -> str:
        """The accepted range in words, for error messages (e.g. ``"> 0"``, ``"in [0, 1]"``)."""
        return self.range.text()

    @property
    def range(self) -> Range | Choice:
        """The accepted values: a :class:`fmu_src.ranges.Range` of a Real or Integer, the
        :class:`fmu_src.ranges.Choice` of a Boolean or Enumeration."""
        if self.type == "Boolean":
            return Choice.of_boolean()
        if self.type == "Enumeration":
            return Choice(tuple((name, value) for name, value, _ in self.items))
        return Range(self.lower, self.upper, self.lower_strict)


@dataclass(frozen=True)
class ModelSpec:
    """A model ready for the packager.

    Parameters
    ----------
    model_identifier
        C identifier and FMU file name, for example ``"ManipulatorPlant"``.
        It also prefixes every generated C symbol, so two FMUs never clash.
    description
        The modelDescription ``description`` attribute.
    parameters, inputs, outputs, states
        The variable table.  ``len(parameters) == ode.size1_in(3)``,
        ``len(inputs) == ode.size1_in(2)``, ``len(states) == ode.size1_in(1)``,
        ``len(outputs) == output.size1_out(0)``.  States are exposed as local
        variables (readable, not settable); outputs with
        ``causality="local"`` listed in ``local_outputs`` are observables that
        are not connected to anything (for example ``qdd`` or ``W_norm_M``).
    ode
        ``casadi.Function`` ``(t, x, u, p) -> (xdot)`` with those names.
    output
        ``casadi.Function`` ``(t, x, u, p) -> (y)``.  An output that depends on
        ``u`` is direct feedthrough: the runtime evaluates ``y`` at the
        communication point from the inputs just set.
    initial_state
        ``casadi.Function`` ``(p) -> (x0)``, evaluated at
        ``fmi2ExitInitializationMode``.
    local_outputs
        Names of entries of ``outputs`` exposed with causality ``local``
        instead of ``output``.
    default_max_internal_step
        Default of the runtime parameter ``max_internal_step`` (s): a doStep of
        size ``h`` takes ``N = ceil(h / max_internal_step)`` equal internal
        steps of ``h / N``, classical RK4 by default or explicit Euler
        ``x + dt f(t, x, u, p)`` when the runtime parameter ``integrator``
        (which every FMU gets, see ``fmu_src.variables``) is set to 1.
    max_internal_step_reason
        Why that default: it goes into the parameter's description.
    default_step, default_stop_time
        The ``DefaultExperiment`` (s): a communication step and stop time at which the model's
        default closed loop runs as intended, for tools that honour it.
    """

    model_identifier: str
    description: str
    parameters: tuple[Variable, ...]
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    states: tuple[Variable, ...]
    ode: casadi.Function
    output: casadi.Function
    initial_state: casadi.Function
    local_outputs: frozenset[str] = field(default_factory=frozenset)
    default_max_internal_step: float = 1e-4
    max_internal_step_reason: str = ""
    default_step: float = 1e-3
    default_stop_time: float = 1.0

    def __post_init__(self) -> None:
        if not _IDENTIFIER.match(self.model_identifier):
            raise SpecError(
                f"model identifier {self.model_identifier!r} must be a C identifier"
            )
        names = [v.name for v in (*self.parameters, *self.inputs, *self.outputs, *self.states)]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise SpecError(f"{self.model_identifier}: duplicate variable names {dupes}")
        for fun, expected in (
            (self.ode, ["t", "x", "u", "p"]),
            (self.output, ["t", "x", "u", "p"]),
            (self.initial_state, ["p"]),
        ):
            if fun.name_in() != expected:
                raise SpecError(
                    f"{self.model_identifier}: function {fun.name()!r} must take inputs "
                    f"{expected}, it takes {fun.name_in()}"
                )
        checks = [
            ("states", len(self.states), self.ode.size1_in(1)),
            ("inputs", len(self.inputs), self.ode.size1_in(2)),
            ("parameters", len(self.parameters), self.ode.size1_in(3)),
            ("state derivatives", len(self.states), self.ode.size1_out(0)),
            ("outputs", len(self.outputs), self.output.size1_out(0)),
            ("initial states", len(self.states), self.initial_state.size1_out(0)),
        ]
        for what, declared, actual in checks:
            if declared != actual:
                raise SpecError(
                    f"{self.model_identifier}: {declared} {what} declared but the "
                    f"functions have {actual}"
                )
        for v in self.parameters:
            if v.start is None or not v.accepts(v.start):
                raise SpecError(
                    f"{self.model_identifier}: parameter {v.name!r} has start {v.start!r}, "
                    f"which is not {v.range_text()}"
                )
        unknown = set(self.local_outputs) - {v.name for v in self.outputs}
        if unknown:
            raise SpecError(f"{self.model_identifier}: local_outputs names unknown outputs {sorted(unknown)}")
        if not (self.default_max_internal_step > 0 and math.isfinite(self.default_max_internal_step)):
            raise SpecError(f"{self.model_identifier}: default_max_internal_step must be > 0")
        if not (self.default_step > 0 and math.isfinite(self.default_step)
                and math.isfinite(self.default_stop_time) and self.default_stop_time >= self.default_step):
            raise SpecError(f"{self.model_identifier}: the default experiment needs 0 < default_step <= "
                            f"default_stop_time, not {self.default_step!r}, {self.default_stop_time!r}")
