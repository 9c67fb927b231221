"""Declared connections between FMU instances, checked before anything runs.

A connection joins one FMU's output to another FMU's input, written
``"plant.q[1] -> controller.q[1]"`` (``instance.variable``).  The master
never guesses: :func:`check_connections` refuses, with a message naming the
offending item,

- an unknown instance or variable name (with the closest known names),
- a source that is not an output or a destination that is not an input,
- a type mismatch (and types other than Real, which the loop does not carry),
- a unit mismatch (both sides declare a unit and they differ),
- an input connected twice,
- an input left unconnected.

:func:`step_order` gives the order in which Gauss-Seidel visits the FMUs: an
FMU whose connected outputs depend directly on its inputs (direct
feedthrough, read from ``<ModelStructure>``) comes after the FMUs feeding
it, so for the plant (outputs ``q``, ``qd`` are states) and the controller
(``tau`` depends on ``q``, ``qd``) it is: plant, then controller.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import ConnectionConfigError


@dataclass(frozen=True)
class Connection:
    """Output ``src.src_var`` drives input ``dst.dst_var``."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    @classmethod
    def parse(cls, text: str) -> Connection:
        """Read ``"plant.q[1] -> controller.q[1]"``."""
        left, arrow, right = text.partition("->")
        if not arrow:
            raise ConnectionConfigError(
                f"connection {text!r} must read 'source_instance.output -> destination_instance.input'"
            )
        ends = []
        for side in (left.strip(), right.strip()):
            inst, dot, var = side.partition(".")
            if not dot or not inst or not var:
                raise ConnectionConfigError(
                    f"connection {text!r}: {side!r} must be 'instance.variable', e.g. 'plant.q[1]'"
                )
            ends.append((inst, var))
        return cls(ends[0][0], ends[0][1], ends[1][0], ends[1][1])

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class ResolvedConnection:
    """A checked connection with the value references the loop uses."""

    connection: Connection
    src_vr: int
    dst_vr: int


def as_connections(items: Iterable[Connection | str]) -> list[Connection]:
    """Accept :class:`Connection` objects or their text form."""
    return [c if isinstance(c, Connection) else Connection.parse(c) for c in items]


def connect_vectors(src: str, dst: str, names: Sequence[str], n: int) -> list[Connection]:
    """``src.name[i] -> dst.name[i]`` for each name and ``i = 1..n``, the usual wiring of vectors."""
    return [Connection(src, f"{b}[{i}]", dst, f"{b}[{i}]") for b in names for i in range(1, n + 1)]


def _variables(md) -> dict:
    return {v.name: v for v in md.modelVariables}


def _unknown_name(kind: str, name: str, known: Iterable[str], where: str) -> ConnectionConfigError:
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=3)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return ConnectionConfigError(f"{where}: unknown {kind} {name!r}{hint} (known: {', '.join(known)})")


def check_connections(
    descriptions: Mapping[str, object], connections: Iterable[Connection | str]
) -> list[ResolvedConnection]:
    """Check ``connections`` against the FMUs' model descriptions.

    Parameters
    ----------
    descriptions
        Instance name -> :class:`fmpy.model_description.ModelDescription`.
    connections
        :class:`Connection` objects or strings ``"a.y -> b.u"``.

    Returns
    -------
    list of ResolvedConnection
        In the declared order, with value references.

    Raises
    ------
    ConnectionConfigError
        On the first problem found, naming the connection and the variable.
    """
    conns = as_connections(connections)
    tables = {inst: _variables(md) for inst, md in descriptions.items()}
    resolved: list[ResolvedConnection] = []
    driven: dict[tuple[str, str], Connection] = {}
    for c in conns:
        where = f"connection '{c}'"
        for inst in (c.src, c.dst):
            if inst not in tables:
                raise _unknown_name("FMU instance", inst, tables, where)
        src_table, dst_table = tables[c.src], tables[c.dst]
        if c.src_var not in src_table:
            raise _unknown_name(f"variable of {c.src}", c.src_var, src_table, where)
        if c.dst_var not in dst_table:
            raise _unknown_name(f"variable of {c.dst}", c.dst_var, dst_table, where)
        sv, dv = src_table[c.src_var], dst_table[c.dst_var]
        if sv.causality != "output":
            raise ConnectionConfigError(
                f"{where}: source {c.src}.{c.src_var} has causality {sv.causality!r}; "
                "only an output can drive a connection"
            )
        if dv.causality != "input":
            raise ConnectionConfigError(
                f"{where}: destination {c.dst}.{c.dst_var} has causality {dv.causality!r}; "
                "only an input can be driven by a connection"
            )
        if sv.type != dv.type:
            raise ConnectionConfigError(
                f"{where}: type mismatch, {c.src}.{c.src_var} is {sv.type} but "
                f"{c.dst}.{c.dst_var} is {dv.type}"
            )
        if sv.type != "Real":
            raise ConnectionConfigError(
                f"{where}: {sv.type} connections are not supported; this master carries Real signals only"
            )
        su, du = _unit(sv), _unit(dv)
        if su and du and su != du:
            raise ConnectionConfigError(
                f"{where}: unit mismatch, {c.src}.{c.src_var} is in {su!r} but {c.dst}.{c.dst_var} "
                f"expects {du!r}; insert a conversion or fix the model"
            )
        key = (c.dst, c.dst_var)
        if key in driven:
            raise ConnectionConfigError(
                f"input {c.dst}.{c.dst_var} is connected twice: by '{driven[key]}' and by '{c}'; "
                "an input takes exactly one source"
            )
        driven[key] = c
        resolved.append(ResolvedConnection(c, int(sv.valueReference), int(dv.valueReference)))
    for inst, table in tables.items():
        for name, v in table.items():
            if v.causality == "input" and (inst, name) not in driven:
                raise ConnectionConfigError(
                    f"input {inst}.{name} is not connected; connect it to an output "
                    f"(e.g. 'other.y -> {inst}.{name}')"
                )
    return resolved


def _unit(v) -> str:
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) or ""


def _feedthrough_inputs(md) -> dict[str, set[str] | None]:
    """Output name -> names of inputs it depends on directly (``None``: not declared, assume all)."""
    out: dict[str, set[str] | None] = {}
    for u in getattr(md, "outputs", []) or []:
        deps = u.dependencies
        if deps is None:
            out[u.variable.name] = None
        else:
            out[u.variable.name] = {d.name for d in deps if d.causality == "input"}
    return out


def step_order(
    descriptions: Mapping[str, object], connections: Iterable[Connection | str]
) -> tuple[list[str], bool]:
    """Gauss-Seidel order of the instances, and whether it is free of algebraic loops.

    Instance ``B`` must come after ``A`` when a connection ``A.y -> B.u``
    feeds an input ``u`` on which one of ``B``'s connected outputs depends
    directly.  The result is a topological order, ties broken by the
    declared order of ``descriptions``.  If feedthrough dependencies form a
    cycle (an algebraic loop), the declared order is returned with ``False``:
    Gauss-Seidel then uses the latest value available, as in any sampled loop.
    """
    conns = as_connections(connections)
    names = list(descriptions)
    feed = {inst: _feedthrough_inputs(md) for inst, md in descriptions.items()}
    used_outputs: dict[str, set[str]] = {inst: set() for inst in names}
    for c in conns:
        used_outputs[c.src].add(c.src_var)
    after: dict[str, set[str]] = {inst: set() for inst in names}
    for c in conns:
        if c.src == c.dst:
            continue
        for out in used_outputs[c.dst]:
            deps = feed[c.dst].get(out, None)
            if deps is None or c.dst_var in deps:
                after[c.dst].add(c.src)
                break
    order: list[str] = []
    remaining = list(names)
    while remaining:
        ready = [n for n in remaining if after[n] <= set(order)]
        if not ready:
            return names, False
        order.append(ready[0])
        remaining.remove(ready[0])
    return order, True
