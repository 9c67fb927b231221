"""How one co-simulation run is stepped and recorded: the settings of :meth:`~cosim.master.cosimulation.CoSimulation.run`, checked.

:class:`RunOptions` holds what a run's caller chooses (step, stop time, scheme, recording,
bound, statistics window) and :meth:`RunOptions.check` refuses a bad value with a
:class:`~cosim.errors.CosimError` before any FMU is instantiated.  The references
(:mod:`cosim.master.reference`) take the same schemes and bound.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import CosimError

#: The master's orderings of one exchange (see :mod:`cosim.master.cosimulation`).
SCHEMES = ("gauss-seidel", "jacobi")

#: Communication points per call of a stepper: between calls the master updates the progress
#: bar, drains streamed rows, sets scheduled parameters and handles Ctrl-C.
CHUNK = 20000
#: Wall time a call of the stepping loop aims at (s): the first call takes one step, each next
#: one as many as took about this long, so Ctrl-C (handled between calls) is answered within
#: about this plus one doStep, however long the steps are.
CHUNK_SECONDS = 0.1

#: Default divergence bound: any connected or recorded value with a larger magnitude stops the
#: run.  Far above anything physical here (angles of a few rad, torques of hundreds of N m), so
#: it only catches blow-up.
DEFAULT_BOUND = 1e8


@dataclass(frozen=True)
class RunOptions:
    """How one run is stepped and recorded (the parameters of :meth:`~cosim.master.cosimulation.CoSimulation.run`)."""

    h: float
    t_stop: float
    t0: float = 0.0
    scheme: str = "gauss-seidel"
    record_every: int = 1
    bound: float = DEFAULT_BOUND
    record: Sequence[str] | None = None
    progress: bool | None = None
    stats_from: float | None = None
    stats_limits: Mapping[str, float] | None = None

    def check(self) -> int:
        """Validate and return the number of steps ``N = (t_stop - t0) / h``.

        Raises
        ------
        CosimError
            An unknown scheme, a step that is not a positive finite number, a span that is not
            a whole number of steps, a bad recording stride, bound or statistics start.
        """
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
        if self.stats_limits and self.stats_from is None:
            raise CosimError("stats_limits count the points of the statistics window: give stats_from as well")
        for name, limit in (self.stats_limits or {}).items():
            if not (isinstance(limit, (int, float)) and not isinstance(limit, bool) and limit > 0):
                raise CosimError(f"stats_limits[{name!r}] = {limit!r} must be a number > 0 (inf: no limit)")
        return n

    def stats_start(self, n_steps: int) -> int:
        """The first communication point of the statistics window (``n_steps + 1``: no window)."""
        if self.stats_from is None:
            return n_steps + 1
        return min(n_steps + 1, max(0, math.ceil((self.stats_from - self.t0) / self.h - 1e-9)))
