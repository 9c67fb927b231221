"""Errors of the compiled fast path of the stepping loop."""

from __future__ import annotations

from cosim.errors import CosimError


class FastLoopUnavailable(CosimError):
    """The helper library cannot be built or loaded (no C compiler, or compiling failed).

    The master then runs its Python loop (:func:`cosim.master.stepper.advance`),
    which gives the same results, only slower.
    """


class FastLoopUnsupported(CosimError):
    """This loop plan cannot run in C: an FMI function or component is not a C pointer
    (for example a Python stand-in for an FMU), or the plan has an exchange operation
    other than ``"get"``/``"set"``, or its result arrays are not C-contiguous float64.

    The master then runs its Python loop for this run.
    """
