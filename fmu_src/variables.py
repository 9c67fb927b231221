"""The FMU variable table: one row per value reference, derived from a :class:`~fmu_src.spec.ModelSpec`.

This table is the single source of both the C value-reference table (``model_c.py``) and
``modelDescription.xml`` (``model_description.py``), so the two cannot disagree.

Value references, in this order (the order of :class:`~fmu_src.spec.ModelSpec`, then the two
groups the packager adds):

==========================  ===============  ====================================================
group                       causality        variability / initial
==========================  ===============  ====================================================
``spec.parameters``         parameter        fixed or tunable / exact
``spec.inputs``             input            continuous / (none: start is used)
``spec.outputs``            output or local  continuous / calculated (local if in local_outputs)
``spec.states``             local            continuous / calculated (x0(p) at initialisation)
``max_internal_step``       parameter        tunable / exact (runtime parameter, s, > 0)
``der(<state>)``            local            continuous / calculated, ``derivative`` = state
``integrator``              parameter        tunable / exact (runtime parameter, an Enumeration:
                                             ``rk4`` = 0, ``euler`` = 1)
==========================  ===============  ====================================================

The C table (``model_c.py``) adds one more row after these, the independent variable ``time``
(FMI 3.0 value reference of its own; FMI 2.0 has none).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from fmu_src.errors import SpecError
from fmu_src.spec import ModelSpec, Variable

#: Name of the runtime parameter every FMU gets: the largest internal step (s).
MAX_STEP_NAME = "max_internal_step"

#: Name of the runtime parameter every FMU gets: the rule of the internal steps.
INTEGRATOR_NAME = "integrator"

#: C enum names of the kinds in fmu_runtime.h.
KINDS = ("FMU_PARAMETER", "FMU_INPUT", "FMU_OUTPUT", "FMU_STATE", "FMU_MAX_STEP", "FMU_DERIVATIVE",
         "FMU_INTEGRATOR", "FMU_TIME")

#: The items of the integrator Enumeration: (name, value, description); the values are those
#: of FMU_INTEGRATOR_RK4 and FMU_INTEGRATOR_EULER in fmu_runtime.h.
INTEGRATOR_ITEMS = (
    ("rk4", 0, "classical RK4 (the default)"),
    ("euler", 1, "explicit Euler x + dt f(t, x, u, p)"),
)
#: Its type name in <TypeDefinitions>.
INTEGRATOR_TYPE = "Integrator"


@dataclass(frozen=True)
class FmuVariable:
    """One row of the table: an FMU ``ScalarVariable`` of type Real.

    ``kind`` is one of :data:`KINDS` without the ``FMU_`` prefix (lower case), ``index`` the
    position inside the model vector of that kind (p, u, y, x, xdot).
    """

    vr: int
    kind: str
    index: int
    variable: Variable
    causality: str
    variability: str
    initial: str | None
    derivative_of: int | None = None  # vr of the state this is the derivative of

    @property
    def name(self) -> str:
        """FMI name; ``der(<state>)`` for a state derivative."""
        if self.derivative_of is not None:
            return f"der({self.variable.name})"
        return self.variable.name


def _max_step_variable(spec: ModelSpec) -> Variable:
    reason = spec.max_internal_step_reason or "chosen by the model author"
    return Variable(
        name=MAX_STEP_NAME,
        start=spec.default_max_internal_step,
        unit="s",
        description=(
            "Largest internal step: each doStep of size h takes N = ceil(h / max_internal_step) "
            f"equal steps of h / N (RK4, or explicit Euler if integrator = euler). Default: {reason}"
        ),
        lower=0.0,
        lower_strict=True,
        variability="tunable",
    )


def _integrator_variable() -> Variable:
    return Variable(
        name=INTEGRATOR_NAME,
        start=0.0,
        description=(
            "Rule of the internal steps of a doStep: rk4 = classical RK4 (default), euler = "
            "explicit Euler x + dt f(t, x, u, p), the sampled-data update most discrete "
            "implementations of an adaptation law use"
        ),
        lower=0.0,
        upper=1.0,
        variability="tunable",
        type="Enumeration",
        items=INTEGRATOR_ITEMS,
        type_name=INTEGRATOR_TYPE,
    )


def derivative_unit(unit: str) -> str:
    """Unit of the time derivative of a quantity in ``unit`` (Modelica unit syntax):
    ``"m"`` → ``"m/s"``, ``"m/s"`` → ``"m/s2"``, ``"kg/m3"`` → ``"kg/(m3.s)"``."""
    if unit in ("", "1"):
        return "1/s"
    num, slash, den = unit.partition("/")
    if not slash:
        return f"{unit}/s"
    m = re.fullmatch(r"s([0-9]*)", den)
    if m:
        return f"{num}/s{int(m.group(1) or 1) + 1}"
    return f"{num}/({den.strip('()')}.s)"


def _derivative_variable(state: Variable) -> Variable:
    dunit = derivative_unit(state.unit)
    # named like the state; FmuVariable.name turns it into der(<state>)
    return Variable(
        name=state.name,
        unit=dunit,
        description=f"Time derivative of {state.name}: f(t, x, u, p) at the communication point",
        variability="continuous",
    )


def variable_table(spec: ModelSpec) -> tuple[FmuVariable, ...]:
    """Assign value references to every variable of ``spec`` plus the packager's additions.

    Raises
    ------
    SpecError
        If a spec variable is called ``max_internal_step``, ``integrator`` or ``der(...)``
        (reserved names).
    """
    rows: list[FmuVariable] = []
    for v in (*spec.parameters, *spec.inputs, *spec.outputs, *spec.states):
        if v.name in (MAX_STEP_NAME, INTEGRATOR_NAME) or v.name.startswith("der("):
            raise SpecError(
                f"{spec.model_identifier}: variable name {v.name!r} is reserved by the packager; "
                "rename it"
            )

    def add(kind: str, index: int, v: Variable, causality: str, variability: str,
            initial: str | None, derivative_of: int | None = None) -> None:
        rows.append(FmuVariable(len(rows), kind, index, v, causality, variability, initial,
                                derivative_of))

    for i, v in enumerate(spec.parameters):
        if v.variability not in ("fixed", "tunable"):
            raise SpecError(
                f"{spec.model_identifier}: parameter {v.name!r} has variability "
                f"{v.variability!r}; a parameter is 'fixed' or 'tunable'"
            )
        add("parameter", i, v, "parameter", v.variability, "exact")
    for i, v in enumerate(spec.inputs):
        add("input", i, v, "input", "continuous", None)
    for i, v in enumerate(spec.outputs):
        causality = "local" if v.name in spec.local_outputs else "output"
        add("output", i, v, causality, "continuous", "calculated")
    state_vr = []
    for i, v in enumerate(spec.states):
        state_vr.append(len(rows))
        add("state", i, v, "local", "continuous", "calculated")
    add("max_step", 0, _max_step_variable(spec), "parameter", "tunable", "exact")
    for i, v in enumerate(spec.states):
        add("derivative", i, _derivative_variable(v), "local", "continuous", "calculated",
            derivative_of=state_vr[i])
    add("integrator", 0, _integrator_variable(), "parameter", "tunable", "exact")
    return tuple(rows)
