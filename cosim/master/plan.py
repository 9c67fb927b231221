"""The exchange plan of one run: which value goes where, in which order, and what is recorded.

An :class:`ExchangePlan` is made from the model descriptions and the checked connections
alone (no FMU is instantiated for it) and never changes: the instances in stepping order, the
connections that drive each instance's inputs (the *input names*), the transfers that carry
them, the per-step exchange for the scheme (``ExchangePlan.ops``), and the *record layout*,
the qualified names of the recorded columns.  A stepper (:mod:`cosim.master.stepper`) allocates
its buffers from it; the divergence diagnosis (:mod:`cosim.master.divergence`) reads it to name
the variable and the FMU that produced it.

The exchange, as a list of ``(kind, index)``: ``("get", t)`` runs transfer ``t`` (reads the
source's outputs into the destination's input buffer), ``("set", i)`` sets every input of
instance ``i`` from its buffer.

* **Gauss-Seidel**: the instances in dependency order; an instance's inputs are set as soon as
  every source feeding them has been read at this point, its outputs then read.  For plant ->
  controller: get ``q, qd``, set the controller's inputs, get ``tau``, set the plant's.
* **Jacobi**: every transfer first (all outputs at ``t_k``), then every set.

What is recorded is what was applied.  A recorded connected output (``controller.tau[1]``) is
the value its destination received in that step, copied from the destination's input buffer,
and a recorded input (``plant.tau[1]``) is the value set into it; only a variable that is not
connected is read from its FMU (``fmi2GetReal``) at the recording point.  Under Gauss-Seidel
the two readings agree; under Jacobi the outputs are read before the new inputs are set, and
an output with direct feedthrough read again afterwards would give the value of the *next*
inputs, a torque the plant never received (:class:`RecordSegment`).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import ConnectionConfigError
from cosim.master.connections import Connection, ResolvedConnection
from cosim.results.result import qualified, split_qualified


@dataclass(frozen=True)
class Transfer:
    """Outputs ``src_vrs`` of instance ``src`` into ``n`` inputs of instance ``dst``, from input ``offset`` on."""

    src: int
    dst: int
    offset: int
    src_vrs: tuple[int, ...]

    @property
    def n(self) -> int:
        return len(self.src_vrs)


@dataclass(frozen=True)
class RecordSegment:
    """Recorded columns ``[a, b)`` of instance ``instance``, all obtained one way.

    ``buffer is None``: read from the instance with ``fmi2GetReal`` of ``vrs`` at the recording
    point.  Otherwise copied from the input buffer of instance ``buffer``, positions ``offset``
    to ``offset + b - a``: the values that instance received in this step's exchange (module
    docstring).
    """

    instance: int
    a: int
    b: int
    vrs: tuple[int, ...] = ()
    buffer: int | None = None
    offset: int = 0

    @property
    def n(self) -> int:
        return self.b - self.a


@dataclass(frozen=True)
class ExchangePlan:
    """What one run exchanges and records (see the module docstring); immutable.

    Attributes
    ----------
    instances
        Instance names in stepping order; every index below refers to this order.
    scheme
        ``"gauss-seidel"`` or ``"jacobi"``.
    inputs
        Per instance, the connections driving its inputs, in declared order: its input buffer.
    input_starts
        Per instance, the inputs' start values (held until the first exchange).
    transfers
        Per (source, destination) run of a destination's inputs, in buffer order.
    ops
        The per-step exchange, ``("get", transfer)`` and ``("set", instance)``.
    record
        Per instance, the recorded variable names, in the order asked for.
    record_segments
        How the recorded columns are obtained, in column order (:class:`RecordSegment`).
    """

    instances: tuple[str, ...]
    scheme: str
    inputs: tuple[tuple[ResolvedConnection, ...], ...]
    input_starts: tuple[tuple[float, ...], ...]
    transfers: tuple[Transfer, ...]
    ops: tuple[tuple[str, int], ...]
    record: tuple[tuple[str, ...], ...]
    record_segments: tuple[RecordSegment, ...]

    @property
    def input_names(self) -> tuple[tuple[str, ...], ...]:
        """Per instance, the qualified names of its connected inputs in buffer order."""
        return tuple(tuple(qualified(rc.connection.dst, rc.connection.dst_var) for rc in rcs)
                     for rcs in self.inputs)

    @property
    def record_layout(self) -> tuple[str, ...]:
        """The qualified names of the recorded columns, in column order."""
        return tuple(qualified(inst, v) for inst, names in zip(self.instances, self.record) for v in names)

    @property
    def record_columns(self) -> tuple[tuple[int, int], ...]:
        """Per instance, its recorded columns ``[a, b)``."""
        out, col = [], 0
        for names in self.record:
            out.append((col, col + len(names)))
            col += len(names)
        return tuple(out)

    def source(self, instance: str, variable: str) -> Connection | None:
        """The connection driving input ``instance.variable`` (``None``: not a connected input)."""
        i = self.instances.index(instance)
        return next((rc.connection for rc in self.inputs[i] if rc.connection.dst_var == variable), None)

    @classmethod
    def build(cls, descriptions: Mapping[str, object], resolved: Sequence[ResolvedConnection],
              order: Sequence[str], record: Sequence[str], scheme: str) -> ExchangePlan:
        """The plan of ``record`` under ``scheme`` for instances in stepping ``order``.

        ``descriptions`` are the model descriptions by instance name, ``resolved`` the checked
        connections (:func:`cosim.master.connections.check_connections`), ``record`` qualified
        names checked by :func:`~cosim.master.plan.check_record`.
        """
        index = {name: i for i, name in enumerate(order)}
        inputs: list[list[ResolvedConnection]] = [[] for _ in order]
        for rc in resolved:
            inputs[index[rc.connection.dst]].append(rc)
        variables = [{v.name: v for v in descriptions[name].modelVariables} for name in order]
        starts = tuple(tuple(_start(variables[i][rc.connection.dst_var]) for rc in rcs)
                       for i, rcs in enumerate(inputs))
        transfers = _transfers(inputs, index)
        per_inst: list[list[str]] = [[] for _ in order]
        for name in record:
            inst, var = split_qualified(name)
            per_inst[index[inst]].append(var)
        return cls(
            instances=tuple(order), scheme=scheme, inputs=tuple(tuple(rcs) for rcs in inputs),
            input_starts=starts, transfers=transfers,
            ops=_exchange(scheme, transfers, [len(rcs) for rcs in inputs]),
            record=tuple(tuple(names) for names in per_inst),
            record_segments=_record_segments(per_inst, variables, inputs, index),
        )


def _record_segments(per_inst: Sequence[Sequence[str]], variables: Sequence[Mapping[str, object]],
                     inputs: Sequence[Sequence[ResolvedConnection]], index: Mapping[str, int]
                     ) -> tuple[RecordSegment, ...]:
    """The recorded columns in segments (:class:`RecordSegment`): a connected output or an input
    copied from the input buffer that received it, any other variable read from its FMU."""
    applied: dict[tuple[int, str], tuple[int, int]] = {}  # (instance, variable) -> (buffer, position)
    for dst, rcs in enumerate(inputs):
        for pos, rc in enumerate(rcs):
            applied[(dst, rc.connection.dst_var)] = (dst, pos)
            applied.setdefault((index[rc.connection.src], rc.connection.src_var), (dst, pos))
    segments: list[RecordSegment] = []
    col = 0
    for i, names in enumerate(per_inst):
        for var in names:
            where = applied.get((i, var))
            last = segments[-1] if segments and segments[-1].instance == i and segments[-1].b == col else None
            if where is None:
                vr = int(variables[i][var].valueReference)
                if last is not None and last.buffer is None:
                    segments[-1] = RecordSegment(i, last.a, col + 1, (*last.vrs, vr))
                else:
                    segments.append(RecordSegment(i, col, col + 1, (vr,)))
            elif last is not None and last.buffer == where[0] and last.offset + last.n == where[1]:
                segments[-1] = RecordSegment(i, last.a, col + 1, (), where[0], last.offset)
            else:
                segments.append(RecordSegment(i, col, col + 1, (), where[0], where[1]))
            col += 1
    return tuple(segments)


def _start(v) -> float:
    return float(v.start) if v.start is not None else 0.0


def _transfers(inputs: list[list[ResolvedConnection]], index: Mapping[str, int]) -> tuple[Transfer, ...]:
    """For each destination, one transfer per contiguous run of inputs fed by one source."""
    out = []
    for dst, rcs in enumerate(inputs):
        j = 0
        while j < len(rcs):
            src = index[rcs[j].connection.src]
            j2 = j
            while j2 < len(rcs) and index[rcs[j2].connection.src] == src:
                j2 += 1
            out.append(Transfer(src, dst, j, tuple(rc.src_vr for rc in rcs[j:j2])))
            j = j2
    return tuple(out)


def _exchange(scheme: str, transfers: Sequence[Transfer], n_inputs: Sequence[int]) -> tuple[tuple[str, int], ...]:
    """The per-step exchange of ``scheme`` (module docstring)."""
    m = len(n_inputs)
    if scheme != "gauss-seidel":
        return (*(("get", t) for t in range(len(transfers))), *(("set", i) for i in range(m) if n_inputs[i]))
    ops: list[tuple[str, int]] = []
    done: set[int] = set()
    late: list[int] = []
    for i in range(m):  # the instances are in dependency order
        srcs = {t.src for t in transfers if t.dst == i}
        if n_inputs[i] and srcs & done:
            ops.append(("set", i))
        if n_inputs[i] and srcs - done:
            late.append(i)
        ops += [("get", ti) for ti, t in enumerate(transfers) if t.src == i]
        done.add(i)
    ops += [("set", i) for i in late]
    return tuple(ops)


def check_record(descriptions: Mapping[str, object], record: Sequence[str]) -> None:
    """Every name in ``record`` is ``instance.variable`` of a Real variable.

    Raises
    ------
    ConnectionConfigError
        Naming the entry, with the closest known names for a misspelt variable.
    """
    for name in record:
        try:
            inst, var = split_qualified(name)
        except KeyError as e:
            raise ConnectionConfigError(str(e)) from None
        if inst not in descriptions:
            raise ConnectionConfigError(f"record: unknown FMU instance {inst!r} in {name!r}; "
                                        f"instances: {list(descriptions)}")
        variables = {x.name: x for x in descriptions[inst].modelVariables}
        v = variables.get(var)
        if v is None:
            close = difflib.get_close_matches(var, list(variables), n=3)
            raise ConnectionConfigError(
                f"record: {inst} has no variable {var!r}"
                + (f"; did you mean {', '.join(map(repr, close))}?" if close else "")
            )
        if v.type != "Real":
            raise ConnectionConfigError(f"record: {name} is {v.type}; only Real variables are recorded")
