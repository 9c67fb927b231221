"""The co-simulation master's stepping loop in compiled code.

:func:`advance_fast` has the signature and the semantics of
:func:`cosim.master.stepper.advance` (same FMI call sequence, same checks, same
recording, same :class:`~cosim.master.stepper.Stop`), so its results equal the Python
loop's bit for bit; it runs ``loop.c``, compiled at first use into
:func:`~cosim.master.fastloop.build.cache_dir` with gcc and loaded with ctypes.

Public API::

    from cosim.master.fastloop import advance_fast, available, FastLoopUnavailable, FastLoopUnsupported

    stop = advance_fast(plan, k_begin, k_end)   # plan: cosim.master.stepper.StepState

``available()`` says whether the library builds and loads here (no compiler:
``False``; the master then runs its Python loop and warns), ``unavailable_reason()``
why not.  A plan whose
FMI functions are not C function pointers raises :class:`FastLoopUnsupported`.
"""

from __future__ import annotations

from cosim.master.fastloop.binding import advance_fast, rows_recorded
from cosim.master.fastloop.errors import FastLoopUnavailable, FastLoopUnsupported


def available() -> bool:
    """Whether the compiled loop can be built (or is cached) and loaded in this process."""
    return unavailable_reason() is None


def unavailable_reason() -> str | None:
    """``None`` when the compiled loop builds and loads here, else why not (the
    :class:`~cosim.master.fastloop.errors.FastLoopUnavailable` message: no compiler, compile error, unwritable cache folder)."""
    from cosim.master.fastloop.build import library

    try:
        library()
    except FastLoopUnavailable as e:
        return str(e)
    return None


__all__ = ["advance_fast", "available", "unavailable_reason", "rows_recorded", "FastLoopUnavailable",
           "FastLoopUnsupported"]
