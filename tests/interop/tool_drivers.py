"""Drive third-party FMI masters (libcosim, Ecos) the same way the interop tests drive the others.

Each driver takes the FMUs (instance name -> path), the connections (``"a.y -> b.u"``), the
communication step ``h``, the number of steps ``N``, the qualified variables to record and the
parameter values, and returns ``(t, {"inst.var": values})`` at ``t_0 .. t_N`` as the tool
reports them.  Both tools couple in Jacobi order: every FMU steps from ``t_k`` with the inputs
transferred at ``t_k``, and after all have stepped the outputs at ``t_{k+1}`` are transferred.

The tools' quirks (observed with libcosimpy 0.0.6 and ecospy 0.7.2; the tests check each one,
``test_interop_calls.py`` from the arguments the FMU actually receives):

libcosim (``libcosimpy``)
    * Time is an integer number of **nanoseconds** (``from_step_size(10_000)`` is
      ``h = 1e-5 s``; ``simulate_until(t_stop_ns)``): ``h`` must be a whole number of
      nanoseconds.  The FMUs get ``currentCommunicationPoint = t_k = (k h_ns) / 1e9`` and
      ``communicationStepSize = t_{k+1} - t_k`` computed in double, which differs from ``h`` in
      the last bits.  That is harmless, but the plant alone (no controller) sits near
      ``qd = 0`` where the Coulomb term ``sign(qd)`` chatters, and there those last-bit
      differences grow to 1e-5 rad within 0.2 s; the reference loop run with the same clock
      (``run_jacobi(..., clock="libcosim")``) agrees with libcosim bit for bit.
    * No stop time reaches the FMUs through this API; the run is ``step(N)``.
    * From an SSP (``from_ssp_file``, which takes the ``.ssp`` zip itself or an ``.ssd``), the
      step is the SSD's ``osp:FixedStepAlgorithm baseStepSize`` annotation unless one is given,
      and inline ``ssd:ParameterBindings`` are applied.
    * Variables are addressed by slave index and value reference (``slave_variables``), and
      parameters are set with ``real_initial_value`` before the run.
    * The time-series observer samples every variable after each step and **before** the new
      inputs are transferred: an output's sample at ``t_k`` is its value at ``t_k`` for the
      inputs held over the step that ended there, and an *input's* sample at ``t_k`` is the value
      it held during that step (one sample behind the torque the plant will integrate next).
      For a direct-feedthrough output like the controller's ``tau`` this is exactly the torque
      that the plant receives at ``t_k``.
    * ``time_series_real_samples`` trims its answer by counting zero step numbers, which also
      drops the genuine sample of step 0 from the count: asking for ``N + 1`` samples from step 0
      returns ``N`` (steps ``0 .. N-1``).  :func:`run_libcosim` fetches step ``N`` separately.
    * Each FMU is unpacked into ``$TMPDIR/libcosim_<uuid>/<...>/``; ``fmi2Instantiate`` gets
      ``file:///tmp/libcosim_<uuid>/<...>/resources`` (these FMUs have no resources) and
      ``loggingOn = true``, and no master call to ``fmi2SetDebugLogging`` follows; in this
      runtime that enables warnings and errors only, so no per-call message is formatted.

Ecos (``ecospy``; needs :func:`interop_tools.preload_tbb`)
    * Variables are addressed as ``"instance::variable"``; parameters are a named parameter set
      applied by ``init(parameter_set=name)``.
    * Time is a double accumulated step by step (``t += h``): after 20000 steps of 1e-5 s it
      reports 0.20000000000005924.  The FMUs accept such communication points (they compare
      times with a tolerance).  For the same reason ``step_until(t)`` can stop one step short
      (``step_until(0.05)`` with ``h = 1e-5`` takes 4999 steps): drive it with ``step(n)``.
    * ``get_real`` reads the FMU's current value after the outputs were transferred, so a
      direct-feedthrough output (the controller's ``tau``) is recomputed from the *new* inputs;
      the torque the plant integrates next is the plant's input ``tau``, which is what the tests
      compare.
    * Ecos does not stop on an FMU's ``fmi2Discard``/``fmi2Error``: ``step`` has no status, so a
      failed run shows only in its numbers.  Compare numbers, never exit codes.
    * Each FMU is unpacked into ``$TMPDIR/ecos_<modelIdentifier>_<uuid>``, removed at process
      exit (not by ``free()``); the resource location is ``file:////tmp/ecos_.../resources``
      (four slashes), the instance name passed to ``fmi2Instantiate`` is the FMU's *path*,
      not the instance name, and no stop time is passed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from interop_tools import import_ecospy, import_libcosim
from jacobi_reference import links

#: Nanoseconds per second (libcosim's time unit).
NS = 1_000_000_000


def _nanoseconds(h: float) -> int:
    h_ns = round(h * NS)
    if h_ns < 1 or abs(h_ns - h * NS) > 1e-6 * h_ns:
        raise ValueError(f"libcosim steps in whole nanoseconds; h = {h!r} s is not one")
    return h_ns


def run_libcosim(fmus: Mapping[str, Path], connections: Sequence[str], h: float, n_steps: int,
                 record: Sequence[str],
                 parameters: Mapping[str, Mapping[str, float]] | None = None
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run the FMUs in libcosim's fixed-step (Jacobi) algorithm; see the module notes."""
    import_libcosim()
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    _quiet_libcosim()
    h_ns = _nanoseconds(h)
    execution = CosimExecution.from_step_size(h_ns)
    for name, path in fmus.items():
        execution.add_local_slave(CosimLocalSlave(str(path), name))
    index, vr = _slaves(execution)
    for name, values in (parameters or {}).items():
        for pname, value in values.items():
            execution.real_initial_value(index[name], vr[name][pname], float(value))
    for c in links(connections):
        execution.connect_real_variables(index[c.src], vr[c.src][c.src_var],
                                         index[c.dst], vr[c.dst][c.dst_var])
    return _observe(execution, index, vr, h_ns, n_steps, record)


def run_libcosim_ssp(ssp: Path, n_steps: int, record: Sequence[str],
                     h: float | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Load an ``.ssp`` (zip) or ``SystemStructure.ssd`` in libcosim and run ``n_steps`` steps.

    With ``h=None`` the step is the SSD's OSP annotation ``osp:FixedStepAlgorithm
    baseStepSize``; the SSD's inline parameter bindings are applied by libcosim itself.  The
    sampled times are returned, so a caller can check which step libcosim took.
    """
    import_libcosim()
    from libcosimpy.CosimExecution import CosimExecution

    _quiet_libcosim()
    if h is None:
        execution = CosimExecution.from_ssp_file(str(ssp))
    else:
        execution = CosimExecution.from_ssp_file(str(ssp), _nanoseconds(h))
    index, vr = _slaves(execution)
    return _observe(execution, index, vr, None, n_steps, record)


def _quiet_libcosim() -> None:
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)


def _slaves(execution) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    vr = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
          for name, i in index.items()}
    return index, vr


def _observe(execution, index, vr, h_ns: int | None, n_steps: int, record: Sequence[str]):
    """Observe ``record``, run ``n_steps`` steps, return the samples at steps ``0 .. N``."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    observer = CosimObserver.create_time_series(buffer_size=n_steps + 2)
    execution.add_observer(observer)
    rec = [r.split(".", 1) for r in record]
    for inst, var in rec:
        observer.start_time_series(index[inst], vr[inst][var], CosimVariableType.REAL)
    if not execution.step(n_steps):
        raise RuntimeError(f"libcosim stopped early: {execution.status()}")
    out = {}
    times = None
    for (inst, var), name in zip(rec, record):
        t_ns, _, head = observer.time_series_real_samples(index[inst], vr[inst][var], from_step=0,
                                                         sample_count=n_steps + 1)
        t_last, _, last = observer.time_series_real_samples(index[inst], vr[inst][var],
                                                            from_step=n_steps, sample_count=1)
        values = np.array(list(head) + list(last))
        if len(values) != n_steps + 1:
            raise RuntimeError(f"libcosim returned {len(values)} samples of {name}, expected {n_steps + 1}")
        out[name] = values
        times = np.array(list(t_ns) + list(t_last), dtype=np.int64) / NS
    return times, out


def run_ecos(fmus: Mapping[str, Path], connections: Sequence[str], h: float, n_steps: int,
             record: Sequence[str],
             parameters: Mapping[str, Mapping[str, float]] | None = None
             ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run the FMUs in Ecos's fixed-step (Jacobi) algorithm; see the module notes."""
    ecospy = import_ecospy()
    ecospy.EcosLib.set_log_level("err")
    structure = ecospy.EcosSimulationStructure()
    for name, path in fmus.items():
        structure.add_model(name, str(path))
    for c in links(connections):
        structure.make_real_connection(f"{c.src}::{c.src_var}", f"{c.dst}::{c.dst_var}")
    flat = {f"{inst}::{p}": float(v) for inst, values in (parameters or {}).items() for p, v in values.items()}
    if flat:
        structure.add_parameter_set("arnn", flat)
    sim = ecospy.EcosSimulation(structure=structure, step_size=h)
    ids = [r.replace(".", "::", 1) for r in record]
    try:
        if not sim.init(parameter_set="arnn" if flat else None):
            raise RuntimeError(f"Ecos init failed: {ecospy.EcosLib.get_last_error()}")
        times = np.empty(n_steps + 1)
        rows = np.empty((n_steps + 1, len(ids)))
        times[0] = sim.get_time()
        rows[0] = [sim.get_real(i) for i in ids]
        for k in range(1, n_steps + 1):
            times[k] = sim.step(1)
            rows[k] = [sim.get_real(i) for i in ids]
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    return times, {r: rows[:, j] for j, r in enumerate(record)}
