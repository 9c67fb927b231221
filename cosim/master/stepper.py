"""The stepping loop over an exchange plan: its buffers (:class:`~cosim.master.stepper.StepState`) and the Python stepper.

A *stepper* is a function ``advance(state, k_begin, k_end) -> Stop | None`` that runs the
communication points ``k_begin <= k < k_end`` of one run.  Two implementations exist and give
the same results bit for bit: :func:`advance` here, and the same loop compiled
(:func:`cosim.master.fastloop.advance_fast`).  Both read and write one :class:`StepState`:
pre-resolved value references, pre-allocated ctypes buffers and the exchange functions of
the instances (:attr:`cosim.master.fmu.FMUInstance.exchange`), allocated once per run
from an :class:`~cosim.master.plan.ExchangePlan` by :func:`allocate`.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.master.fmu import FMUInstance
from cosim.master.options import RunOptions
from cosim.master.plan import ExchangePlan

#: The FMI 2.0 C types of a value and a value reference (``fmi2Real``, ``fmi2ValueReference``).
fmi2Real, fmi2ValueReference = ctypes.c_double, ctypes.c_uint

#: Columns of ``StepState.stats``.
STAT_COLUMNS = ("total_variation", "sum_of_squares", "max_abs", "last", "count", "max_abs_run")


@dataclass
class BufferTransfer:
    """A :class:`~cosim.master.plan.Transfer` with its buffers: read outputs of ``src`` straight
    into a slice of ``dst``'s input buffer."""

    src: int
    dst: int
    vr: Any  # ctypes array of the source value references, in destination order
    n: int
    target: Any  # ctypes view into the destination's input buffer


@dataclass
class StepState:
    """Everything a stepper reads and writes during one run, resolved before the loop.

    The functions are each member's exchange (:attr:`cosim.master.fmu.FMUInstance.exchange`:
    an FMI 2.0 FMU's raw ``fmi2*`` entry points without ``argtypes``, an FMI 3.0 FMU's callables
    of ``fmi3*``): every argument is a ctypes object.  ``ops`` is
    the plan's exchange (``ExchangePlan.ops``, :class:`~cosim.master.plan.ExchangePlan`).  ``times``, ``rows`` and
    ``n_rows`` are the recorded rows so far; ``stats`` the window statistics of the connected
    values (every instance's inputs, in buffer order): from communication point ``stats_from``
    on, per value ``[total variation, sum of squares, max |v|, last v, count]``, and ``max |v|``
    over the whole run (:data:`STAT_COLUMNS`), instance ``i``'s inputs from row
    ``stats_offset[i]`` on.  ``stats_from > n_steps``: no window.  ``at_limit`` counts, per
    value and over the same window, the points where ``|v| >= stats_limit`` (a limit of ``inf``,
    the default, is never reached).

    The recorded columns come in segments (:class:`~cosim.master.plan.RecordSegment`), segment
    ``j`` filling columns ``rec_cols[j]`` of instance ``rec_inst[j]``: read with that instance's
    ``get_real`` at ``rec_vr[j]`` into ``rec_buf[j]`` when ``rec_vr[j]`` is set, else ``rec_buf[j]``
    is a view of the input buffer that received the values in this step's exchange.
    """

    names: list[str]
    components: list[Any]
    get_real: list[Any]
    set_real: list[Any]
    do_step: list[Any]
    in_vr: list[Any]
    in_n: list[int]
    in_buf: list[Any]
    transfers: list[BufferTransfer]
    ops: list[tuple[str, int]]
    rec_inst: list[int]
    rec_vr: list[Any]
    rec_n: list[int]
    rec_buf: list[Any]
    rec_view: list[np.ndarray]
    rec_cols: list[tuple[int, int]]
    t0: float
    h: float
    n_steps: int
    record_every: int
    bound: float
    times: np.ndarray
    rows: np.ndarray
    stats_from: int
    stats: np.ndarray
    stats_offset: list[int]
    stats_limit: np.ndarray
    at_limit: np.ndarray
    n_rows: int = 0


#: The former name of :class:`StepState` (the compiled stepper's documentation uses it).
LoopPlan = StepState


@dataclass
class Stop:
    """Why a stepper returned before its end step."""

    k: int
    reason: str  # "fmi-status" | "non-finite" | "bound"
    instance: int
    call: str = ""
    status: int = 0


def allocate(plan: ExchangePlan, instances: Sequence[FMUInstance], opts: RunOptions, n_steps: int,
             n_rows: int) -> StepState:
    """The buffers of one run of ``plan`` on ``instances`` (in the plan's order), room for ``n_rows`` rows."""
    in_vr, in_n, in_buf = [], [], []
    for rcs, starts in zip(plan.inputs, plan.input_starts):
        in_vr.append((fmi2ValueReference * len(rcs))(*[rc.dst_vr for rc in rcs]))
        in_n.append(len(rcs))
        in_buf.append((fmi2Real * len(rcs))(*starts))  # start values until the first exchange
    transfers = [BufferTransfer(t.src, t.dst, (fmi2ValueReference * t.n)(*t.src_vrs), t.n,
                                (fmi2Real * t.n).from_buffer(in_buf[t.dst], t.offset * ctypes.sizeof(fmi2Real)))
                 for t in plan.transfers]
    rec_vr, rec_buf, rec_view = [], [], []
    for seg in plan.record_segments:
        if seg.buffer is None:
            rec_vr.append((fmi2ValueReference * seg.n)(*seg.vrs))
            buf = (fmi2Real * seg.n)()
        else:  # the values the instance received in this step's exchange
            rec_vr.append(None)
            buf = (fmi2Real * seg.n).from_buffer(in_buf[seg.buffer], seg.offset * ctypes.sizeof(fmi2Real))
        rec_buf.append(buf)
        rec_view.append(np.ctypeslib.as_array(buf)[:seg.n])
    n_cols = len(plan.record_layout)
    names = [name for inst_names in plan.input_names for name in inst_names]
    limits = dict(opts.stats_limits or {})
    return StepState(
        names=[inst.name for inst in instances],
        components=[inst.exchange.component for inst in instances],
        get_real=[inst.exchange.get_real for inst in instances],
        set_real=[inst.exchange.set_real for inst in instances],
        do_step=[inst.exchange.do_step for inst in instances],
        in_vr=in_vr, in_n=in_n, in_buf=in_buf, transfers=transfers, ops=list(plan.ops),
        rec_inst=[seg.instance for seg in plan.record_segments], rec_vr=rec_vr,
        rec_n=[seg.n for seg in plan.record_segments], rec_buf=rec_buf, rec_view=rec_view,
        rec_cols=[(seg.a, seg.b) for seg in plan.record_segments],
        t0=float(opts.t0), h=float(opts.h), n_steps=n_steps, record_every=opts.record_every,
        bound=float(opts.bound), times=np.empty(n_rows), rows=np.empty((n_rows, n_cols)),
        stats_from=opts.stats_start(n_steps), stats=np.zeros((sum(in_n), len(STAT_COLUMNS))),
        stats_offset=[int(x) for x in np.cumsum([0, *in_n[:-1]])],
        stats_limit=np.array([float(limits.get(name, math.inf)) for name in names]),
        at_limit=np.zeros(len(names)),
    )


def exchange_once(state: StepState, instances: Sequence[FMUInstance]) -> None:
    """One Gauss-Seidel exchange in dependency order, each FMI call checked (around initialisation)."""
    for i, inst in enumerate(instances):
        if state.in_n[i]:
            inst.write_reals(state.in_vr[i], state.in_n[i], state.in_buf[i])
        for t in state.transfers:
            if t.src == i:
                inst.read_reals(t.vr, t.n, t.target)
    for i, inst in enumerate(instances):
        if state.in_n[i]:
            inst.write_reals(state.in_vr[i], state.in_n[i], state.in_buf[i])


def advance(plan: StepState, k_begin: int, k_end: int) -> Stop | None:
    """Run communication points ``k_begin <= k < k_end`` (``k_end <= n_steps + 1``): the Python stepper.

    At each ``k``: the exchange (``plan.ops``, each FMI status checked); at a recording point
    (every ``record_every``-th ``k`` and ``k = n_steps``) read the recorded variables and check
    them and the connected values (finite, ``|v| < bound``) *before* the row is counted; then
    ``fmi2DoStep(t_k, h)`` each FMU unless ``k == n_steps``.  Returns a :class:`Stop` on an FMI
    error status or a failed check, else ``None``.
    """
    t0, h, n_steps, every, bound = plan.t0, plan.h, plan.n_steps, plan.record_every, plan.bound
    comps, get_real, do_step = plan.components, plan.get_real, plan.do_step
    size, real = ctypes.c_size_t, ctypes.c_double
    steps = []
    for kind, i in plan.ops:
        if kind == "get":
            tr = plan.transfers[i]
            steps.append((get_real[tr.src], comps[tr.src], tr.vr, size(tr.n), tr.target, tr.src))
        else:
            steps.append((plan.set_real[i], comps[i], plan.in_vr[i], size(plan.in_n[i]), plan.in_buf[i], i))
    stepping = list(zip(do_step, comps, range(len(comps))))
    h_c, t_c, true_c = real(h), real(t0), ctypes.c_int(1)
    inputs = [(np.ctypeslib.as_array(buf)[:n], i) for i, (buf, n) in enumerate(zip(plan.in_buf, plan.in_n)) if n]
    stats_from = plan.stats_from
    windows = [(view, plan.stats[plan.stats_offset[i]:plan.stats_offset[i] + len(view)],
                plan.stats_limit[plan.stats_offset[i]:plan.stats_offset[i] + len(view)],
                plan.at_limit[plan.stats_offset[i]:plan.stats_offset[i] + len(view)]) for view, i in inputs]
    counting = bool(np.any(np.isfinite(plan.stats_limit)))
    stats_on = stats_from <= n_steps
    rec = [(get_real[i] if vr is not None else None, comps[i], vr, size(n), buf, view, a, b, i)
           for i, vr, n, buf, view, (a, b) in zip(plan.rec_inst, plan.rec_vr, plan.rec_n, plan.rec_buf,
                                                   plan.rec_view, plan.rec_cols) if n]
    times, rows = plan.times, plan.rows
    k_next = k_begin + (-k_begin) % every  # next recording point >= k_begin
    for k in range(k_begin, k_end):
        for fn, c, vr, n, buf, i in steps:
            st = fn(c, vr, n, buf)
            if st > 1:
                return Stop(k, "fmi-status", i, fn.__name__, st)
        if stats_on:  # the same operations, in the same order, as loop.c
            for view, w, lim, at in windows:
                np.fmax(w[:, 5], np.abs(view), out=w[:, 5])  # a NaN is skipped, as by C's >
                if k >= stats_from:
                    if k > stats_from:
                        w[:, 0] += np.abs(view - w[:, 3])
                    w[:, 1] += view * view
                    np.fmax(w[:, 2], np.abs(view), out=w[:, 2])
                    w[:, 3] = view
                    w[:, 4] += 1.0
                    if counting:
                        at += np.abs(view) >= lim  # a NaN is never at its limit, as in C
        if k == k_next or k == n_steps:
            k_next = k + every
            for view, i in inputs:
                if not np.all(np.abs(view) < bound):
                    return Stop(k, "non-finite" if not np.all(np.isfinite(view)) else "bound", i)
            j = plan.n_rows
            for fn, c, vr, n, buf, view, a, b, i in rec:
                if fn is not None:  # else: a view of the values applied in this exchange
                    st = fn(c, vr, n, buf)
                    if st > 1:
                        return Stop(k, "fmi-status", i, getattr(fn, "__name__", "get"), st)
                if not np.all(np.abs(view) < bound):
                    return Stop(k, "non-finite" if not np.all(np.isfinite(view)) else "bound", i)
                rows[j, a:b] = view
            times[j] = t0 + k * h
            plan.n_rows = j + 1  # last: a Ctrl-C before this line leaves the row uncounted
        if k < n_steps:
            t_c.value = t0 + k * h  # one reused c_double: cheaper than a new one per step
            for fn, c, i in stepping:
                st = fn(c, t_c, h_c, true_c)
                if st > 1:
                    return Stop(k, "fmi-status", i, getattr(fn, "__name__", "doStep"), st)
    return None


def window_stats(state: StepState, names: Sequence[Sequence[str]]) -> dict[str, object]:
    """The statistics window of ``state`` as result metadata.

    ``names[i]`` are the qualified names of instance ``i``'s inputs in buffer order
    (:attr:`cosim.master.plan.ExchangePlan.input_names`).  For each connected value ``v`` at the
    communication points ``t_k >= t_from`` the loop ran: the total variation
    :math:`\\sum_k |v_k - v_{k-1}|`, the RMS and the largest :math:`|v_k|`, every sample counted
    (not only the recorded ones); ``max_abs_run`` is the largest :math:`|v_k|` of the whole run.
    A value given a limit (``stats_limits`` of the run) also has ``limit`` and ``at_limit``, the
    number of those points where :math:`|v_k| \\ge` ``limit``.
    """
    signals = {}
    n = 0
    for i, inst_names in enumerate(names):
        for j, name in enumerate(inst_names):
            tv, sq, mx, _, count, mx_run = state.stats[state.stats_offset[i] + j]
            n = int(count)
            signals[name] = {"total_variation": float(tv), "rms": float(math.sqrt(sq / n)) if n else None,
                             "max_abs": float(mx) if n else None, "max_abs_run": float(mx_run)}
            limit = float(state.stats_limit[state.stats_offset[i] + j])
            if math.isfinite(limit):
                signals[name].update(limit=limit, at_limit=int(state.at_limit[state.stats_offset[i] + j]))
    t_from = state.t0 + state.stats_from * state.h if state.stats_from <= state.n_steps else None
    return {"t_from": t_from, "n_samples": n, "signals": signals}
