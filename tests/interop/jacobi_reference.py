"""TEST REFERENCE: a short, hand-written Jacobi co-simulation loop on ``fmpy.fmi2.FMU2Slave``.

This is not the project's master (that is :class:`cosim.master.cosimulation.CoSimulation`); it is a
deliberately plain loop, written from the FMI 2.0 standard, that the interop tests hold the
third-party tools (and the project's master) against.  Its steps, for communication points
``t_k = t0 + k h`` (``k = 0 .. N``):

1. instantiate, ``fmi2SetupExperiment(t0, t_stop)``, set parameters,
   ``fmi2EnterInitializationMode``; ``fmi2ExitInitializationMode``;
2. start-up (``start``):

   * ``"exchange"``: after initialisation, one Gauss-Seidel pass over the FMUs in the given
     order (each gets its inputs from the outputs already read, then its outputs are read), so
     the controller sees ``q(0)`` and the plant the torque computed from it, as the project's
     master does;
   * ``"zero"``: every connected input holds 0 over the first step, as ``fmpy.ssp`` does;

3. Jacobi loop: at each ``t_k`` read every FMU's connected outputs, then (from ``k = 1``, or
   from ``k = 0`` with ``"exchange"``) set every connected input from them, record, and
   ``fmi2DoStep(t_k, h)`` every FMU (not after ``t_N``).

What to compare between masters: the plant's ``q``, ``qd`` and its *input* ``tau`` recorded at
``t_k`` after the exchange, which is the torque the plant integrates over ``[t_k, t_{k+1}]``.
The controller's ``tau`` *output* is a poor signal to compare: it is direct feedthrough, so its
value depends on when a master reads it (before the new ``q`` is set, as libcosim's observer
does, or after, as Ecos's ``get_real`` and this loop do), not only on the run.  The controller's ``tau`` read at
   ``t_k`` is its direct-feedthrough output for the inputs it still holds from ``t_{k-1}``:
   the one-step delay of Jacobi coupling.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


@dataclass(frozen=True)
class Link:
    """``src.src_var -> dst.dst_var``."""

    src: str
    src_var: str
    dst: str
    dst_var: str


def links(pairs: Sequence[str]) -> list[Link]:
    """``["plant.q[1] -> controller.q[1]", ...]`` as :class:`Link` objects."""
    out = []
    for text in pairs:
        a, b = (s.strip() for s in text.split("->"))
        sa, va = a.split(".", 1)
        sb, vb = b.split(".", 1)
        out.append(Link(sa, va, sb, vb))
    return out


def run_jacobi(fmus: Mapping[str, Path], connections: Sequence[str], h: float, n_steps: int,
               record: Sequence[str], start: str = "exchange", t0: float = 0.0,
               parameters: Mapping[str, Mapping[str, float]] | None = None,
               clock: str = "kh") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run the reference loop; return ``(t, {"inst.var": values})`` at ``t_0 .. t_N``.

    ``fmus`` is ordered: it is the Gauss-Seidel order of the ``"exchange"`` start-up
    (plant first, then the controller).  ``clock`` says which times and step sizes go to
    ``fmi2DoStep``: ``"kh"``, ``t_k = t0 + k h`` and step ``h`` (the project's master);
    ``"libcosim"``, libcosim's arithmetic, ``t_k = (k h_ns) / 1e9`` from integer nanoseconds and
    step ``t_{k+1} - t_k`` (which differs from ``h`` in the last bits).
    """
    if start not in ("exchange", "zero"):
        raise ValueError(f"start must be 'exchange' or 'zero', not {start!r}")
    if clock not in ("kh", "libcosim"):
        raise ValueError(f"clock must be 'kh' or 'libcosim', not {clock!r}")
    conns = links(connections)
    slaves, vrs, dirs = {}, {}, []
    try:
        _instantiate(fmus, t0, t0 + n_steps * h, parameters or {}, slaves, vrs, dirs)
        for s in slaves.values():
            s.enterInitializationMode()
        for s in slaves.values():
            s.exitInitializationMode()
        ex = _Exchange(slaves, vrs, conns, record)
        if start == "exchange":
            for n in slaves:  # one Gauss-Seidel pass: inputs from the outputs already read
                ex.read_outputs([c.src for c in conns if c.dst == n])
                ex.set_inputs(n)
        times, steps = _communication_points(t0, h, n_steps, clock)
        rows = np.empty((n_steps + 1, len(record)))
        for k in range(n_steps + 1):
            ex.read_outputs(slaves)
            for n in slaves:
                ex.set_inputs(n, zero=(k == 0 and start == "zero"))
            ex.record(rows[k])
            if k < n_steps:
                for s in slaves.values():
                    s.doStep(currentCommunicationPoint=times[k], communicationStepSize=steps[k])
        for s in slaves.values():
            s.terminate()
    finally:
        for s in slaves.values():
            try:
                s.freeInstance()
            except Exception:  # noqa: BLE001 - best effort cleanup of a failed run
                pass
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)
    return times, {r: rows[:, j] for j, r in enumerate(record)}


def _instantiate(fmus: Mapping[str, Path], t0: float, t_stop: float,
                 parameters: Mapping[str, Mapping[str, float]], slaves: dict, vrs: dict, dirs: list) -> None:
    """Step 1 up to initialisation: extract (into ``dirs``), instantiate, set up the experiment and
    set the parameters of each FMU; fills ``slaves`` and ``vrs`` (name -> value reference) as it goes,
    so the caller frees whatever was made when one fails."""
    for name, path in fmus.items():
        md = read_model_description(str(path))
        d = extract(str(path))
        dirs.append(d)
        s = FMU2Slave(guid=md.guid, unzipDirectory=d,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=t0, stopTime=t_stop)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        for pname, value in parameters.get(name, {}).items():
            s.setReal([vr[pname]], [float(value)])
        slaves[name], vrs[name] = s, vr


def _communication_points(t0: float, h: float, n_steps: int, clock: str) -> tuple[np.ndarray, np.ndarray]:
    """The times ``t_0 .. t_N`` and the step sizes passed to ``fmi2DoStep`` (``clock``: see :func:`run_jacobi`)."""
    if clock == "kh":
        return t0 + h * np.arange(n_steps + 1), np.full(n_steps, h)
    ns = round(t0 * 1e9) + round(h * 1e9) * np.arange(n_steps + 1, dtype=np.int64)
    times = ns / 1e9
    return times, np.diff(times)


class _Exchange:
    """The connected and recorded values, grouped per FMU, so each exchange is one getReal per
    source and one setReal per destination (the loop stays a plain transcription of the scheme)."""

    def __init__(self, slaves: Mapping, vrs: Mapping[str, Mapping[str, int]], conns: Sequence[Link],
                 record: Sequence[str]) -> None:
        self.slaves = slaves
        self.src_vr = {n: [vrs[n][c.src_var] for c in conns if c.src == n] for n in slaves}
        self.src_of = {n: [j for j, c in enumerate(conns) if c.src == n] for n in slaves}
        self.dst_vr = {n: [vrs[n][c.dst_var] for c in conns if c.dst == n] for n in slaves}
        self.dst_of = {n: [j for j, c in enumerate(conns) if c.dst == n] for n in slaves}
        rec = [r.split(".", 1) for r in record]
        self.rec_vr = {n: [vrs[n][v] for i, v in rec if i == n] for n in slaves}
        self.rec_col = {n: [j for j, (i, _) in enumerate(rec) if i == n] for n in slaves}
        self.values = np.zeros(len(conns))

    def read_outputs(self, names) -> None:
        """Read the connected outputs of the FMUs ``names``."""
        for n in names:
            if self.src_vr[n]:
                self.values[self.src_of[n]] = self.slaves[n].getReal(self.src_vr[n])

    def set_inputs(self, n: str, zero: bool = False) -> None:
        """Set the connected inputs of FMU ``n`` from the values read (or to 0)."""
        if self.dst_vr[n]:
            self.slaves[n].setReal(self.dst_vr[n], [0.0 if zero else float(self.values[j]) for j in self.dst_of[n]])

    def record(self, row: np.ndarray) -> None:
        """Read the recorded variables into ``row``."""
        for n, s in self.slaves.items():
            if self.rec_vr[n]:
                row[self.rec_col[n]] = s.getReal(self.rec_vr[n])
