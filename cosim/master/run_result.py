"""The :class:`~cosim.results.result.SimulationResult` of one co-simulation run: signals, units, metadata.

:func:`run_result` assembles what a run produced (the recorded rows in memory or streamed to
disk, the divergence or interruption) and what determined it (the FMU files with their hashes,
the parameters asked for and in effect, connections, stepping order, settings, the stepper that
ran and the versions of the packages): everything a reader of the result files needs to know
how it was made.
"""

from __future__ import annotations

import functools
import platform
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from cosim.master.options import RunOptions
from cosim.master.plan import ExchangePlan
from cosim.master.events import ScheduledEvent
from cosim.master.stepper import StepState, window_stats
from cosim.results.result import Divergence, SimulationResult, split_qualified


@dataclass(frozen=True)
class RunRecord:
    """How one run went: its stop (``divergence``, ``interrupted``), the stepper that ran it,
    the parameters in effect after initialisation, its wall and stepping times (s), the events
    it applied and the file its rows were streamed to (``None``: in memory)."""

    divergence: Divergence | None
    interrupted: bool
    stepper: str
    applied: Mapping[str, Mapping[str, float]]
    wall_s: float
    loop_s: float
    events: Sequence[ScheduledEvent] = ()
    stream: str | None = None


def run_result(sim, plan: ExchangePlan, state: StepState, opts: RunOptions, n_steps: int, record: RunRecord,
               streamed: np.ndarray | None = None) -> SimulationResult:
    """The result of a run of ``sim`` (a :class:`~cosim.master.cosimulation.CoSimulation`).

    ``streamed``: the rows as the memory map of the stream file (column 0 the time), else the
    rows are copied out of ``state``.
    """
    layout = plan.record_layout
    units = {}
    for name in layout:
        inst, var = split_qualified(name)
        units[name] = unit_of({x.name: x for x in sim.descriptions[inst].modelVariables}[var])
    if streamed is not None:  # views of the read-only memory map: nothing copied into memory
        time_ = streamed[:, 0]
        signals = {name: streamed[:, 1 + j] for j, name in enumerate(layout)}
    else:
        n = state.n_rows
        time_ = state.times[:n].copy()
        signals = {name: state.rows[:n, j].copy() for j, name in enumerate(layout)}
    meta = {
        "instances": {
            name: {
                "path": str(f.path),
                "model_identifier": f.model_identifier,
                "guid": f.guid,
                "sha256": f.sha256,
                "generation_tool": getattr(f.description, "generationTool", None),
            }
            for name, f in sim.files.items()
        },
        "parameters": {k: dict(v) for k, v in sim.parameters.items()},
        "parameters_in_effect": {k: dict(v) for k, v in record.applied.items()},
        "connections": [str(c) for c in sim.connections],
        "order": list(sim.order),
        "h": opts.h,
        "t0": opts.t0,
        "t_stop": opts.t_stop,
        "n_steps": n_steps,
        "scheme": opts.scheme,
        "stepper": record.stepper,
        "record_every": opts.record_every,
        "bound": opts.bound,
        "wall_time_s": record.wall_s,  # load-to-free; "loop_time_s": the stepping loop alone
        "versions": package_versions(),
        "loop_time_s": record.loop_s,
    }
    if opts.stats_from is not None:
        meta["window"] = window_stats(state, plan.input_names)
    meta["events"] = [s.to_json(opts) for s in record.events]
    meta["stream"] = record.stream
    return SimulationResult(time=time_, signals=signals, units=units, divergence=record.divergence,
                            interrupted=record.interrupted, metadata=meta)


def unit_of(v) -> str:
    """The unit of a model variable: its own, else its declared type's, else ``""``."""
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) or ""


def package_versions() -> dict[str, str]:
    """Versions of Python, the platform and the packages a result depends on (read once per process)."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> tuple[tuple[str, str], ...]:
    from importlib import metadata  # read once per process, for the result metadata only

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("arnn-cosim", "fmpy", "numpy", "casadi", "scipy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return tuple(out.items())
