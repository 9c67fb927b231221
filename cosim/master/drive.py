"""Which stepper runs, and the run driven through it in chunks: progress, events, streaming, Ctrl-C.

:class:`Stepper` is the implementation a :class:`~cosim.master.cosimulation.CoSimulation`
chose (``stepper="auto"``, ``"python"``, ``"fast"`` or a stepping function of its own);
:func:`drive` runs every communication point of one run through it, :data:`~cosim.master.options.CHUNK` points per
call, and between calls sets the scheduled parameter values, moves streamed rows to disk,
updates the progress bar and lets Ctrl-C end the run with the rows recorded so far.
"""

from __future__ import annotations

import sys
import time as _time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from cosim.errors import CosimError
from cosim.master import fastloop
from cosim.master.fastloop.stream import RowStream, drain
from cosim.master.fmu import FMUInstance
from cosim.master.options import CHUNK, CHUNK_SECONDS, RunOptions
from cosim.master.stepper import StepState, Stop, advance

#: Choices of the ``stepper`` argument of :class:`~cosim.master.cosimulation.CoSimulation`.
STEPPERS = ("auto", "python", "fast")

# A stepping function: advance(state, k_begin, k_end) -> Stop | None.
StepFunction = Callable[[StepState, int, int], "Stop | None"]


@dataclass(frozen=True)
class Stepper:
    """A stepping implementation: its name (recorded in the result's metadata) and its function.

    ``fallback``: chosen by ``"auto"``, so a state the compiled stepper refuses
    (:class:`~cosim.master.fastloop.FastLoopUnsupported`: an FMU whose functions are not C
    function pointers) runs on the Python stepper instead, with a warning.
    """

    name: str
    advance: StepFunction
    fallback: bool = False

    @classmethod
    def select(cls, choice: str | StepFunction) -> Stepper:
        """The stepper for ``choice``: ``"python"`` (:func:`cosim.master.stepper.advance`),
        ``"fast"`` (:func:`cosim.master.fastloop.advance_fast`, compiled at first use),
        ``"auto"`` (the compiled one when it builds here, else the Python one with a warning), or
        a stepping function (named by its ``__name__``), for instruments and benchmarks.

        Raises
        ------
        CosimError
            An unknown name; :class:`~cosim.master.fastloop.FastLoopUnavailable` for ``"fast"``
            where the compiled stepper cannot be built.
        """
        if callable(choice):
            return cls(getattr(choice, "__name__", "custom"), choice)
        if choice not in STEPPERS:
            raise CosimError(f"stepper must be one of {STEPPERS} or a stepping function, not {choice!r}")
        if choice == "python":
            return cls("python", advance)
        reason = fastloop.unavailable_reason()
        if reason is None:
            return cls("fast", fastloop.advance_fast, fallback=choice == "auto")
        if choice == "fast":
            raise fastloop.FastLoopUnavailable(f"the compiled stepper cannot be used here: {reason}; "
                                               "use stepper='python'")
        warnings.warn(f"the compiled stepper (cosim.master.fastloop) is not available here ({reason}); "
                      "running the Python stepper, which is several times slower", RuntimeWarning, stacklevel=3)
        return cls("python", advance)

    def step(self, state: StepState, k_begin: int, k_end: int) -> tuple[Stop | None, Stepper]:
        """``advance(state, k_begin, k_end)``, and the stepper that ran it (the Python one after a fallback)."""
        if not self.fallback:
            return self.advance(state, k_begin, k_end), self
        try:
            return self.advance(state, k_begin, k_end), self
        except fastloop.FastLoopUnsupported as e:
            warnings.warn(f"the compiled stepper cannot run this run ({e}); running the Python stepper",
                          RuntimeWarning, stacklevel=3)
            python = Stepper("python", advance)
            return python.advance(state, k_begin, k_end), python


# A scheduled parameter change as drive() applies it: (step, instance, {name: value}).
_Change = tuple[int, FMUInstance, dict]


def drive(stepper: Stepper, state: StepState, opts: RunOptions, changes: Sequence[_Change] = (),
          stream: RowStream | None = None) -> tuple[Stop | None, bool, str]:
    """Run every communication point of ``state``: ``(stop, interrupted, stepper name)``.

    A chunk ends at every change's step; its values are set (``fmi2SetReal``, the FMU checks
    that they are tunable and in range) before that step's exchange.  With ``stream``, the rows
    of each chunk are appended to it and the row buffer reused.  Ctrl-C returns ``interrupted``.
    """
    pending = list(changes)
    total = state.n_steps + 1  # communication points 0..N; the bar counts the N steps
    chunk = 1  # then sized by the time the steps take (CHUNK_SECONDS)
    bar = _ProgressBar(opts.progress, state.n_steps)
    k = 0
    try:
        while k < total:
            while pending and pending[0][0] == k:
                _, inst, values = pending.pop(0)
                inst.set_parameters(values)
            k_end = min(total, k + chunk, *(ev[0] for ev in pending[:1]))
            t_call = _time.perf_counter()
            stop, stepper = stepper.step(state, k, k_end)
            per_step = (_time.perf_counter() - t_call) / max(1, k_end - k)
            chunk = max(1, min(CHUNK, 2 * chunk, int(CHUNK_SECONDS / max(per_step, 1e-9))))
            if stream is not None:
                drain(state, stream)
            if stop is not None:
                return stop, False, stepper.name
            k = k_end
            bar.advanced(k, total)
        return None, False, stepper.name
    except KeyboardInterrupt:
        return None, True, stepper.name
    finally:
        bar.close()


class _ProgressBar:
    """A tqdm bar on stderr, started once a run is expected to take more than about two seconds.

    ``show``: ``True`` always, ``False`` never, ``None`` only when stderr is a terminal.
    """

    def __init__(self, show: bool | None, n_steps: int) -> None:
        if show is None and not stderr_is_terminal():
            show = False  # piped to a file: no carriage-return trail
        self.show, self.n_steps = show, n_steps
        self.bar = None
        self.t_start = _time.perf_counter()

    def advanced(self, k: int, total: int) -> None:
        """The communication points before ``k`` are done (of ``total``)."""
        if self.bar is not None:
            self.bar.update(max(0, k - 1) - self.bar.n)
            return
        if self.show is False or k >= total:
            return
        elapsed = _time.perf_counter() - self.t_start
        if self.show or elapsed / k * (total - k) > 2.0:
            from tqdm import tqdm  # only when a bar is shown: tqdm costs 30 ms to import

            self.bar = tqdm(total=self.n_steps, initial=k - 1, unit="step", desc="co-simulation",
                            leave=False, file=sys.stderr, mininterval=0.5)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (progress bars are shown only there unless asked for)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
