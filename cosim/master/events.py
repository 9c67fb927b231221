"""Tunable parameters the master sets during a run: :class:`~cosim.master.events.ParameterEvent` and their schedule.

An event sets a tunable Real parameter of one instance at a communication point ``t0 + k h``,
before that point's exchange, so the step from ``t_k`` on runs with the new value (a payload
picked up at 5 s, a disturbance switched on).  :func:`schedule` checks every event against the
model descriptions and the run's grid before anything runs, and orders them by step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import ParameterError
from cosim.master.options import RunOptions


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


@dataclass(frozen=True)
class ScheduledEvent:
    """An event checked against a run: the communication point ``step`` it applies at."""

    step: int
    event: ParameterEvent

    def to_json(self, opts: RunOptions) -> dict[str, object]:
        """The event as result metadata (time from the step: ``t0 + k h``)."""
        e = self.event
        return {"time": opts.t0 + self.step * opts.h, "step": self.step, "instance": e.instance,
                "name": e.name, "value": e.value}


def schedule(events: Sequence[ParameterEvent], descriptions: Mapping[str, object], opts: RunOptions,
             n_steps: int) -> list[ScheduledEvent]:
    """``events`` checked and ordered by step.

    Raises
    ------
    ParameterError
        Naming the event: not a :class:`ParameterEvent`, an unknown instance, no tunable Real
        parameter of that name, a non-finite value or one outside the parameter's range, a time
        that is not a communication point after ``t0`` and at most ``t_stop``.
    """
    timed = [ScheduledEvent(_step_of(e, descriptions, opts, n_steps), e) for e in events]
    return sorted(timed, key=lambda s: s.step)


def _step_of(e: ParameterEvent, descriptions: Mapping[str, object], opts: RunOptions, n_steps: int) -> int:
    if not isinstance(e, ParameterEvent):
        raise ParameterError(f"events must be cosim.ParameterEvent objects, not {e!r}")
    where = f"event {e.instance}.{e.name} = {e.value!r} at t = {e.time!r}"
    if e.instance not in descriptions:
        raise ParameterError(f"{where}: no instance {e.instance!r}; instances: {', '.join(descriptions)}")
    v = {x.name: x for x in descriptions[e.instance].modelVariables}.get(e.name)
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
    return k
