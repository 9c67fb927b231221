"""``modelDescription.xml`` (FMI 2.0 Co-Simulation and, for a model with states, Model Exchange)
from the variable table.

The same :func:`fmu_src.variables.variable_table` rows that give the C value references give the
``ModelVariables`` here (ScalarVariable index = value reference + 1), so the two cannot disagree.
``ModelStructure`` comes from the CasADi sparsity patterns (:mod:`fmu_src.codegen`):

* ``Outputs``: every causality="output" variable; ``dependencies`` = the inputs and the states
  (the states listed in ``Derivatives``) that ``y = g(t, x, u, p)`` structurally depends on.
* ``Derivatives``: ``der(x_i)`` with dependencies from the sparsity of ``f`` in ``x`` and ``u``.
* ``InitialUnknowns``: outputs, states and derivatives (all ``initial="calculated"``), with
  dependencies on the inputs and parameters through ``x = x0(p)``, sorted by index.

Variables of a discrete type are ``<Boolean>`` and ``<Enumeration>`` (with its ``SimpleType`` in
``<TypeDefinitions>``), read and written with ``fmi2GetBoolean`` / ``fmi2GetInteger``.  A model
with states is also a Model Exchange FMU (the same binary; ``numberOfEventIndicators`` its
switching points, :mod:`fmu_src.switching`), its states carry their ``nominal``.
"""

from __future__ import annotations

import re
from xml.sax.saxutils import quoteattr

import numpy as np

from fmu_src.codegen import Generated
from fmu_src.spec import ModelSpec
from fmu_src.variables import FmuVariable

#: Log categories, in the order of ``FMU_LOG_CATEGORY_NAMES`` in ``c/fmu_runtime.c``.
LOG_CATEGORIES = (
    ("logStatusError", "Errors: illegal call sequence, refused values, failed steps "
                       "(logged unless switched off with fmi2SetDebugLogging)"),
    ("logStatusWarning", "Warnings, for example an unsupported status kind"),
    ("logCalls", "Every FMI function call"),
    ("logStep", "Each doStep: time, step size, number, rule and size of the internal steps"),
    ("logEvents", "Model Exchange: each switching point whose mode an event changes"),
)

#: The capability flags both interfaces share (FMI 2.0 names).
_COMMON_FLAGS = (
    'needsExecutionTool="false"',
    'canBeInstantiatedOnlyOncePerProcess="false"',
    'canNotUseMemoryManagementFunctions="false"',
    'canGetAndSetFMUstate="true"',
    'canSerializeFMUstate="true"',
    'providesDirectionalDerivative="true"',
)

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_DERIVED = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Hz": {"s": -1},
    "g": {"kg": 1},  # with factor 1e-3, handled below
}
_FACTOR = re.compile(r"^([A-Za-z]+)(-?[0-9]+)?$")


def base_units(unit: str) -> tuple[dict[str, int], float] | None:
    """SI base-unit exponents of a Modelica unit string (``"kg.m2"``, ``"N.m"``, ``"m/s2"``,
    ``"1/s"``), with its factor; ``None`` when the string is not understood."""
    if unit in ("", "1"):
        return {}, 1.0
    num, _, den = unit.partition("/")
    if den.startswith("(") and den.endswith(")"):
        den = den[1:-1]
    exps: dict[str, int] = {}
    factor = 1.0
    for part, sign in ((num, 1), (den, -1)):
        if part in ("", "1"):
            if sign == 1 and part == "":
                return None
            continue
        for tok in part.replace("*", ".").split("."):
            m = _FACTOR.match(tok)
            if not m:
                return None
            name, power = m.group(1), int(m.group(2) or 1) * sign
            if name in _BASE:
                exps[name] = exps.get(name, 0) + power
            elif name in _DERIVED:
                for b, e in _DERIVED[name].items():
                    exps[b] = exps.get(b, 0) + e * power
                if name == "g":
                    factor *= 1e-3 ** power
            else:
                return None
    return {k: v for k, v in exps.items() if v != 0}, factor


def _unit_definitions(units: list[str]) -> str:
    lines = ["  <UnitDefinitions>"]
    for unit in units:
        parsed = base_units(unit)
        if parsed is None:
            lines.append(f"    <Unit name={quoteattr(unit)}/>")
            continue
        exps, factor = parsed
        attrs = "".join(f' {k}="{v}"' for k, v in exps.items())
        if factor != 1.0:
            attrs += f' factor="{factor!r}"'
        lines.append(f"    <Unit name={quoteattr(unit)}><BaseUnit{attrs}/></Unit>")
    lines.append("  </UnitDefinitions>")
    return "\n".join(lines)


def _g(value: float) -> str:
    return repr(float(value))


def _type_element(row: FmuVariable, index_of: dict[int, int]) -> str:
    """The type element of a ScalarVariable: ``<Real ...>``, ``<Boolean ...>``, ``<Enumeration ...>``."""
    v = row.variable
    settable = row.kind in ("parameter", "input", "max_step", "integrator")
    if v.type == "Boolean":
        return f'<Boolean start="{"true" if v.start else "false"}"/>'
    if v.type in ("Enumeration", "Integer"):
        declared = f' declaredType={quoteattr(v.type_name)}' if v.type == "Enumeration" else ""
        return f'<{v.type}{declared} start="{int(v.start)}"/>'
    real = []
    if v.unit:
        real.append(f"unit={quoteattr(v.unit)}")
    if settable:
        if v.lower is not None:
            real.append(f'min="{_g(v.lower)}"')
        if v.upper is not None:
            real.append(f'max="{_g(v.upper)}"')
        real.append(f'start="{_g(v.start)}"')
    if row.kind == "state" and v.nominal is not None:
        real.append(f'nominal="{_g(v.nominal)}"')
    if row.derivative_of is not None:
        real.append(f'derivative="{index_of[row.derivative_of]}"')
    return f"<Real{''.join(' ' + a for a in real)}/>"


def _scalar_variable(row: FmuVariable, index_of: dict[int, int]) -> str:
    v = row.variable
    attrs = [f"name={quoteattr(row.name)}", f'valueReference="{row.vr}"']
    if v.description:
        attrs.append(f"description={quoteattr(v.description)}")
    attrs.append(f'causality="{row.causality}"')
    attrs.append(f'variability="{row.variability}"')
    if row.initial is not None:
        attrs.append(f'initial="{row.initial}"')
    return (f"    <ScalarVariable {' '.join(attrs)}>\n"
            f"      {_type_element(row, index_of)}\n"
            f"    </ScalarVariable>")


def enumeration_types(table: tuple[FmuVariable, ...]) -> dict[str, tuple[tuple[str, int, str], ...]]:
    """The Enumeration types of the table: type name -> items (each declared once)."""
    out: dict[str, tuple[tuple[str, int, str], ...]] = {}
    for row in table:
        if row.variable.type == "Enumeration":
            out.setdefault(row.variable.type_name, row.variable.items)
    return out


def type_definitions(table: tuple[FmuVariable, ...], fmi_version: int = 2) -> list[str]:
    """``<TypeDefinitions>`` with each Enumeration type of the table: FMI 2.0 ``<SimpleType>``
    around ``<Enumeration>``, FMI 3.0 ``<EnumerationType>``; no lines without one."""
    types = enumeration_types(table)
    if not types:
        return []
    opening, closing = (["<SimpleType name={}>", "  <Enumeration>"], ["  </Enumeration>", "</SimpleType>"]) \
        if fmi_version == 2 else (["<EnumerationType name={}>"], ["</EnumerationType>"])
    item_indent = "  " * (len(opening) + 2)
    lines = ["  <TypeDefinitions>"]
    for name, items in types.items():
        lines += ["    " + opening[0].format(quoteattr(name)), *("    " + o for o in opening[1:])]
        lines += [f"{item_indent}<Item name={quoteattr(n)} value=\"{v}\" description={quoteattr(d)}/>"
                  for n, v, d in items]
        lines += ["    " + c for c in closing]
    lines.append("  </TypeDefinitions>")
    return lines


def _unknown(index: int, deps: list[int]) -> str:
    return f'      <Unknown index="{index}" dependencies="{" ".join(str(d) for d in sorted(deps))}"/>'


def opening_lines(spec: ModelSpec, fmi_version: str, identity: str, generation_tool: str,
                  generation_date: str, *extra: str) -> list[str]:
    """The XML declaration and the ``<fmiModelDescription ...>`` start tag, FMI 2.0 or 3.0.

    ``identity`` is the ``guid=`` (2.0) or ``instantiationToken=`` (3.0) attribute; ``extra``
    attributes follow ``variableNamingConvention``."""
    attrs = [f'fmiVersion="{fmi_version}"', f"modelName={quoteattr(spec.model_identifier)}", identity,
             f"description={quoteattr(spec.description)}", f"generationTool={quoteattr(generation_tool)}",
             f"generationDateAndTime={quoteattr(generation_date)}", 'variableNamingConvention="structured"',
             *extra]
    return ['<?xml version="1.0" encoding="UTF-8"?>', "<fmiModelDescription",
            *[f"  {a}" for a in attrs[:-1]], f"  {attrs[-1]}>"]


def declaration_lines(spec: ModelSpec, table: tuple[FmuVariable, ...], fmi_version: int) -> list[str]:
    """``<UnitDefinitions>`` (when a variable has a unit), ``<TypeDefinitions>`` (when one has an
    Enumeration type), ``<LogCategories>`` and ``<DefaultExperiment>``: the elements between the
    interfaces and ``<ModelVariables>``, the same in FMI 2.0 and 3.0 but for the function names
    the log categories mention."""
    units = sorted({row.variable.unit for row in table if row.variable.unit})
    lines = [_unit_definitions(units)] if units else []
    lines += type_definitions(table, fmi_version=fmi_version)
    lines.append("  <LogCategories>")
    lines += [f"    <Category name={quoteattr(n)} "
              f"description={quoteattr(d if fmi_version == 2 else d.replace('fmi2', 'fmi3'))}/>"
              for n, d in LOG_CATEGORIES]
    lines.append("  </LogCategories>")
    lines.append(f'  <DefaultExperiment startTime="0.0" stopTime="{spec.default_stop_time!r}" '
                 f'stepSize="{spec.default_step!r}"/>')
    return lines


def _structure(table: tuple[FmuVariable, ...], generated: Generated,
               index_of: dict[int, int]) -> tuple[list[str], list[str], list[str]]:
    """The ``<Unknown>`` lines of ``Outputs``, ``Derivatives`` and ``InitialUnknowns``, their
    dependencies from the sparsity patterns of ``g``, ``f`` and ``x0`` (module docstring)."""
    by_kind: dict[str, list[FmuVariable]] = {}
    for row in table:
        by_kind.setdefault(row.kind, []).append(row)
    inputs = by_kind.get("input", [])
    params = by_kind.get("parameter", [])
    states = by_kind.get("state", [])
    up_index = [index_of[r.vr] for r in inputs] + [index_of[r.vr] for r in params]

    def deps(pattern: np.ndarray, row: int, cols: list[int]) -> list[int]:
        return [cols[j] for j in np.flatnonzero(pattern[row])]

    x_idx = [index_of[r.vr] for r in states]
    u_idx = [index_of[r.vr] for r in inputs]
    out_lines, der_lines, init = [], [], []
    for r in by_kind.get("output", []):
        if r.causality == "output":
            d = deps(generated.dgdx, r.index, x_idx) + deps(generated.dgdu, r.index, u_idx)
            out_lines.append(_unknown(index_of[r.vr], d))
            init.append((index_of[r.vr], deps(generated.init_g_up, r.index, up_index)))
    for r in by_kind.get("derivative", []):
        d = deps(generated.dfdx, r.index, x_idx) + deps(generated.dfdu, r.index, u_idx)
        der_lines.append(_unknown(index_of[r.vr], d))
        init.append((index_of[r.vr], deps(generated.init_f_up, r.index, up_index)))
    for r in states:
        init.append((index_of[r.vr], deps(generated.init_x_up, r.index, up_index)))
    return out_lines, der_lines, [_unknown(i, d) for i, d in sorted(init)]


def _interface_lines(mid: str, generated: Generated, source_files: list[str]) -> list[str]:
    """``<ModelExchange>`` (a model with states) and ``<CoSimulation>``: the capability flags and
    the compilation units."""
    files = ["    <SourceFiles>", *[f"      <File name={quoteattr(f)}/>" for f in source_files],
             "    </SourceFiles>"]
    lines = []
    if generated.model_exchange:
        lines += ["  <ModelExchange", f"    modelIdentifier={quoteattr(mid)}",
                  '    completedIntegratorStepNotNeeded="true"',
                  *[f"    {flag}" for flag in _COMMON_FLAGS[:-1]], f"    {_COMMON_FLAGS[-1]}>",
                  *files, "  </ModelExchange>"]
    lines += [
        "  <CoSimulation",
        f"    modelIdentifier={quoteattr(mid)}",
        '    canHandleVariableCommunicationStepSize="true"',
        '    canInterpolateInputs="false"',
        '    maxOutputDerivativeOrder="0"',
        '    canRunAsynchronuously="false"',
        *[f"    {flag}" for flag in _COMMON_FLAGS[:-1]],
        f"    {_COMMON_FLAGS[-1]}>",
        *files,
        "  </CoSimulation>",
    ]
    return lines


def model_description_xml(spec: ModelSpec, table: tuple[FmuVariable, ...], generated: Generated,
                          guid: str, generation_tool: str, source_files: list[str],
                          generation_date: str) -> str:
    """The text of ``modelDescription.xml`` (FMI 2.0; module docstring)."""
    index_of = {row.vr: row.vr + 1 for row in table}
    out_lines, der_lines, init_lines = _structure(table, generated, index_of)
    parts = opening_lines(spec, "2.0", f"guid={quoteattr(guid)}", generation_tool, generation_date,
                          f'numberOfEventIndicators="{generated.n_z}"')
    parts += _interface_lines(spec.model_identifier, generated, source_files)
    parts += declaration_lines(spec, table, 2)
    parts.append("  <ModelVariables>")
    parts += [_scalar_variable(row, index_of) for row in table]
    parts.append("  </ModelVariables>")
    parts.append("  <ModelStructure>")
    if out_lines:
        parts += ["    <Outputs>", *out_lines, "    </Outputs>"]
    if der_lines:
        parts += ["    <Derivatives>", *der_lines, "    </Derivatives>"]
    if init_lines:
        parts += ["    <InitialUnknowns>", *init_lines, "    </InitialUnknowns>"]
    parts.append("  </ModelStructure>")
    parts.append("</fmiModelDescription>")
    return "\n".join(parts) + "\n"
