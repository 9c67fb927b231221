"""What a command will cost, checked before it starts: memory, internal steps, samples.

A co-simulation run of ``N = t_stop / h`` communication steps costs

* **memory**: the recorded rows, ``N / record_every + 1`` of them, each one float64 per recorded
  value plus the time, held twice while the result is assembled (the master's buffer and the
  result's arrays): refused when that exceeds half of the memory available now
  (``MemAvailable``), or 8 GiB where that is unknown;
* **time**: every FMU takes ``n = ceil(h / max_internal_step)`` internal RK4 steps per
  communication step.  One communication step may take at most :data:`MAX_PER_STEP` internal steps
  per FMU: a ``doStep`` cannot be interrupted, so this bound is what keeps Ctrl-C answered within
  a second.  Measured (one doStep of 1e5 internal steps): 0.03 s for the plant, 0.06 s for the ARNN,
  0.13 s for the RBFNN, 0.52 s for the servo-variant ARNN, the costliest; the master returns to
  Python, where Ctrl-C is handled, after every chunk of steps, a chunk sized to last about 0.1 s
  (``cosim.master.options.CHUNK_SECONDS``).  A command takes at
  most ``--max-internal-steps`` internal steps in all (default :data:`MAX_INTERNAL_STEPS`, about
  eight minutes at :data:`SECONDS_PER_INTERNAL_STEP`).

Each refusal says the size, the limit and what to change.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from cosim.errors import ScenarioError

#: Internal steps one FMU may take in one communication step (one doStep).
MAX_PER_STEP = 100_000
#: Default limit of the internal steps of one command, all runs and FMUs together.
MAX_INTERNAL_STEPS = 1e9
#: A plant or controller RK4 step on a current x86-64 core, for the time estimates in messages
#: (the plant FMU takes 0.3 to 0.4 us, benchmarks/plant_fmu_speed.py).
SECONDS_PER_INTERNAL_STEP = 0.5e-6
#: Memory assumed available where /proc/meminfo does not say.
DEFAULT_AVAILABLE = 16 * 2**30


class BudgetError(ScenarioError):
    """A command would need more memory or time than it is allowed; the message says how much."""


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable`` of ``/proc/meminfo``; 16 GiB if unknown)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return DEFAULT_AVAILABLE


def _size(n: float) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def _duration(seconds: float) -> str:
    for unit, scale in (("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.2g} s"


def internal_steps(h: float, max_internal_step: float) -> int:
    """``ceil(h / max_internal_step)`` with the runtime's relative guard (``fmu_do_step``)."""
    return max(1, math.ceil(h / max_internal_step * (1.0 - 8.0 * 2.0**-52)))


@dataclass(frozen=True)
class RunCost:
    """What one run will do.

    Parameters
    ----------
    label
        The run, for messages (``"run arnn_dist"``).
    h, n_steps
        Communication step (s) and number of steps.
    max_internal_step
        ``{FMU instance: its max_internal_step (s)}``.
    rows, values
        Recorded rows and values per row (the time included).
    """

    label: str
    h: float
    n_steps: int
    max_internal_step: Mapping[str, float]
    rows: int
    values: int

    def per_step(self) -> dict[str, int]:
        return {inst: internal_steps(self.h, m) for inst, m in self.max_internal_step.items()}

    @property
    def internal(self) -> float:
        return float(self.n_steps) * sum(self.per_step().values())

    @property
    def memory(self) -> float:
        return 2.0 * 8.0 * float(self.rows) * self.values


def check(costs: Iterable[RunCost], max_internal: float = MAX_INTERNAL_STEPS, available: int | None = None,
          limit_option: str = "--max-internal-steps", shorten: str = "--t-stop") -> None:
    """Refuse a plan whose runs exceed the memory, the per-step or the total budget (module docstring).

    Raises
    ------
    BudgetError
        The first budget exceeded, with the run, the size, the limit and what to do.
    """
    costs = list(costs)
    memory_limit = (available_memory() if available is None else available) / 2
    for c in costs:
        for inst, n in c.per_step().items():
            if n > MAX_PER_STEP:
                raise BudgetError(
                    f"{c.label}: {inst} would take {n:.3g} internal steps per communication step (h = {c.h:g} s, "
                    f"max_internal_step = {c.max_internal_step[inst]:g} s); at most {MAX_PER_STEP} are allowed, so "
                    "that one step stays short enough for Ctrl-C to be answered: raise "
                    f"{inst}.max_internal_step to at least {c.h / MAX_PER_STEP:.3g} s, or shorten h")
        if c.memory > memory_limit:
            raise BudgetError(
                f"{c.label}: {c.n_steps:.3g} steps record {c.rows:.3g} rows of {c.values} values, about "
                f"{_size(c.memory)} while the result is assembled, more than half of the {_size(2 * memory_limit)} "
                f"of memory available; shorten {shorten} or choose a larger h")
    total = sum(c.internal for c in costs)
    if total > max_internal:
        worst = max(costs, key=lambda c: c.internal)
        raise BudgetError(
            f"this needs {total:.3g} internal RK4 steps in all (the largest, {worst.label}: {worst.n_steps:.3g} "
            f"communication steps x {sum(worst.per_step().values())} internal steps), about "
            f"{_duration(total * SECONDS_PER_INTERNAL_STEP)} at {SECONDS_PER_INTERNAL_STEP * 1e6:g} us each; the "
            f"limit is {max_internal:.3g} ({limit_option}): shorten {shorten}, choose a larger h or "
            f"max_internal_step, or raise {limit_option}")


def count(text: str) -> float:
    """argparse type of ``--max-internal-steps``: a finite number >= 1."""
    import argparse

    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x >= 1):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 1")
    return x
