"""FMI 3.0 FMUs (Co-Simulation and, for a model with states, Model Exchange) from the same
:class:`~fmu_src.spec.ModelSpec` and runtime.

What an FMI 3.0 FMU of this packager is (``build_fmu(spec, out_dir, fmi_version=3)``):

* the same runtime (``c/fmu_runtime.[ch]``), the same CasADi functions and the same
  ``<id>_model.c`` as the FMI 2.0 FMU; the FMI 3.0 entry points are ``c/fmi3_functions.c``
  (instead of ``c/fmi2_functions.c``), so both FMUs compute the same values bit for bit;
* **array variables**: the scalars of the runtime table that share a name (``q[1]``, ``q[2]``,
  ``q[3]``; ``W_M[1,1,1]`` .. ``W_M[3,3,5]``) become one ``<Float64>`` array with ``<Dimension>``
  elements, in row-major order (the order of the table).  An extent equal to the number of
  joints refers to the structural parameter ``n`` (an ``<UInt64>`` with ``name="n"``,
  ``causality="structuralParameter"``, ``variability="fixed"``, value reference 0, fixed at build
  time: the binary accepts only its built value); other extents are fixed (``start``).  Attributes
  the elements share (unit, min, max) are stated on the array; when the elements differ in unit
  or range (the plant's state ``x``: angles and rates), the array states none and its description
  gives each element's unit and range;
* **discrete types**: a Boolean parameter is a ``<Boolean>``, the runtime parameter
  ``integrator`` an ``<Enumeration>`` of the ``<EnumerationType>`` ``Integrator`` (read and
  written with ``fmi3GetInt64`` / ``fmi3SetInt64``);
* capability flags: Co-Simulation without event mode, early return, intermediate update or
  clocks, fixed-step with variable communication step; Model Exchange for a model with states
  (its switching points' event indicators the array variable ``event_indicator``, declared in
  ``<EventIndicator>``); FMU state get/set/serialize,
  ``providesDirectionalDerivatives`` (CasADi forward mode, as FMI 2.0) and
  ``providesAdjointDerivatives`` (CasADi reverse mode: ``J^T v`` of the outputs and the state
  derivatives with respect to the states, inputs and parameters, generated into
  ``<id>_adjoint_casadi.c``);
* ``sources/buildDescription.xml`` lists the compilation units, so a tool can rebuild the binary.

Value references: 0 is ``n``; the arrays get 1, 2, ... in the order of the runtime table
(:func:`fmi3_arrays`), the independent variable ``time`` the next one (readable with
``fmi3GetFloat64``, FMI 3.0 section 2.4.7.4), then ``event_indicator`` (a model with switching
points); the C table ``FMU3_MODEL.spans`` of ``<id>_fmi3.c`` maps each to its rows.
"""

from __future__ import annotations

import itertools
import json
import platform as _platform
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi
import numpy as np

from fmu_src import codegen
from fmu_src.codegen import Generated
from fmu_src.errors import SpecError
from fmu_src.model_description import declaration_lines, opening_lines
from fmu_src.spec import ModelSpec
from fmu_src.variables import FmuVariable

#: The runtime files an FMI 3.0 FMU adds to or uses instead of the FMI 2.0 ones.
FMI3_RUNTIME_FILES = ("fmu_runtime.h", "fmu_entries.h", "fmu_runtime.c", "fmu_state.c",
                      "fmu_operations.c", "fmu_fmi3.h", "fmi3_functions.c")
#: The FMI 3.0 headers a build needs (from fmpy's ``c-code``).
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
#: Name and value reference of the structural parameter.
N_NAME, N_VR = "n", 0

#: The FMI 3.0 variable of the event indicators (the runtime's rows after the time row).
INDICATOR_NAME = "event_indicator"
INDICATOR_DESCRIPTION = ("Event indicators of the switching points (Model Exchange): the argument "
                         "z of each sign(z) of the model (the plant: each joint velocity qd of the "
                         "Coulomb friction) plus its mode times a hysteresis of 5e-9 of its nominal, "
                         "or 1 - |s| while that point sticks")


def time_vr(arrays: tuple) -> int:
    """The value reference of ``time``: after the arrays."""
    return len(arrays) + 1


_SUBSCRIPT = re.compile(r"^(?P<base>[^\[]+)(\[(?P<idx>[0-9]+(,[0-9]+)*)\])?$")


@dataclass(frozen=True)
class Fmi3Array:
    """One FMI 3.0 Float64 variable: the rows ``first`` to ``first + len(rows) - 1`` of the table."""

    vr: int
    name: str
    rows: tuple[FmuVariable, ...]
    dims: tuple[int, ...]   # () for a scalar

    @property
    def first(self) -> int:
        return self.rows[0].vr

    @property
    def kind(self) -> str:
        return self.rows[0].kind


def _split(row: FmuVariable) -> tuple[str, tuple[int, ...]]:
    m = _SUBSCRIPT.match(row.variable.name)
    base = m.group("base") if m else row.variable.name
    idx = tuple(int(i) for i in m.group("idx").split(",")) if m and m.group("idx") else ()
    if row.derivative_of is not None:
        base = f"der({base})"
    return base, idx


def n_joints(spec: ModelSpec) -> int | None:
    """The number of joints: the length of the spec's ``q`` (an output of the plant, an input of
    the controllers); ``None`` for a model without joint angles, whose FMI 3.0 FMU then has no
    structural parameter (its arrays have fixed sizes).

    Raises
    ------
    fmu_src.errors.SpecError
        The spec has a variable named ``n`` (the structural parameter's name).
    """
    names = [v.name for v in (*spec.inputs, *spec.outputs)]
    n = sum(1 for name in names if re.fullmatch(r"q\[[0-9]+\]", name))
    if any(v.name == N_NAME for v in (*spec.parameters, *spec.inputs, *spec.outputs, *spec.states)):
        raise SpecError(f"{spec.model_identifier}: variable name 'n' is reserved for the FMI 3.0 "
                        "structural parameter; rename it")
    return n or None


def fmi3_arrays(table: tuple[FmuVariable, ...]) -> tuple[Fmi3Array, ...]:
    """Group the table's rows into FMI 3.0 variables (value references from 1, table order).

    Rows of one name must be consecutive, of one kind, causality and variability, and their
    subscripts the full row-major index set ``[1..d1] x [1..d2] ...``; otherwise
    :class:`fmu_src.errors.SpecError`.
    """
    groups: list[tuple[str, list[FmuVariable], list[tuple[int, ...]]]] = []
    for row in table:
        base, idx = _split(row)
        if groups and groups[-1][0] == base and idx:
            groups[-1][1].append(row)
            groups[-1][2].append(idx)
        else:
            groups.append((base, [row], [idx]))
    names = [g[0] for g in groups]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise SpecError(f"the elements of {dupes} are not consecutive in the variable table; an FMI "
                        "3.0 array needs them together")
    arrays = []
    for k, (base, rows, idxs) in enumerate(groups):
        if idxs[0] == ():
            dims: tuple[int, ...] = ()
            if len(rows) != 1:
                raise SpecError(f"variable {base!r} appears more than once")
        else:
            dims = tuple(max(i[d] for i in idxs) for d in range(len(idxs[0])))
            expected = list(itertools.product(*[range(1, d + 1) for d in dims]))
            if idxs != expected:
                raise SpecError(f"the elements of {base!r} are not the row-major index set of "
                                f"dimensions {dims}; an FMI 3.0 array needs them in that order")
        for attr in ("kind", "causality", "variability", "initial"):
            if len({getattr(r, attr) for r in rows}) != 1 or len({r.variable.type for r in rows}) != 1:
                raise SpecError(f"the elements of {base!r} differ in {attr}; an FMI 3.0 array "
                                "needs one")
        arrays.append(Fmi3Array(vr=k + 1, name=base, rows=tuple(rows), dims=dims))
    return tuple(arrays)


def _g(value: float) -> str:
    return repr(float(value))


def _common(rows, get):
    values = {get(r) for r in rows}
    return values.pop() if len(values) == 1 else None


def _description(a: Fmi3Array, unit: str | None, ranged: bool) -> str:
    descs = [r.variable.description for r in a.rows]
    if len(a.rows) == 1 or (len(set(descs)) == 1 and unit is not None and ranged):
        return descs[0]
    parts = []
    for r in a.rows:
        _, idx = _split(r)
        extra = []
        if unit is None and r.variable.unit:
            extra.append(r.variable.unit)
        if not ranged and (r.variable.lower is not None or r.variable.upper is not None):
            extra.append(r.variable.range_text())
        tail = f" ({', '.join(extra)})" if extra else ""
        parts.append(f"[{','.join(map(str, idx))}] {r.variable.description}{tail}")
    if len(set(descs)) == 1 and not any("(" in p for p in parts):
        return descs[0]
    return "; ".join(parts)


def _variable(a: Fmi3Array, arrays_by_first: dict[int, Fmi3Array], n: int) -> str:
    """The ``<Float64>``, ``<Boolean>`` or ``<Enumeration>`` element of one array variable."""
    rows = a.rows
    r0 = rows[0]
    v0 = r0.variable
    tag = {"Real": "Float64", "Integer": "Int64"}.get(v0.type, v0.type)
    unit = _common(rows, lambda r: r.variable.unit)
    ranged = _common(rows, lambda r: (r.variable.lower, r.variable.upper, r.variable.lower_strict)) is not None
    attrs = [f"name={quoteattr(a.name)}", f'valueReference="{a.vr}"']
    desc = _description(a, unit, ranged)
    if desc:
        attrs.append(f"description={quoteattr(desc)}")
    attrs += [f'causality="{r0.causality}"', f'variability="{r0.variability}"']
    if r0.initial is not None:
        attrs.append(f'initial="{r0.initial}"')
    if v0.type == "Enumeration":
        attrs.append(f"declaredType={quoteattr(v0.type_name)}")
    if unit and tag == "Float64":
        attrs.append(f"unit={quoteattr(unit)}")
    if r0.kind in ("parameter", "input", "max_step", "integrator"):
        if tag == "Float64" and ranged and v0.lower is not None:
            attrs.append(f'min="{_g(v0.lower)}"')
        if tag == "Float64" and ranged and v0.upper is not None:
            attrs.append(f'max="{_g(v0.upper)}"')
        if tag == "Boolean":
            start = " ".join("true" if r.variable.start else "false" for r in rows)
        elif tag in ("Enumeration", "Int64"):
            start = " ".join(str(int(r.variable.start)) for r in rows)
        else:
            start = " ".join(_g(r.variable.start) for r in rows)
        attrs.append(f'start="{start}"')
    if r0.kind == "state":
        nominals = {r.variable.nominal for r in rows}
        if nominals != {None}:
            attrs.append(f'nominal="{" ".join(_g(r.variable.nominal or 1.0) for r in rows)}"')
    if r0.derivative_of is not None:
        attrs.append(f'derivative="{arrays_by_first[r0.derivative_of].vr}"')
    dims = [f'      <Dimension valueReference="{N_VR}"/>' if d == n else f'      <Dimension start="{d}"/>'
            for d in a.dims]
    if not dims:
        return f"    <{tag} {' '.join(attrs)}/>"
    return "\n".join([f"    <{tag} {' '.join(attrs)}>", *dims, f"    </{tag}>"])


def _structure(table: tuple[FmuVariable, ...], arrays: tuple[Fmi3Array, ...],
               generated: Generated) -> tuple[list[tuple[str, int, set[int]]], list[tuple[int, set[int]]]]:
    """The ``<ModelStructure>`` entries: ``(tag, vr, dependencies)`` of the outputs and the state
    derivatives, and ``(vr, dependencies)`` of the initial unknowns, per array, from the sparsity
    patterns of ``g``, ``f`` and ``x0`` (an array depends on every array one of its rows depends on)."""
    of_row = {r.vr: a for a in arrays for r in a.rows}

    def deps(pattern: np.ndarray, rows: list[int], cols: list[FmuVariable]) -> set[int]:
        return {of_row[cols[j].vr].vr for i in rows for j in np.flatnonzero(pattern[i])}

    kind_rows = {k: [r for r in table if r.kind == k] for k in ("state", "input", "parameter")}
    up = kind_rows["input"] + kind_rows["parameter"]
    structure = []
    init = []
    for a in arrays:
        idx = [r.index for r in a.rows]
        if a.kind == "output":
            d = deps(generated.dgdx, idx, kind_rows["state"]) | deps(generated.dgdu, idx, kind_rows["input"])
            if a.rows[0].causality == "output":
                structure.append(("Output", a.vr, d))
                init.append((a.vr, deps(generated.init_g_up, idx, up)))
        elif a.kind == "derivative":
            d = deps(generated.dfdx, idx, kind_rows["state"]) | deps(generated.dfdu, idx, kind_rows["input"])
            structure.append(("ContinuousStateDerivative", a.vr, d))
            init.append((a.vr, deps(generated.init_f_up, idx, up)))
        elif a.kind == "state":
            init.append((a.vr, deps(generated.init_x_up, idx, up)))
    return structure, init


def _interface_lines(mid: str, generated: Generated) -> list[str]:
    """``<ModelExchange>`` (a model with states) and ``<CoSimulation>`` with their capability flags."""
    common = ['    needsExecutionTool="false"',
              '    canBeInstantiatedOnlyOncePerProcess="false"',
              '    canGetAndSetFMUState="true"',
              '    canSerializeFMUState="true"',
              '    providesDirectionalDerivatives="true"',
              '    providesAdjointDerivatives="true"',
              '    providesPerElementDependencies="false"']
    lines = []
    if generated.model_exchange:
        lines += ["  <ModelExchange", f"    modelIdentifier={quoteattr(mid)}", *common,
                  '    needsCompletedIntegratorStep="false"',
                  '    providesEvaluateDiscreteStates="false"/>']
    lines += [
        "  <CoSimulation",
        f"    modelIdentifier={quoteattr(mid)}",
        *common,
        '    canHandleVariableCommunicationStepSize="true"',
        '    maxOutputDerivativeOrder="0"',
        '    providesIntermediateUpdate="false"',
        '    mightReturnEarlyFromDoStep="false"',
        '    canReturnEarlyAfterIntermediateUpdate="false"',
        '    hasEventMode="false"',
        '    providesEvaluateDiscreteStates="false"/>',
    ]
    return lines


def _variable_lines(arrays: tuple[Fmi3Array, ...], generated: Generated, n: int | None) -> list[str]:
    """The elements of ``<ModelVariables>``: the structural parameter ``n`` (an arm's FMU), the
    independent variable ``time``, the arrays, and ``event_indicator`` (switching points)."""
    by_first = {a.first: a for a in arrays}
    lines = []
    if n is not None:
        lines.append(f'    <UInt64 name="{N_NAME}" valueReference="{N_VR}" description="number of joints '
                     f'of the arm (the length of q, qd, tau); fixed at build time: the binary accepts '
                     f'only {n}" causality="structuralParameter" variability="fixed" start="{n}"/>')
    lines.append(f'    <Float64 name="time" valueReference="{time_vr(arrays)}" description="simulation '
                 'time" causality="independent" variability="continuous" unit="s"/>')
    lines += [_variable(a, by_first, n) for a in arrays]
    if generated.n_z > 0:
        lines += [f'    <Float64 name="{INDICATOR_NAME}" valueReference="{time_vr(arrays) + 1}" description='
                  f'"{INDICATOR_DESCRIPTION}" causality="local" variability="continuous">',
                  f'      <Dimension start="{generated.n_z}"/>', "    </Float64>"]
    return lines


def model_description_xml(spec: ModelSpec, table: tuple[FmuVariable, ...], generated: Generated,
                          token: str, generation_tool: str, generation_date: str) -> str:
    """The text of an FMI 3.0 ``modelDescription.xml`` (module docstring)."""
    n = n_joints(spec)
    arrays = fmi3_arrays(table)
    structure, init = _structure(table, arrays, generated)

    def unknown(tag: str, vr: int, d: set[int]) -> str:
        return f'    <{tag} valueReference="{vr}" dependencies="{" ".join(map(str, sorted(d)))}"/>'

    parts = opening_lines(spec, "3.0", f"instantiationToken={quoteattr(token)}", generation_tool,
                          generation_date)
    parts += _interface_lines(spec.model_identifier, generated)
    parts += declaration_lines(spec, table, 3)
    parts.append("  <ModelVariables>")
    parts += _variable_lines(arrays, generated, n)
    parts.append("  </ModelVariables>")
    parts.append("  <ModelStructure>")
    parts += [unknown(tag, vr, d) for tag, vr, d in structure if tag == "Output"]
    parts += [unknown(tag, vr, d) for tag, vr, d in structure if tag == "ContinuousStateDerivative"]
    parts += [unknown("InitialUnknown", vr, d) for vr, d in sorted(init)]
    if generated.n_z > 0:
        parts.append(f'    <EventIndicator valueReference="{time_vr(arrays) + 1}"/>')
    parts.append("  </ModelStructure>")
    parts.append("</fmiModelDescription>")
    return "\n".join(parts) + "\n"


def build_description_xml(spec: ModelSpec, units: list[str]) -> str:
    """``sources/buildDescription.xml``: the compilation units of the binary (FMI 3.0, 2.4.9)."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f"  <BuildConfiguration modelIdentifier={quoteattr(spec.model_identifier)}>",
        '    <SourceFileSet language="C99">',
        *[f"      <SourceFile name={quoteattr(u)}/>" for u in units],
        "    </SourceFileSet>",
        "  </BuildConfiguration>",
        "</fmiBuildDescription>",
    ]
    return "\n".join(lines) + "\n"


def adjoint_function(spec: ModelSpec) -> casadi.Function:
    """``<id>_adj(t, x, u, p, wxdot, wy) -> (ax, au, ap)``: the vector-Jacobian product
    ``[ax; au; ap] = J_f^T wxdot + J_g^T wy`` of ``xdot = f(t, x, u, p)`` and ``y = g(t, x, u, p)``
    with respect to ``z = [x; u; p]`` (``casadi.jtimes(..., True)``, reverse mode)."""
    ode = codegen._expanded(spec.ode)
    out = codegen._expanded(spec.output)
    sym = casadi.SX if (ode.is_a("SXFunction") and out.is_a("SXFunction")) else casadi.MX
    nx, nu, np_ = spec.ode.size1_in(1), spec.ode.size1_in(2), spec.ode.size1_in(3)
    ny = spec.output.size1_out(0)
    t, x, u, p = sym.sym("t"), sym.sym("x", nx), sym.sym("u", nu), sym.sym("p", np_)
    wxdot, wy = sym.sym("wxdot", nx), sym.sym("wy", ny)
    e = casadi.vertcat(ode(t, x, u, p), out(t, x, u, p))
    z = casadi.vertcat(x, u, p)
    a = casadi.densify(casadi.jtimes(e, z, casadi.vertcat(wxdot, wy), True))
    return casadi.Function(f"{spec.model_identifier}_adj", [t, x, u, p, wxdot, wy],
                           [a[:nx], a[nx:nx + nu], a[nx + nu:]],
                           ["t", "x", "u", "p", "wxdot", "wy"], ["ax", "au", "ap"])


_GLUE = """\
/*
 * {mid}_fmi3.c -- generated by fmu_src/fmi3.py; do not edit.
 *
 * The FMI 3.0 array table of {mid} (the same as modelDescription.xml) and the glue to the
 * CasADi reverse-mode function in {mid}_adjoint_casadi.c.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_fmi3.h"

#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#include "{mid}_adjoint_casadi.c"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#pragma GCC visibility pop
#endif

/* FMI 3.0 value reference -> rows of the runtime table: n (no rows), the arrays, time, the
   event indicators */
static const fmu_span SPANS[{n_spans}] = {{
{rows}
}};

static int model_adjoint(double t, const double *x, const double *u, const double *p,
                         const double *wxdot, const double *wy, double *ax, double *au,
                         double *ap, const fmu_work *work)
{{
    work->arg[0] = &t; work->arg[1] = x; work->arg[2] = u; work->arg[3] = p;
    work->arg[4] = wxdot; work->arg[5] = wy;
    work->res[0] = ax; work->res[1] = au; work->res[2] = ap;
    return {f_adj}(work->arg, work->res, work->iw, work->w, 0);
}}

const fmu3_model FMU3_MODEL = {{
    {n_spans},
    SPANS,
    {n}ULL,
    {{{sz_arg}, {sz_res}, {sz_iw}, {sz_w}}},
    model_adjoint
}};
"""


def spans_table(table: tuple[FmuVariable, ...], n_z: int, has_n: bool = True
                ) -> list[tuple[int, int, str | None, str]]:
    """``(first row, count, name, comment)`` per FMI 3.0 value reference: ``n`` (no rows), the
    arrays (the name of an array, ``None`` for a scalar, whose row has the name), ``time`` (the
    row after the table) and, with switching points, ``event_indicator``."""
    arrays = fmi3_arrays(table)
    out = [(0, 0, "UInt64 structural parameter n", "n") if has_n else (0, 0, None, "no variable")]
    out += [(a.first, len(a.rows), a.name if a.dims else None, a.name) for a in arrays]
    out.append((len(table), 1, None, "time"))
    if n_z > 0:
        out.append((len(table) + 1, n_z, INDICATOR_NAME, INDICATOR_NAME))
    return out


def write_fmi3_sources(spec: ModelSpec, table: tuple[FmuVariable, ...], generated: Generated,
                       src: Path) -> list[str]:
    """Write ``<id>_adjoint_casadi.c`` and ``<id>_fmi3.c`` into ``src``; return the new
    compilation unit(s)."""
    mid = spec.model_identifier
    adj = adjoint_function(spec)
    cg = casadi.CodeGenerator(f"{mid}_adjoint_casadi.c", {
        "prefix": f"{mid}_adj_", "with_header": False, "with_export": False,
        "casadi_int": "long long int", "casadi_real": "double"})
    cg.add(adj)
    (src / f"{mid}_adjoint_casadi.c").write_text(codegen._unguard(cg.dump()))
    spans = spans_table(table, generated.n_z, n_joints(spec) is not None)
    rows = "\n".join(
        f"    /* vr {vr}: {comment} */ {{{first}u, {count}u, "
        f"{'NULL' if name is None else json.dumps(name)}}},"
        for vr, (first, count, name, comment) in enumerate(spans))
    glue = _GLUE.format(mid=mid, n_spans=len(spans), rows=rows, f_adj=adj.name(),
                        n=n_joints(spec) or 0, sz_arg=max(adj.sz_arg(), 6), sz_res=max(adj.sz_res(), 3),
                        sz_iw=adj.sz_iw(), sz_w=adj.sz_w())
    (src / f"{mid}_fmi3.c").write_text(glue)
    return [f"{mid}_fmi3.c"]


def platform_folder() -> str:
    """FMI 3.0 platform tuple of this machine (``x86_64-linux``)."""
    machine = {"AMD64": "x86_64", "arm64": "aarch64"}.get(_platform.machine(), _platform.machine())
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform, sys.platform)
    return f"{machine}-{system}"

