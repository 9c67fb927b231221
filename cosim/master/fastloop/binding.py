"""The ctypes mirror of ``loop.c``'s structures, and :func:`advance_fast`.

:func:`advance_fast` translates a :class:`cosim.master.stepper.StepState` once into
the C ``fl_plan`` (addresses of the plan's own value-reference arrays and
buffers, and of the FMUs' functions: an FMI 2.0 FMU's raw ``fmi2*`` functions, taken from the
ctypes function objects with ``ctypes.cast(fn, c_void_p)``; an FMI 3.0 FMU's exchange callables
(:mod:`cosim.master.fmi3`) describe the ``fmi3*`` calls that stand for them, ``fastloop()``),
caches it on the plan, and calls ``fl_advance``.  C reads and writes the very buffers the Python loop uses
(input buffers, recording buffers, ``plan.times``, ``plan.rows``), so
everything the master does around the loop (divergence report, result) works
unchanged.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from cosim.master.fastloop.build import library
from cosim.master.fastloop.errors import FastLoopUnavailable, FastLoopUnsupported

_vp, _sz, _ll, _int, _dp = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_longlong, ctypes.c_int, ctypes.c_void_p

#: ``fl_stop.reason`` codes -> ``cosim.master.stepper.Stop.reason``.
REASONS = ("fmi-status", "non-finite", "bound")
#: ``fl_stop.call`` codes: 0 none, 1 get, 2 set, 3 do step (named by the FMU's version).
GET, SET = 1, 2
CALLS = ("", "fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
CALLS3 = ("", "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")


class _Xfer(ctypes.Structure):
    _fields_ = [("version", _int), ("fn", _vp), ("component", _vp), ("vr", _vp), ("n_vr", _sz),
                ("buf", _vp), ("n", _sz), ("n_values", _sz), ("tmp", _vp), ("picks", _vp)]


class _Op(ctypes.Structure):
    _fields_ = [("kind", _int), ("instance", _int), ("x", _Xfer)]


class _Rec(ctypes.Structure):
    _fields_ = [("instance", _int), ("x", _Xfer), ("col", _ll)]


class _Input(ctypes.Structure):
    _fields_ = [("instance", _int), ("n", _sz), ("buf", _vp), ("off", _ll)]


class _Plan(ctypes.Structure):
    _fields_ = [("n_ops", _int), ("ops", ctypes.POINTER(_Op)),
                ("n_fmus", _int), ("do_step", ctypes.POINTER(_vp)), ("versions", ctypes.POINTER(_int)),
                ("components", ctypes.POINTER(_vp)),
                ("n_inputs", _int), ("inputs", ctypes.POINTER(_Input)),
                ("n_rec", _int), ("rec", ctypes.POINTER(_Rec)),
                ("t0", ctypes.c_double), ("h", ctypes.c_double), ("bound", ctypes.c_double),
                ("n_steps", _ll), ("record_every", _ll),
                ("times", _dp), ("rows", _dp), ("n_cols", _ll), ("n_rows", _ll),
                ("stats_from", _ll), ("stats", _dp), ("limits", _dp), ("at_limit", _dp)]


class _Stop(ctypes.Structure):
    _fields_ = [("k", _ll), ("reason", _int), ("instance", _int), ("call", _int), ("status", _int), ("op", _int)]


#: What ``fl_layout(i)`` returns for i = 0, 1, ...: the ctypes mirror's sizes and offsets.
LAYOUT = (
    lambda: ctypes.sizeof(_Op), lambda: _Op.x.offset + _Xfer.picks.offset, lambda: ctypes.sizeof(_Rec),
    lambda: _Rec.col.offset,
    lambda: ctypes.sizeof(_Input), lambda: ctypes.sizeof(_Plan), lambda: _Plan.t0.offset,
    lambda: _Plan.n_rows.offset, lambda: ctypes.sizeof(_Stop), lambda: _Stop.op.offset,
    lambda: _Plan.stats.offset, lambda: _Input.off.offset, lambda: _Plan.components.offset,
    lambda: _Plan.at_limit.offset,
)


def check_layout(lib: ctypes.CDLL) -> None:
    """:class:`~cosim.master.fastloop.errors.FastLoopUnavailable` unless every structure has the C compiler's size and offsets."""
    lib.fl_layout.restype = ctypes.c_size_t
    lib.fl_layout.argtypes = [ctypes.c_int]
    bad = [i for i, f in enumerate(LAYOUT) if lib.fl_layout(i) != f()]
    if bad:
        raise FastLoopUnavailable(
            f"the compiled loop's structure layout differs from cosim/master/fastloop/binding.py (fl_layout items {bad}); "
            "loop.c and binding.py must declare the same fields"
        )


def _xfer(fn: Any, component: int, vr: Any, n: int, buf: Any, what: str) -> tuple[_Xfer, Any]:
    """The C transfer of ``fn(component, vr, n, buf)``, and the objects it points into."""
    describe = getattr(fn, "fastloop", None)
    if describe is None:
        return _Xfer(2, _function_address(fn, what), component, _address(vr, "value references"), n,
                     _address(buf, "buffer"), n, n, None, None), None
    d = describe(vr, n)
    tmp = d["tmp"]
    return _Xfer(d["version"], d["fn"], component, ctypes.addressof(d["vr"]), d["n_arrays"],
                 _address(buf, "buffer"), d["n_picks"], d["n_values"],
                 None if tmp is None else ctypes.addressof(tmp), ctypes.addressof(d["picks"])), d


def _step_function(fn: Any, what: str) -> tuple[int, int]:
    """(address, FMI version) of a do-step function."""
    describe = getattr(fn, "fastloop", None)
    if describe is None:
        return _function_address(fn, what), 2
    d = describe()
    return d["fn"], d["version"]


def _function_address(fn: Any, what: str) -> int:
    try:
        address = ctypes.cast(fn, _vp).value
    except (TypeError, ctypes.ArgumentError):
        address = None
    if not address:
        raise FastLoopUnsupported(f"{what} is {type(fn).__name__}, not a C function pointer; use the Python loop")
    return address


def _address(obj: Any, what: str) -> int:
    if isinstance(obj, _vp):
        if not obj.value:
            raise FastLoopUnsupported(f"{what} is a NULL pointer")
        return obj.value
    if isinstance(obj, int):
        return obj
    try:
        return ctypes.addressof(obj)
    except TypeError:
        raise FastLoopUnsupported(f"{what} is {type(obj).__name__}, not a ctypes object; use the Python loop") from None


def _array(a: np.ndarray, what: str) -> int:
    if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable):
        raise FastLoopUnsupported(f"{what} must be a writeable C-contiguous float64 array")
    return a.ctypes.data


class CPlan:
    """A :class:`~cosim.master.stepper.StepState` translated for ``fl_advance``; holds every ctypes object
    the C structure points into, so none is freed while the plan lives.

    Raises
    ------
    FastLoopUnsupported
        When some part of the plan is not C (see :class:`~cosim.master.fastloop.errors.FastLoopUnsupported`).
    """

    def __init__(self, plan: Any) -> None:
        comps = [_address(c, f"component of {name}") for c, name in zip(plan.components, plan.names)]
        ops = []
        self._keep: list[Any] = []  # the FMI 3.0 plans the C structures point into
        self.op_names: list[str] = []
        for kind, i in plan.ops:
            if kind == "get":
                tr = plan.transfers[i]
                fn = plan.get_real[tr.src]
                x, keep = _xfer(fn, comps[tr.src], tr.vr, tr.n, tr.target, f"the reading function of {plan.names[tr.src]}")
                ops.append(_Op(GET, tr.src, x))
            elif kind == "set":
                fn = plan.set_real[i]
                x, keep = _xfer(fn, comps[i], plan.in_vr[i], plan.in_n[i], plan.in_buf[i],
                                f"the writing function of {plan.names[i]}")
                ops.append(_Op(SET, i, x))
            else:
                raise FastLoopUnsupported(f"exchange operation {kind!r} is not 'get' or 'set'")
            self._keep.append(keep)
            self.op_names.append(getattr(fn, "__name__", CALLS[ops[-1].kind]))
        inputs = [_Input(i, n, _address(buf, "input buffer"), plan.stats_offset[i])
                  for i, (buf, n) in enumerate(zip(plan.in_buf, plan.in_n)) if n]
        rec = []
        for i, vr, n, buf, (a, _b) in zip(plan.rec_inst, plan.rec_vr, plan.rec_n, plan.rec_buf, plan.rec_cols):
            if not n:
                continue
            if vr is None:  # no function: a view of the values an input buffer received
                x, keep = _Xfer(2, None, comps[i], None, 0, _address(buf, "recording buffer"), n, n, None, None), None
            else:
                x, keep = _xfer(plan.get_real[i], comps[i], vr, n, buf, f"the reading function of {plan.names[i]}")
            rec.append(_Rec(i, x, a))
            self._keep.append(keep)
        m = len(comps)
        self._ops = (_Op * max(1, len(ops)))(*ops)
        self._inputs = (_Input * max(1, len(inputs)))(*inputs)
        self._rec = (_Rec * max(1, len(rec)))(*rec)
        steps = [_step_function(f, f"the step function of {n}") for f, n in zip(plan.do_step, plan.names)]
        self._versions = (_int * max(1, m))(*[v for _, v in steps])
        self._do_step = (_vp * max(1, m))(*[a for a, _ in steps])
        self._components = (_vp * max(1, m))(*comps)
        if plan.rows.ndim != 2 or plan.times.ndim != 1:
            raise FastLoopUnsupported("plan.rows must be 2-D and plan.times 1-D")
        self.c = _Plan(
            n_ops=len(ops), ops=self._ops, n_fmus=m, do_step=self._do_step, versions=self._versions,
            components=self._components,
            n_inputs=len(inputs), inputs=self._inputs, n_rec=len(rec), rec=self._rec,
            t0=plan.t0, h=plan.h, bound=plan.bound, n_steps=plan.n_steps, record_every=plan.record_every,
            n_cols=plan.rows.shape[1], stats_from=plan.stats_from,
        )
        if plan.stats.shape != (sum(plan.in_n), 6) or plan.stats.dtype != np.float64 or not plan.stats.flags.c_contiguous:
            raise FastLoopUnsupported("plan.stats must be a C-contiguous float64 array of 6 columns per input")
        self._stats = plan.stats
        self.c.stats = _array(plan.stats, "plan.stats")
        if np.any(np.isfinite(plan.stats_limit)):  # count the points at a limit (else NULL: none)
            if plan.at_limit.shape != plan.stats_limit.shape or plan.stats_limit.shape != (sum(plan.in_n),):
                raise FastLoopUnsupported("plan.stats_limit and plan.at_limit must hold one value per input")
            self._limits = np.ascontiguousarray(plan.stats_limit, dtype=np.float64)
            self.c.limits = self._limits.ctypes.data
            self.c.at_limit = _array(plan.at_limit, "plan.at_limit")
        self.stop = _Stop()
        lib = library()
        check_layout(lib)
        self.fn = lib.fl_advance
        self.fn.restype = _int
        self.fn.argtypes = [ctypes.POINTER(_Plan), _ll, _ll, ctypes.POINTER(_Stop)]

    def refresh(self, plan: Any) -> None:
        """Point at the plan's current result arrays and row count (cheap; done before every call)."""
        self.c.times = _array(plan.times, "plan.times")
        self.c.rows = _array(plan.rows, "plan.rows")
        if plan.rows.shape[1] != self.c.n_cols or plan.times.shape[0] != plan.rows.shape[0]:
            raise FastLoopUnsupported("plan.rows and plan.times changed shape since the plan was translated")
        self.c.n_rows = plan.n_rows


def prepare(plan: Any) -> CPlan:
    """The :class:`CPlan` of ``plan`` (translated once, then cached on the plan)."""
    cplan = getattr(plan, "_fastloop", None)
    if cplan is None:
        cplan = CPlan(plan)
        plan._fastloop = cplan
    return cplan


def rows_recorded(plan: Any, k_begin: int, k_end: int) -> int:
    """How many rows communication points ``k_begin <= k < k_end`` record: the multiples of
    ``record_every``, and ``n_steps`` if it is not one."""
    every = plan.record_every
    n = (k_end - 1) // every - (k_begin - 1) // every if k_end > k_begin else 0
    if k_begin <= plan.n_steps < k_end and plan.n_steps % every:
        n += 1
    return n


def advance_fast(plan: Any, k_begin: int, k_end: int):
    """:func:`cosim.master.stepper.advance` in C: the same calls, checks, recording and :class:`~cosim.master.stepper.Stop`.

    Runs communication points ``k_begin <= k < k_end`` (``k_end <= n_steps + 1``)
    without returning to Python; the caller chunks the range for a progress
    bar and Ctrl-C (a signal is handled when the chunk returns).

    Raises
    ------
    FastLoopUnavailable
        No compiler, or the library does not build or load.
    FastLoopUnsupported
        The plan cannot run in C.
    """
    from cosim.master.cosimulation import Stop

    if not 0 <= k_begin <= k_end <= plan.n_steps + 1:
        raise ValueError(f"need 0 <= k_begin <= k_end <= n_steps + 1 = {plan.n_steps + 1}, "
                         f"got k_begin = {k_begin}, k_end = {k_end}")
    if plan.n_rows + rows_recorded(plan, k_begin, k_end) > min(plan.rows.shape[0], plan.times.shape[0]):
        raise FastLoopUnsupported(f"plan.rows has {plan.rows.shape[0]} rows, {plan.n_rows} of them used; "
                                  f"steps {k_begin} to {k_end} record {rows_recorded(plan, k_begin, k_end)} more")
    cplan = prepare(plan)
    cplan.refresh(plan)
    try:
        stopped = cplan.fn(ctypes.byref(cplan.c), k_begin, k_end, ctypes.byref(cplan.stop))
    finally:
        plan.n_rows = cplan.c.n_rows  # also when a Ctrl-C arrives as the call returns
    if not stopped:
        return None
    s = cplan.stop
    if s.reason != 0:
        return Stop(int(s.k), REASONS[s.reason], int(s.instance))
    # an exchange call reports the ctypes function's own name, as the Python loop does
    calls = CALLS3 if cplan._versions[int(s.instance)] == 3 else CALLS
    call = cplan.op_names[s.op] if s.op >= 0 else calls[s.call]
    return Stop(int(s.k), "fmi-status", int(s.instance), call, int(s.status))
