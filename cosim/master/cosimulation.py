"""The fixed-step co-simulation master on FMPy: :class:`~cosim.master.cosimulation.CoSimulation`.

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

The pieces, one module each: the run's settings (:mod:`cosim.master.options`), the immutable
exchange plan (:mod:`cosim.master.plan`), the stepper's buffers and the Python stepper
(:mod:`cosim.master.stepper`; the compiled one is :mod:`cosim.master.fastloop`, bit-identical),
the choice of stepper and the chunked drive (:mod:`cosim.master.drive`), the events
(:mod:`cosim.master.events`), the divergence diagnosis (:mod:`cosim.master.divergence`) and the
result's metadata (:mod:`cosim.master.run_result`).  :class:`CoSimulation` orchestrates them.
"""

from __future__ import annotations

import difflib
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.errors import CosimError, ParameterError
from cosim.master.connections import Connection, as_connections, check_connections, step_order
from cosim.master.divergence import diagnose
from cosim.master.drive import STEPPERS, StepFunction, Stepper, drive  # noqa: F401 - STEPPERS re-exported
from cosim.master.events import ParameterEvent, ScheduledEvent, schedule
from cosim.master.fastloop.stream import RowStream, chunk_rows, drain
from cosim.master.fmu import FMUFile, FMUInstance, load_fmu, member
from cosim.master.options import CHUNK, DEFAULT_BOUND, SCHEMES, RunOptions  # noqa: F401 - SCHEMES re-exported
from cosim.master.plan import ExchangePlan, check_record
from cosim.master.run_result import RunRecord, run_result
from cosim.master.stepper import StepState, Stop, advance, allocate, exchange_once  # noqa: F401 - advance re-exported
from cosim.results.result import SimulationResult, qualified

#: Documented here: CoSimulation. Also importable from here, for the compiled stepper and older
#: callers: ParameterEvent, Stop, advance, SCHEMES, DEFAULT_BOUND, STEPPERS.
__all__ = ["CoSimulation"]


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
    stepper
        Which implementation steps the runs: ``"python"``
        (:func:`cosim.master.stepper.advance`), ``"fast"``
        (:func:`cosim.master.fastloop.advance_fast`, the same loop compiled with gcc at first
        use; bit-for-bit the same results), ``"auto"`` (default): the compiled one when it
        builds here, else the Python one with a warning; or a stepping function
        ``advance(state, k_begin, k_end)`` of one's own (instruments, benchmarks).  The
        result's metadata (``"stepper"``) records which one ran.
    reuse_instances
        Keep the FMU instances after a run, reset with ``fmi2Reset``, for the next run of this
        object, instead of freeing them and instantiating new ones (which loads every FMI
        function again: a few milliseconds per instance).  A run after a reset gives the results
        of a run on fresh instances, bit for bit; an instance that reported an error is always
        freed.  :meth:`close` frees the kept instances.
    model_exchange
        Instance name -> Model Exchange options (:class:`cosim.master.model_exchange.ModelExchangeOptions`
        or a mapping of its fields, e.g. ``{"plant": {"solver": "cvode", "rtol": 1e-8}}``): the
        master integrates that FMU's Model Exchange interface itself between communication
        points, with its inputs held, instead of calling its doStep.  A run with such a member
        takes the Python stepper (``"auto"`` chooses it without a warning).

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
        stepper: str | StepFunction = "auto",
        reuse_instances: bool = False,
        model_exchange: Mapping[str, Any] | None = None,
    ) -> None:
        #: Instance -> Model Exchange options: those members are integrated by the master
        #: (cosim.master.model_exchange), the others step by their own fmi2DoStep / fmi3DoStep.
        self.model_exchange = dict(model_exchange or {})
        #: The stepping implementation (:class:`cosim.master.drive.Stepper`; ``.name`` says which).
        self.stepper = Stepper.select("python" if stepper == "auto" and self.model_exchange else stepper)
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
            self.order, _ = step_order(self.descriptions, self.connections)
        except BaseException:
            self.close()
            raise
        self.parameters: dict[str, dict[str, float]] = {n: {} for n in self.files}
        unknown = sorted(set(self.model_exchange) - set(self.files))
        if unknown:
            self.close()
            raise CosimError(f"model_exchange names unknown instances {unknown}; instances: {list(self.files)}")
        self.debug_logging = debug_logging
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
        """Every output, local and input Real variable of every instance, qualified (an input is the
        value it received in the step's exchange, :mod:`cosim.master.plan`)."""
        return [qualified(inst, v.name) for inst, md in self.descriptions.items() for v in md.modelVariables
                if v.causality in ("output", "local", "input") and v.type == "Real"]

    def plan(self, record: Sequence[str] | None = None, scheme: str = "gauss-seidel") -> ExchangePlan:
        """The :class:`~cosim.master.plan.ExchangePlan` a run recording ``record`` (default
        :meth:`default_record`) under ``scheme`` follows: connections, input names, record layout.

        Raises
        ------
        ConnectionConfigError
            A recorded name that is not a Real variable of an instance.
        """
        record = list(record) if record is not None else self.default_record()
        check_record(self.descriptions, record)
        return ExchangePlan.build(self.descriptions, self.resolved, self.order, record, scheme)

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
        stats_limits: Mapping[str, float] | None = None,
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
            (``result.metadata["window"]``, :func:`cosim.master.stepper.window_stats`).
            ``None``: no window.
        stats_limits
            Connected inputs (qualified names, ``"plant.tau[1]"``) -> a limit ``L > 0``: the window
            also counts the communication points where ``|v| >= L`` (``at_limit``), for example
            the time a torque spends at its actuator limit.
        events
            :class:`~cosim.master.events.ParameterEvent` objects: tunable parameters the master sets at given
            communication points during the run (checked before the run: the instance, a tunable
            Real parameter, a finite value, a time on the run's grid).

        Returns
        -------
        SimulationResult
            Complete, diverged (``result.divergence``) or interrupted.
        """
        opts = RunOptions(h=h, t_stop=t_stop, t0=t0, scheme=scheme, record_every=int(record_every),
                          bound=bound, record=record, progress=progress, stats_from=stats_from,
                          stats_limits=dict(stats_limits) if stats_limits else None)
        n_steps = opts.check()
        timed = schedule(events, self.descriptions, opts, n_steps)
        plan = self.plan(record, scheme)
        _check_limited(plan, opts.stats_limits)
        state, streamed, how = self._execute(plan, opts, n_steps, timed, stream)
        return run_result(self, plan, state, opts, n_steps, how, streamed)

    def _execute(self, plan: ExchangePlan, opts: RunOptions, n_steps: int, timed: list[ScheduledEvent],
                 stream: str | Path | None) -> tuple[StepState | None, Any, RunRecord]:
        """Instantiate, initialise and step the FMUs over ``plan``: the state, the streamed rows, how it went."""
        n_rows = chunk_rows(CHUNK, opts.record_every) if stream is not None else n_steps // opts.record_every + 2
        wall0 = _time.perf_counter()
        instances = self._instances()
        state = rows = stop = None
        interrupted, stepper, applied, loop_s = False, self.stepper.name, {}, 0.0
        try:
            state = allocate(plan, instances, opts, n_steps, n_rows)
            rows = RowStream(stream, len(plan.record_layout)) if stream is not None else None
            applied = self._initialise(instances, state, opts)
            loop0 = _time.perf_counter()
            stop, interrupted, stepper = drive(self.stepper, state, opts, self._changes(timed, instances), rows)
            loop_s = _time.perf_counter() - loop0
        finally:
            divergence = None if stop is None else diagnose(stop, plan, state, instances)  # before a reset clears the logs
            self._keep_or_free(instances, stop, interrupted)
            streamed = _finish(state, rows)
        return state, streamed, RunRecord(divergence, interrupted, stepper, applied, _time.perf_counter() - wall0,
                                          loop_s, timed, None if stream is None else str(stream))

    def _instances(self) -> list[FMUInstance]:
        """The instances of a run, in stepping order: the kept ones when they match, else new ones."""
        kept, self._kept = self._kept, []
        if [inst.name for inst in kept] == list(self.order):
            return kept
        for inst in kept:
            inst.free(terminate=False)
        instances: list[FMUInstance] = []
        try:
            for name in self.order:
                instances.append(member(self.files[name], name, self.debug_logging, self.model_exchange.get(name)))
        except BaseException:
            for inst in instances:
                inst.free(terminate=True)
            raise
        return instances

    def _initialise(self, instances: list[FMUInstance], state: StepState, opts: RunOptions
                    ) -> dict[str, dict[str, float]]:
        """Set-up, parameters and initialisation in FMI order; the parameters in effect after it."""
        for inst in instances:
            inst.setup_experiment(float(opts.t0), float(opts.t_stop))
            inst.set_parameters(self.parameters.get(inst.name, {}))
        for inst in instances:
            inst.enter_initialization_mode()
        exchange_once(state, instances)
        for inst in instances:
            inst.exit_initialization_mode()
        exchange_once(state, instances)
        return {inst.name: _parameters_in_effect(inst) for inst in instances}

    @staticmethod
    def _changes(timed: Sequence[ScheduledEvent], instances: list[FMUInstance]) -> list:
        by_name = {inst.name: inst for inst in instances}
        return [(s.step, by_name[s.event.instance], {s.event.name: float(s.event.value)}) for s in timed]

    def _keep_or_free(self, instances: list[FMUInstance], stop: Stop | None, interrupted: bool) -> None:
        """Keep the instances for the next run (reset), or free them.

        An instance that returned Discard/Error is freed; after a divergence the master found in
        the values (non-finite, beyond the bound) the FMUs are fine to reset.
        """
        errored = {stop.instance} if stop is not None and stop.reason == "fmi-status" else set()
        keep = self.reuse_instances and not errored and not self.debug_logging and not interrupted
        if keep and len(instances) == len(self.order) and all(inst.reset() for inst in instances):
            self._kept = instances
            return
        for i, inst in enumerate(instances):
            inst.free(terminate=i not in errored)


def _check_limited(plan: ExchangePlan, limits: Mapping[str, float] | None) -> None:
    """Every name given a statistics limit is a connected input (a :class:`CosimError` naming the others)."""
    inputs = {name for names in plan.input_names for name in names}
    unknown = sorted(set(limits or {}) - inputs)
    if unknown:
        close = difflib.get_close_matches(unknown[0], sorted(inputs), n=3)
        raise CosimError(f"stats_limits: {', '.join(unknown)} is not a connected input"
                         + (f"; did you mean {', '.join(map(repr, close))}?" if close else ""))


def _parameters_in_effect(inst: FMUInstance) -> dict[str, float]:
    names = [v.name for v in inst.fmu.description.modelVariables if v.causality == "parameter" and v.type == "Real"]
    return dict(zip(names, inst.get_reals(names))) if names else {}


def _finish(state: StepState | None, rows: RowStream | None):
    """The rows of the last (possibly interrupted) chunk appended and the stream closed: its memory map."""
    if rows is None:
        return None
    if state is not None:
        drain(state, rows)
    return rows.close()
