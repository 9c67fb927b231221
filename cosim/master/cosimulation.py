"""The fixed-step co-simulation master on FMPy (``fmpy.fmi2.FMU2Slave``).

Usage (the whole Python API; :mod:`cosim.commands.run` is built on it)::

    from cosim import CoSimulation

    sim = CoSimulation(
        fmus={"plant": "build/fmus/ManipulatorPlant.fmu", "controller": "build/fmus/ARNNController.fmu"},
        connections=["plant.q[1] -> controller.q[1]", ..., "controller.tau[3] -> plant.tau[3]"],
        parameters={"plant": {"d_amp[1]": 0.0, "d_amp[2]": 0.0, "d_amp[3]": 0.0}},  # no disturbance
    )
    result = sim.run(h=1e-5, t_stop=10.0, scheme="gauss-seidel", record_every=100)
    sim.close()

What one run does, in FMI order:

1. ``fmi2Instantiate`` each FMU (callbacks capture its log),
   ``fmi2SetupExperiment(startTime=t0, stopTime=t_stop)``, set the
   parameter values;
2. ``fmi2EnterInitializationMode``; propagate connected values once in
   dependency order (:func:`cosim.master.connections.step_order`);
   ``fmi2ExitInitializationMode``; propagate once more (this project's FMUs
   compute their initial state ``x0(p)`` at exit, so only now are the
   plant's outputs final);
3. for ``k = 0 .. N`` with ``t_k = t0 + k h`` (from the integer ``k``,
   never by accumulation; ``N = round((t_stop - t0)/h)``):

   * **Gauss-Seidel** (default): visit the FMUs in dependency order; each
     gets its inputs from the newest outputs, then its outputs are read.
     For plant -> controller: read ``q, qd`` of the plant at ``t_k``, set
     them into the controller, read ``tau`` (direct feedthrough), set it
     into the plant.  This is sampled-data control with a zero-order hold.
   * **Jacobi**: read every FMU's outputs at ``t_k`` before setting any
     input, then set all inputs.  The plant then sees the torque computed
     from the previous sample: one step of extra delay, an O(h) difference.

   then check, record (every ``record_every``-th step and the last), and
   ``fmi2DoStep(t_k, h)`` each FMU (not after the last point);
4. ``fmi2Terminate`` and ``fmi2FreeInstance``.

Divergence: every step, the status of every FMI call (this project's
runtime rejects a step whose state becomes non-finite with ``fmi2Discard``
and logs why, so a blow-up stops the run at the step where it happens); at
every recorded row, every connected and recorded value must be finite and
within ``bound`` (so a value beyond the bound is caught within
``record_every`` steps).  On failure the run stops *before* recording the bad
row and the result carries a :class:`~cosim.results.result.Divergence` (time, FMU,
variable, value, the FMU's log).  Ctrl-C during the loop returns the rows
recorded so far with ``interrupted=True``.

The inner loop is one function, :func:`advance`, over a :class:`LoopPlan` of
pre-resolved value references, pre-allocated ctypes buffers and the raw
``fmi2*`` ctypes functions, so it can be replaced without touching the rest:
``CoSimulation(loop="auto")`` (the default) runs the same loop compiled
(:func:`cosim.master.fastloop.advance_fast`, bit-identical results) when gcc can
build it, and this Python version otherwise.
"""

from __future__ import annotations

import ctypes
import functools
import math
import platform
import sys
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.master.connections import Connection, as_connections, check_connections, step_order
from cosim.errors import CosimError, ParameterError
from cosim.master.fmu import FMUFile, FMUInstance, load_fmu, member, status_name
from cosim.results.result import Divergence, SimulationResult, qualified, split_qualified

SCHEMES = ("gauss-seidel", "jacobi")

#: Communication points per call of the stepping loop: between calls the
#: master updates the progress bar, drains streamed rows and handles Ctrl-C.
CHUNK = 20000

#: Default divergence bound: any connected or recorded value with a larger
#: magnitude stops the run.  Far above anything physical here (angles of a
#: few rad, torques of hundreds of N m), so it only catches blow-up.
DEFAULT_BOUND = 1e8


# ---------------------------------------------------------------------------
# The loop plan and the loop
# ---------------------------------------------------------------------------


@dataclass
class _Transfer:
    """Read outputs of instance ``src`` straight into a slice of ``dst``'s input buffer."""

    src: int
    dst: int
    vr: Any  # ctypes array of the source value references, in destination order
    n: int
    target: Any  # ctypes view into the destination's input buffer


@dataclass
class LoopPlan:
    """Everything :func:`advance` needs, resolved once before the loop.

    The functions are each member's exchange (:attr:`cosim.master.fmu.FMUInstance.exchange`:
    an FMI 2.0 FMU's raw ``fmi2*`` entry points without ``argtypes``, an FMI 3.0 FMU's callables
    of ``fmi3*``): every argument is a ctypes object.
    ``ops`` is the per-step exchange as a list of ``(kind, index)``:
    ``("get", i)`` runs transfer ``i``, ``("set", j)`` sets all inputs of
    instance ``j`` from its buffer.  Gauss-Seidel and Jacobi differ only in
    this list.
    """

    names: list[str]
    components: list[Any]
    get_real: list[Any]
    set_real: list[Any]
    do_step: list[Any]
    in_vr: list[Any]
    in_n: list[int]
    in_buf: list[Any]
    transfers: list[_Transfer]
    ops: list[tuple[str, int]]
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
    n_rows: int = 0
    #: Window statistics of the connected values (every instance's inputs, in buffer order):
    #: from communication point ``stats_from`` on, per value ``[total variation, sum of squares,
    #: max |v|, last v, count]``, and ``max |v|`` over the whole run (:data:`STAT_COLUMNS`), one row
    #: per value, instances' inputs one after another starting at ``stats_offset[i]``.
    #: ``stats_from > n_steps``: none.
    stats_from: int = 0
    stats: np.ndarray = None  # type: ignore[assignment]
    stats_offset: list[int] = None  # type: ignore[assignment]


#: Columns of ``LoopPlan.stats``.
STAT_COLUMNS = ("total_variation", "sum_of_squares", "max_abs", "last", "count", "max_abs_run")


@dataclass(frozen=True)
class ParameterEvent:
    """A tunable parameter set by the master during a run (a payload step, a disturbance switched on).

    Parameters
    ----------
    time
        When (s): a communication point ``t0 + k h`` of the run, after ``t0``.  The value is set
        at that point before its exchange, so the step from ``time`` on runs with it.
    instance, name
        The FMU instance and its parameter (FMU variable name, variability ``tunable``).
    value
        The new value (finite).
    """

    time: float
    instance: str
    name: str
    value: float


@dataclass
class Stop:
    """Why :func:`advance` returned before its end step."""

    k: int
    reason: str  # "fmi-status" | "non-finite" | "bound"
    instance: int
    call: str = ""
    status: int = 0


def advance(plan: LoopPlan, k_begin: int, k_end: int) -> Stop | None:
    """Run communication points ``k_begin <= k < k_end`` (``k_end <= n_steps + 1``).

    At each ``k``: the exchange (``plan.ops``, each FMI status checked); at a
    recording point (every ``record_every``-th ``k`` and ``k = n_steps``) read
    the recorded variables and check them and the connected values (finite,
    ``|v| < bound``) *before* the row is counted; then ``fmi2DoStep(t_k, h)``
    each FMU unless ``k == n_steps``.  Returns a :class:`Stop` on an FMI
    error status or a failed check, else ``None``.  This is the one function
    a fast path replaces.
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
    windows = [(view, plan.stats[plan.stats_offset[i]:plan.stats_offset[i] + len(view)]) for view, i in inputs]
    stats_on = stats_from <= n_steps
    rec = [(get_real[i], comps[i], plan.rec_vr[i], size(plan.rec_n[i]), plan.rec_buf[i], plan.rec_view[i], a, b, i)
           for i, (a, b) in enumerate(plan.rec_cols) if plan.rec_n[i]]
    times, rows = plan.times, plan.rows
    k_next = k_begin + (-k_begin) % every  # next recording point >= k_begin
    for k in range(k_begin, k_end):
        for fn, c, vr, n, buf, i in steps:
            st = fn(c, vr, n, buf)
            if st > 1:
                return Stop(k, "fmi-status", i, fn.__name__, st)
        if stats_on:  # the same operations, in the same order, as loop.c
            for view, w in windows:
                np.fmax(w[:, 5], np.abs(view), out=w[:, 5])  # a NaN is skipped, as by C's >
                if k >= stats_from:
                    if k > stats_from:
                        w[:, 0] += np.abs(view - w[:, 3])
                    w[:, 1] += view * view
                    np.fmax(w[:, 2], np.abs(view), out=w[:, 2])
                    w[:, 3] = view
                    w[:, 4] += 1.0
        if k == k_next or k == n_steps:
            k_next = k + every
            for view, i in inputs:
                if not np.all(np.abs(view) < bound):
                    return Stop(k, "non-finite" if not np.all(np.isfinite(view)) else "bound", i)
            j = plan.n_rows
            for fn, c, vr, n, buf, view, a, b, i in rec:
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


#: Choices of the ``loop`` argument of :class:`CoSimulation`.
LOOPS = ("auto", "python", "fast")


def _select_loop(loop: str):
    """``(advance function, name)`` for ``loop`` (see :class:`CoSimulation`)."""
    if loop == "python":
        return advance, "python"
    from cosim.master.fastloop import FastLoopUnavailable, advance_fast, unavailable_reason

    reason = unavailable_reason()
    if reason is None:
        return advance_fast, "fast"
    if loop == "fast":
        raise FastLoopUnavailable(f"the compiled stepping loop cannot be used here: {reason}; use loop='python'")
    import warnings

    warnings.warn(f"the compiled stepping loop (cosim.master.fastloop) is not available here ({reason}); "
                  "running the Python loop, which is several times slower", RuntimeWarning, stacklevel=3)
    return advance, "python"


# ---------------------------------------------------------------------------
# The master
# ---------------------------------------------------------------------------


@dataclass
class RunOptions:
    """How one run is stepped and recorded (see :meth:`CoSimulation.run`)."""

    h: float
    t_stop: float
    t0: float = 0.0
    scheme: str = "gauss-seidel"
    record_every: int = 1
    bound: float = DEFAULT_BOUND
    record: Sequence[str] | None = None
    progress: bool | None = None
    stats_from: float | None = None

    def check(self) -> int:
        """Validate and return the number of steps ``N``."""
        if self.scheme not in SCHEMES:
            raise CosimError(f"scheme must be one of {SCHEMES}, not {self.scheme!r}")
        if not (self.h > 0 and math.isfinite(self.h)):
            raise CosimError(f"communication step h must be a positive finite number, not {self.h!r}")
        span = self.t_stop - self.t0
        if not (span > 0 and math.isfinite(span)):
            raise CosimError(f"t_stop ({self.t_stop!r}) must be after t0 ({self.t0!r})")
        n = round(span / self.h)
        if n < 1 or abs(n * self.h - span) > 1e-9 * max(1.0, abs(span)):
            raise CosimError(
                f"t_stop - t0 = {span!r} s is not an integer multiple of h = {self.h!r} s; "
                "choose t_stop = t0 + N h"
            )
        if int(self.record_every) != self.record_every or self.record_every < 1:
            raise CosimError(f"record_every must be a positive integer, not {self.record_every!r}")
        if not self.bound > 0:
            raise CosimError(f"divergence bound must be > 0, not {self.bound!r}")
        if self.stats_from is not None and not (math.isfinite(self.stats_from) and self.stats_from >= self.t0):
            raise CosimError(f"stats_from must be a finite time >= t0, not {self.stats_from!r}")
        return n


class CoSimulation:
    """Load FMUs, check their connections, and run fixed-step co-simulations.

    Parameters
    ----------
    fmus
        Instance name -> ``.fmu`` path (or an already loaded
        :class:`~cosim.master.fmu.FMUFile`).  The declared order is the tie-break
        of the stepping order.
    connections
        :class:`~cosim.master.connections.Connection` objects or ``"a.y -> b.u"``
        strings; checked here, before anything runs.
    parameters
        Instance name -> {parameter name -> value}; checked at each run
        against the model description, then set before initialisation.
    debug_logging
        ``loggingOn`` for every FMU.
    reuse_instances
        Keep the FMU instances after a run, reset with ``fmi2Reset``, for the next run of this
        object, instead of freeing them and instantiating new ones (which loads every FMI
        function again: a few milliseconds per instance).  A run after a reset gives the results
        of a run on fresh instances, bit for bit; an instance that reported an error is always
        freed.  :meth:`close` frees the kept instances.
    loop
        Which stepping loop runs: ``"python"`` (:func:`advance`), ``"fast"``
        (:func:`cosim.master.fastloop.advance_fast`, the same loop compiled with
        gcc at first use; bit-for-bit the same results), or ``"auto"``
        (default): the compiled loop when it builds here, else the Python
        loop with a warning.  The metadata records which one ran.
    model_exchange
        Instance name -> Model Exchange options (:class:`cosim.master.model_exchange.ModelExchangeOptions`
        or a mapping of its fields, e.g. ``{"plant": {"solver": "cvode", "rtol": 1e-8}}``): the
        master integrates that FMU's Model Exchange interface itself between communication
        points, with its inputs held, instead of calling its doStep.  A run with such a member
        takes the Python loop (``"auto"`` chooses it without a warning).

    Raises
    ------
    FMULoadError, ConnectionConfigError
        At construction, naming the file or the connection.
    """

    def __init__(
        self,
        fmus: Mapping[str, str | Path | FMUFile],
        connections: Iterable[Connection | str],
        parameters: Mapping[str, Mapping[str, float]] | None = None,
        debug_logging: bool = False,
        loop: str = "auto",
        reuse_instances: bool = False,
        model_exchange: Mapping[str, Any] | None = None,
    ) -> None:
        if loop not in LOOPS:
            raise CosimError(f"loop must be one of {LOOPS}, not {loop!r}")
        self.reuse_instances = bool(reuse_instances)
        self._kept: list[FMUInstance] = []
        self.files: dict[str, FMUFile] = {}
        try:
            for name, f in fmus.items():
                if "." in name or not name:
                    raise CosimError(f"instance name {name!r} must be non-empty and contain no '.'")
                self.files[name] = f if isinstance(f, FMUFile) else load_fmu(f)
            self.descriptions = {n: f.description for n, f in self.files.items()}
            self.connections = as_connections(connections)
            self.resolved = check_connections(self.descriptions, self.connections)
            self.order, self.loop_free = step_order(self.descriptions, self.connections)
        except BaseException:
            self.close()
            raise
        self.parameters: dict[str, dict[str, float]] = {n: {} for n in self.files}
        #: Instance -> Model Exchange options: those members are integrated by the master
        #: (cosim.master.model_exchange), the others step by their own fmi2DoStep / fmi3DoStep.
        self.model_exchange = dict(model_exchange or {})
        unknown = sorted(set(self.model_exchange) - set(self.files))
        if unknown:
            self.close()
            raise CosimError(f"model_exchange names unknown instances {unknown}; instances: {list(self.files)}")
        self.debug_logging = debug_logging
        #: The stepping loop, ``advance(plan, k_begin, k_end) -> Stop | None``
        #: (see :func:`advance` and :class:`LoopPlan`); ``loop_name`` says which.
        self.advance, self.loop_name = _select_loop("python" if loop == "auto" and self.model_exchange else loop)
        self._loop_choice = loop
        if parameters:
            self.set_parameters(parameters)

    # -- configuration ---------------------------------------------------

    def set_parameters(self, parameters: Mapping[str, Mapping[str, float]]) -> None:
        """Add or replace parameter values (checked by name now, by value when the FMU takes them)."""
        for inst, values in parameters.items():
            if inst not in self.files:
                raise ParameterError(f"parameters given for unknown FMU instance {inst!r}; instances: {list(self.files)}")
            variables = {v.name: v for v in self.descriptions[inst].modelVariables}
            for name, value in values.items():
                v = variables.get(name)
                if v is None or v.causality != "parameter":
                    import difflib

                    params = [k for k, x in variables.items() if x.causality == "parameter"]
                    close = difflib.get_close_matches(name, params, n=3)
                    what = "no variable" if v is None else f"variable of causality {v.causality!r}, not a parameter:"
                    raise ParameterError(
                        f"{inst}: {what} {name!r}"
                        + (f"; did you mean {', '.join(map(repr, close))}?" if close else "")
                    )
                self.parameters[inst][name] = value

    def variables(self, instance: str, causality: str | None = None) -> list[str]:
        """Variable names of ``instance`` (optionally of one causality)."""
        return [v.name for v in self.descriptions[instance].modelVariables
                if causality is None or v.causality == causality]

    def default_record(self) -> list[str]:
        """Every output and local Real variable of every instance, qualified."""
        return [qualified(inst, v.name) for inst, md in self.descriptions.items() for v in md.modelVariables
                if v.causality in ("output", "local") and v.type == "Real"]

    def release(self) -> None:
        """Free the instances kept for the next run (``reuse_instances``)."""
        for inst in getattr(self, "_kept", []):
            inst.free(terminate=False)
        self._kept = []

    def close(self) -> None:
        """Free the kept instances and remove the extracted FMU folders."""
        self.release()
        for f in getattr(self, "files", {}).values():
            f.close()

    def __enter__(self) -> CoSimulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- running ---------------------------------------------------------

    def run(
        self,
        h: float,
        t_stop: float,
        scheme: str = "gauss-seidel",
        t0: float = 0.0,
        record: Sequence[str] | None = None,
        record_every: int = 1,
        bound: float = DEFAULT_BOUND,
        progress: bool | None = None,
        stream: str | Path | None = None,
        stats_from: float | None = None,
        events: Sequence[ParameterEvent] = (),
    ) -> SimulationResult:
        """Run one co-simulation from ``t0`` to ``t_stop`` with step ``h``.

        Parameters
        ----------
        h
            Communication step (s); ``t_stop - t0`` must be a multiple of it.
        t_stop, t0
            Stop and start time (s).
        scheme
            ``"gauss-seidel"`` or ``"jacobi"``.
        record
            Qualified names (``"plant.q[1]"``) to record; default every
            output and local variable.
        record_every
            Record every ``record_every``-th communication point (and the last).
        bound
            Divergence bound on the magnitude of connected and recorded values.
        progress
            Show a tqdm bar on stderr; ``None``: only when stderr is a terminal and the run
            is expected to take more than about two seconds.
        stream
            An ``.npy`` file to stream the recorded rows to (column 0 the time,
            then the signals in recording order; :mod:`cosim.master.fastloop.stream`):
            memory then holds one chunk of rows however long the run, and the
            result's arrays are read-only memory maps of that file.  ``None``
            (default): rows in memory.
        stats_from
            Start (s) of a window over which every connected value is summarised at *every*
            communication point, recorded or not: total variation, RMS and peak
            (``result.metadata["window"]``, :func:`window_stats`).  ``None``: no window.
        events
            :class:`ParameterEvent` objects: tunable parameters the master sets at given
            communication points during the run (checked before the run: the instance, a tunable
            Real parameter, a finite value, a time on the run's grid).

        Returns
        -------
        SimulationResult
            Complete, diverged (``result.divergence``) or interrupted.
        """
        opts = RunOptions(h=h, t_stop=t_stop, t0=t0, scheme=scheme, record_every=int(record_every),
                          bound=bound, record=record, progress=progress, stats_from=stats_from)
        n_steps = opts.check()
        timed = self._check_events(events, opts, n_steps)
        record = list(record) if record is not None else self.default_record()
        self._check_record(record)
        self._stream = None
        instances: list[FMUInstance] = []
        errored: set[int] = set()
        wall0 = _time.perf_counter()
        stop: Stop | None = None
        interrupted = False
        applied: dict[str, dict[str, float]] = {}
        loop_time = 0.0
        try:
            names = list(self.order)
            kept, self._kept = self._kept, []
            if [inst.name for inst in kept] == names:
                instances.extend(kept)
            else:
                for inst in kept:
                    inst.free(terminate=False)
                for name in names:
                    instances.append(member(self.files[name], name, self.debug_logging,
                                            self.model_exchange.get(name)))
            plan = self._plan(instances, opts, n_steps, record, streaming=stream is not None)
            if stream is not None:
                from cosim.master.fastloop.stream import RowStream

                self._stream = RowStream(stream, len(self._record_layout))
            for inst in instances:
                inst.setup_experiment(float(t0), float(t_stop))
                inst.set_parameters(self.parameters.get(inst.name, {}))
            for inst in instances:
                inst.enter_initialization_mode()
            self._propagate(plan, instances)
            for inst in instances:
                inst.exit_initialization_mode()
            self._propagate(plan, instances)
            applied = {inst.name: self._parameters_in_effect(inst) for inst in instances}
            loop0 = _time.perf_counter()
            stop, interrupted = self._loop(plan, opts, n_steps, self._compile_events(timed, instances))
            loop_time = _time.perf_counter() - loop0
            if stop is not None and stop.reason == "fmi-status":
                errored.add(stop.instance)
        finally:
            wall = _time.perf_counter() - wall0
            # the divergence report reads the instances' logs, which a reset clears: first
            divergence = None if stop is None else self._divergence(stop, plan, instances, record)
            # an instance that returned Discard/Error is freed; after a divergence the master
            # found in the values (non-finite, beyond the bound) the FMUs are fine to reset
            keep = self.reuse_instances and not errored and not self.debug_logging and not interrupted
            if keep and len(instances) == len(self.order) and all(inst.reset() for inst in instances):
                self._kept = instances
            else:
                for i, inst in enumerate(instances):
                    inst.free(terminate=i not in errored)
            if self._stream is not None:
                from cosim.master.fastloop.stream import drain

                drain(plan, self._stream)  # the rows of the last (possibly interrupted) chunk
                streamed = self._stream.close()
        data = streamed if stream is not None else None
        result = self._result(plan, record, divergence, interrupted, opts, n_steps, wall, applied, data)
        result.metadata["loop_time_s"] = loop_time
        if stats_from is not None:
            result.metadata["window"] = window_stats(plan, self._input_names)
        result.metadata["events"] = [{"time": opts.t0 + k * opts.h, "step": k, "instance": e.instance,
                                      "name": e.name, "value": e.value} for k, e in timed]
        result.metadata["stream"] = None if stream is None else str(stream)
        return result

    def _check_record(self, record: Sequence[str]) -> None:
        from cosim.errors import ConnectionConfigError

        for name in record:
            try:
                inst, var = split_qualified(name)
            except KeyError as e:
                raise ConnectionConfigError(str(e)) from None
            if inst not in self.descriptions:
                raise ConnectionConfigError(f"record: unknown FMU instance {inst!r} in {name!r}; instances: {list(self.files)}")
            v = {x.name: x for x in self.descriptions[inst].modelVariables}.get(var)
            if v is None:
                import difflib

                close = difflib.get_close_matches(var, self.variables(inst), n=3)
                raise ConnectionConfigError(
                    f"record: {inst} has no variable {var!r}"
                    + (f"; did you mean {', '.join(map(repr, close))}?" if close else "")
                )
            if v.type != "Real":
                raise ConnectionConfigError(f"record: {name} is {v.type}; only Real variables are recorded")

    def _plan(self, instances: list[FMUInstance], opts: RunOptions, n_steps: int, record: list[str],
              streaming: bool = False) -> LoopPlan:
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        index = {inst.name: i for i, inst in enumerate(instances)}
        m = len(instances)
        # inputs per destination, in the order of the resolved connections
        dest_inputs: list[list[Any]] = [[] for _ in range(m)]
        for rc in self.resolved:
            dest_inputs[index[rc.connection.dst]].append(rc)
        self._input_names = [[qualified(rc.connection.dst, rc.connection.dst_var) for rc in rcs]
                             for rcs in dest_inputs]
        in_vr, in_n, in_buf = [], [], []
        for i in range(m):
            rcs = dest_inputs[i]
            in_vr.append((fmi2ValueReference * len(rcs))(*[rc.dst_vr for rc in rcs]))
            in_n.append(len(rcs))
            buf = (fmi2Real * len(rcs))()
            for j, rc in enumerate(rcs):  # start values until the first exchange
                v = instances[i].variables[rc.connection.dst_var]
                buf[j] = float(v.start) if v.start is not None else 0.0
            in_buf.append(buf)
        # transfers: for each (src, dst) pair, the contiguous run of dst's buffer it fills
        transfers: list[_Transfer] = []
        for i in range(m):
            rcs = dest_inputs[i]
            j = 0
            while j < len(rcs):
                src = index[rcs[j].connection.src]
                j2 = j
                while j2 < len(rcs) and index[rcs[j2].connection.src] == src:
                    j2 += 1
                n = j2 - j
                target = (fmi2Real * n).from_buffer(in_buf[i], j * ctypes.sizeof(fmi2Real))
                vr = (fmi2ValueReference * n)(*[rc.src_vr for rc in rcs[j:j2]])
                transfers.append(_Transfer(src, i, vr, n, target))
                j = j2
        ops: list[tuple[str, int]] = []
        if opts.scheme == "gauss-seidel":
            done: set[int] = set()
            late: list[int] = []
            for i in range(m):  # instances are already in dependency order
                srcs = {t.src for t in transfers if t.dst == i}
                if in_n[i] and srcs & done:
                    ops.append(("set", i))
                if in_n[i] and srcs - done:
                    late.append(i)
                ops += [("get", ti) for ti, t in enumerate(transfers) if t.src == i]
                done.add(i)
            ops += [("set", i) for i in late]
        else:
            ops += [("get", ti) for ti in range(len(transfers))]
            ops += [("set", i) for i in range(m) if in_n[i]]
        # recording
        rec_vr, rec_n, rec_buf, rec_view, rec_cols = [], [], [], [], []
        per_inst: list[list[str]] = [[] for _ in range(m)]
        for name in record:
            inst, var = split_qualified(name)
            per_inst[index[inst]].append(var)
        self._record_layout = []
        col = 0
        for i in range(m):
            vars_i = per_inst[i]
            n = len(vars_i)
            rec_vr.append((fmi2ValueReference * n)(*[int(instances[i].variables[v].valueReference) for v in vars_i]))
            rec_n.append(n)
            buf = (fmi2Real * max(n, 1))()
            rec_buf.append(buf)
            rec_view.append(np.ctypeslib.as_array(buf)[:n])
            rec_cols.append((col, col + n))
            self._record_layout += [qualified(instances[i].name, v) for v in vars_i]
            col += n
        if streaming:  # drained after every chunk: one chunk's rows
            from cosim.master.fastloop.stream import chunk_rows

            n_rows = chunk_rows(CHUNK, opts.record_every)
        else:
            n_rows = n_steps // opts.record_every + 2
        return LoopPlan(
            names=[inst.name for inst in instances],
            components=[inst.exchange.component for inst in instances],
            get_real=[inst.exchange.get_real for inst in instances],
            set_real=[inst.exchange.set_real for inst in instances],
            do_step=[inst.exchange.do_step for inst in instances],
            in_vr=in_vr, in_n=in_n, in_buf=in_buf, transfers=transfers, ops=ops,
            rec_vr=rec_vr, rec_n=rec_n, rec_buf=rec_buf, rec_view=rec_view, rec_cols=rec_cols,
            t0=float(opts.t0), h=float(opts.h), n_steps=n_steps, record_every=opts.record_every,
            bound=float(opts.bound), times=np.empty(n_rows), rows=np.empty((n_rows, col)),
            stats_from=_stats_from(opts, n_steps), stats=np.zeros((sum(in_n), len(STAT_COLUMNS))),
            stats_offset=[int(x) for x in np.cumsum([0, *in_n[:-1]])],
        )

    def _propagate(self, plan: LoopPlan, instances: list[FMUInstance]) -> None:
        """One Gauss-Seidel exchange in dependency order (used around initialisation)."""
        for i, inst in enumerate(instances):
            if plan.in_n[i]:
                inst.write_reals(plan.in_vr[i], plan.in_n[i], plan.in_buf[i])
            for t in plan.transfers:
                if t.src == i:
                    inst.read_reals(t.vr, t.n, t.target)
        for i, inst in enumerate(instances):
            if plan.in_n[i]:
                inst.write_reals(plan.in_vr[i], plan.in_n[i], plan.in_buf[i])

    def _parameters_in_effect(self, inst: FMUInstance) -> dict[str, float]:
        names = [v.name for v in inst.fmu.description.modelVariables
                 if v.causality == "parameter" and v.type == "Real"]
        return dict(zip(names, inst.get_reals(names))) if names else {}

    def _check_events(self, events: Sequence[ParameterEvent], opts: RunOptions, n_steps: int
                      ) -> list[tuple[int, ParameterEvent]]:
        """``(step, event)`` pairs in time order; a :class:`~fmu_src.errors.ParameterError` for a bad event."""
        timed = []
        for e in events:
            if not isinstance(e, ParameterEvent):
                raise ParameterError(f"events must be cosim.master.cosimulation.ParameterEvent objects, not {e!r}")
            where = f"event {e.instance}.{e.name} = {e.value!r} at t = {e.time!r}"
            if e.instance not in self.descriptions:
                raise ParameterError(f"{where}: no instance {e.instance!r}; instances: {', '.join(self.files)}")
            v = {x.name: x for x in self.descriptions[e.instance].modelVariables}.get(e.name)
            if v is None or v.causality != "parameter" or v.type != "Real":
                raise ParameterError(f"{where}: {e.instance} has no Real parameter {e.name!r}")
            if v.variability != "tunable":
                raise ParameterError(f"{where}: {e.name} is a {v.variability} parameter; only tunable ones "
                                     "can change during a run")
            if not (isinstance(e.value, (int, float)) and math.isfinite(e.value)):
                raise ParameterError(f"{where}: the value must be a finite number")
            lo = None if v.min in (None, "") else float(v.min)
            hi = None if v.max in (None, "") else float(v.max)
            if (lo is not None and e.value < lo) or (hi is not None and e.value > hi):
                raise ParameterError(f"{where}: {e.name} must be in [{lo}, {hi}]")
            k = round((e.time - opts.t0) / opts.h) if math.isfinite(e.time) else -1
            if not (0 < k <= n_steps) or abs(opts.t0 + k * opts.h - e.time) > 1e-9 * max(1.0, abs(e.time)):
                raise ParameterError(f"{where}: the time must be a communication point t0 + k h after t0 "
                                     f"and at most t_stop (h = {opts.h!r} s)")
            timed.append((k, e))
        return sorted(timed, key=lambda ke: ke[0])

    def _compile_events(self, timed, instances: list[FMUInstance]) -> list[tuple[int, FMUInstance, dict]]:
        by_name = {inst.name: inst for inst in instances}
        return [(k, by_name[e.instance], {e.name: float(e.value)}) for k, e in timed]

    def _loop(self, plan: LoopPlan, opts: RunOptions, n_steps: int,
              events: Sequence[tuple[int, FMUInstance, dict]] = ()) -> tuple[Stop | None, bool]:
        """Drive :func:`advance` in chunks, with a progress bar and Ctrl-C handling.

        A chunk ends at every event's step; the event's values are set (``fmi2SetReal``, the FMU
        checks that they are tunable and in range) before that step's exchange.
        """
        pending = list(events)
        total = n_steps + 1  # communication points 0..N; the bar counts the N steps
        chunk = max(1, min(total, CHUNK))
        show = opts.progress
        if show is None and not stderr_is_terminal():
            show = False  # piped to a file: no carriage-return trail
        bar = None
        k = 0
        t_start = _time.perf_counter()
        try:
            while k < total:
                while pending and pending[0][0] == k:
                    _, inst, values = pending.pop(0)
                    inst.set_parameters(values)
                k_end = min(total, k + chunk, *(ev[0] for ev in pending[:1]))
                stop = self._advance(plan, k, k_end)
                if self._stream is not None:
                    from cosim.master.fastloop.stream import drain

                    drain(plan, self._stream)
                if stop is not None:
                    return stop, False
                if bar is not None:
                    bar.update(max(0, k_end - 1) - bar.n)
                k = k_end
                if bar is None and show is not False and k < total:
                    elapsed = _time.perf_counter() - t_start
                    if show or elapsed / k * (total - k) > 2.0:
                        from tqdm import tqdm

                        bar = tqdm(total=n_steps, initial=k - 1, unit="step", desc="co-simulation",
                                   leave=False, file=sys.stderr, mininterval=0.5)
            return None, False
        except KeyboardInterrupt:
            return None, True
        finally:
            if bar is not None:
                bar.close()

    def _advance(self, plan: LoopPlan, k_begin: int, k_end: int) -> Stop | None:
        """``self.advance``; with ``loop="auto"``, fall back to the Python loop if the compiled one refuses the plan."""
        if self.advance is advance:
            return advance(plan, k_begin, k_end)
        from cosim.master.fastloop import FastLoopUnsupported

        try:
            return self.advance(plan, k_begin, k_end)
        except FastLoopUnsupported as e:
            if self._loop_choice != "auto":
                raise
            import warnings

            warnings.warn(f"the compiled stepping loop cannot run this plan ({e}); running the Python loop",
                          RuntimeWarning, stacklevel=2)
            self.advance, self.loop_name = advance, "python"
            return advance(plan, k_begin, k_end)

    def _divergence(self, stop: Stop, plan: LoopPlan, instances: list[FMUInstance], record: list[str]) -> Divergence:
        inst = instances[stop.instance]
        t = plan.t0 + stop.k * plan.h
        variable, value = "", None
        if stop.reason in ("non-finite", "bound"):
            candidates: list[tuple[str, float]] = []
            # connected inputs of this instance first, then its recorded variables
            names = [rc.connection.dst_var for rc in self.resolved if rc.connection.dst == inst.name]
            candidates += list(zip(names, list(plan.in_buf[stop.instance])[: plan.in_n[stop.instance]]))
            a, b = plan.rec_cols[stop.instance]
            rec_names = [split_qualified(n)[1] for n in self._record_layout[a:b]]
            candidates += list(zip(rec_names, list(plan.rec_view[stop.instance])))
            for name, x in candidates:
                if not abs(x) < plan.bound:
                    variable, value = name, float(x)
                    # name the FMU that produced it: the source of a connected input
                    src = [rc.connection for rc in self.resolved
                           if rc.connection.dst == inst.name and rc.connection.dst_var == name]
                    if src:
                        variable, inst = src[0].src_var, next(i for i in instances if i.name == src[0].src)
                    break
            message = inst.recent_log(min_status=1)
        else:
            message = inst.recent_log(min_status=1)
            # name the input that drove it there, if one is non-finite or beyond the bound
            conns = [rc.connection for rc in self.resolved if rc.connection.dst == inst.name]
            values = list(plan.in_buf[stop.instance])[: plan.in_n[stop.instance]]
            worst = max(zip(conns, values), key=lambda cv: abs(cv[1]) if math.isfinite(cv[1]) else math.inf,
                        default=None)
            if worst is not None and not abs(worst[1]) < plan.bound:
                variable, value = worst[0].dst_var, float(worst[1])
        call = f"{stop.call} returned {status_name(stop.status)}" if stop.reason == "fmi-status" else ""
        if stop.reason == "fmi-status" and variable:
            src = next(c for c in self.resolved if c.connection.dst == inst.name and c.connection.dst_var == variable)
            call += f" with input {variable} = {value:.4g} (from {src.connection.src}.{src.connection.src_var})"
        return Divergence(time=t, step=stop.k, instance=inst.name, variable=variable, value=value,
                          reason=stop.reason, message=message, call=call)

    def _result(self, plan, record, divergence, interrupted, opts, n_steps, wall, applied,
                streamed: np.ndarray | None = None) -> SimulationResult:
        n = plan.n_rows
        layout = self._record_layout
        units = {}
        for name in layout:
            inst, var = split_qualified(name)
            v = {x.name: x for x in self.descriptions[inst].modelVariables}[var]
            units[name] = _unit_of(v)
        if streamed is not None:  # views of the read-only memory map: nothing copied into memory
            time_ = streamed[:, 0]
            signals = {name: streamed[:, 1 + j] for j, name in enumerate(layout)}
        else:
            time_ = plan.times[:n].copy()
            signals = {name: plan.rows[:n, j].copy() for j, name in enumerate(layout)}
        meta = {
            "instances": {
                name: {
                    "path": str(f.path),
                    "model_identifier": f.model_identifier,
                    "guid": f.guid,
                    "sha256": f.sha256,
                    "generation_tool": getattr(f.description, "generationTool", None),
                }
                for name, f in self.files.items()
            },
            "parameters": {k: dict(v) for k, v in self.parameters.items()},
            "parameters_in_effect": applied,
            "connections": [str(c) for c in self.connections],
            "order": list(self.order),
            "h": opts.h,
            "t0": opts.t0,
            "t_stop": opts.t_stop,
            "n_steps": n_steps,
            "scheme": opts.scheme,
            "loop": self.loop_name,
            "record_every": opts.record_every,
            "bound": opts.bound,
            "wall_time_s": wall,  # load-to-free; "loop_time_s": the stepping loop alone
            "versions": package_versions(),
        }
        return SimulationResult(time=time_, signals=signals, units=units,
                                divergence=divergence, interrupted=interrupted, metadata=meta)


def _stats_from(opts: RunOptions, n_steps: int) -> int:
    """The first communication point of the statistics window (``n_steps + 1``: no window)."""
    if opts.stats_from is None:
        return n_steps + 1
    return min(n_steps + 1, max(0, math.ceil((opts.stats_from - opts.t0) / opts.h - 1e-9)))


def window_stats(plan: LoopPlan, names: list[list[str]]) -> dict[str, object]:
    """The statistics window of ``plan`` as result metadata.

    ``names[i]`` are the qualified names of instance ``i``'s inputs in buffer order.  For each
    connected value ``v`` at the communication points ``t_k >= t_from`` the loop ran: the total
    variation :math:`\\sum_k |v_k - v_{k-1}|`, the RMS and the largest :math:`|v_k|`, every
    sample counted (not only the recorded ones); ``max_abs_run`` is the largest :math:`|v_k|` of
    the whole run.
    """
    signals = {}
    n = 0
    for i, inst_names in enumerate(names):
        for j, name in enumerate(inst_names):
            tv, sq, mx, _, count, mx_run = plan.stats[plan.stats_offset[i] + j]
            n = int(count)
            signals[name] = {"total_variation": float(tv), "rms": float(math.sqrt(sq / n)) if n else None,
                             "max_abs": float(mx) if n else None, "max_abs_run": float(mx_run)}
    t_from = plan.t0 + plan.stats_from * plan.h if plan.stats_from <= plan.n_steps else None
    return {"t_from": t_from, "n_samples": n, "signals": signals}


def _unit_of(v) -> str:
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) or ""


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (progress bars are shown only there unless asked for)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def package_versions() -> dict[str, str]:
    """Versions of Python, the platform and the packages a result depends on (read once per process)."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> tuple[tuple[str, str], ...]:
    from importlib import metadata

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("arnn-cosim", "fmpy", "numpy", "casadi", "scipy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return tuple(out.items())
