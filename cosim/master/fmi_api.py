"""What the master needs of an FMI binding, whatever the version: one protocol, one per version.

:class:`~cosim.master.fmi2.Fmi2Binding` and :class:`~cosim.master.fmi3.Fmi3Binding` implement
:class:`Binding` (the shape of FMPy's ``_FMU2`` / ``_FMU3``): each loads the FMU's shared
library, instantiates it for Co-Simulation or Model Exchange and offers the calls of its own
version under version-neutral method names.  No FMI 3.0 call goes by an FMI 2.0 name: the FMI 3.0
binding calls ``fmi3GetFloat64``, ``fmi3DoStep``, ... and names them so in its messages.

Value references of both are the master's: an FMI 2.0 value reference, or for FMI 3.0 the
scalar view's ``(array << ELEMENT_BITS) | element`` (:func:`cosim.master.fmu.scalar_view`), so
connections and records are written with the same element names for both versions.

Each binding captures the log messages of its own instance with a closure over the instance's
log (no table shared between instances): two live instances with the same instance name each
get their own messages.
"""

from __future__ import annotations

import collections
import ctypes
from typing import Any, Protocol

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

#: A scalar of an FMI 3.0 array in the scalar view: ``(array value reference << ELEMENT_BITS) | offset``.
ELEMENT_BITS = 16

#: The interfaces a binding can instantiate.
CO_SIMULATION, MODEL_EXCHANGE = "co-simulation", "model-exchange"


def status_name(status: int) -> str:
    """A status as text (``3`` -> ``"Error"``)."""
    return _STATUS[status] if 0 <= status < len(_STATUS) else f"status {status}"


class Log(collections.deque):
    """The recent log messages of one instance: ``(status, category, text)`` tuples."""

    def recent(self, min_status: int = 0, n: int = 5) -> str:
        """The last ``n`` messages with status >= ``min_status``, joined."""
        msgs = [f"[{status_name(s)}] {m}" for s, _, m in self if s >= min_status]
        return " | ".join(msgs[-n:])


def plain_message(message: bytes | None) -> str:
    """A message of this project's FMUs as text: FMI 2.0 loggers receive a printf format, in
    which the runtime doubles every ``%`` (a Python logger cannot read variadic arguments, so
    the FMU formats the message itself)."""
    return (message or b"").decode("utf-8", "replace").replace("%%", "%")


class Exchange(Protocol):
    """The three functions of a communication step, called by the stepping loop as
    ``get_real(component, vr, n, buf)``, ``set_real(component, vr, n, buf)`` and
    ``do_step(component, t, h, no_set_prior)`` with ctypes arguments; ``component`` is what they
    take.  An FMI 2.0 binding's are the FMU's own C functions (the compiled loop calls them
    directly); an FMI 3.0 binding's are callables that also describe themselves to the compiled
    loop (``fastloop``)."""

    component: Any
    get_real: Any
    set_real: Any
    do_step: Any


class Binding(Protocol):
    """One FMI instance of one version (see the module docstring)."""

    version: int
    interface: str
    log: Log
    exchange: Exchange

    def setup_experiment(self, t0: float, t_stop: float | None) -> int: ...
    def enter_initialization_mode(self) -> int: ...
    def exit_initialization_mode(self) -> int: ...
    def terminate(self) -> int: ...
    def reset(self) -> int: ...
    def free(self) -> None: ...
    def get_reals(self, vr: Any, n: int, buf: Any) -> int: ...
    def set_reals(self, vr: Any, n: int, buf: Any) -> int: ...
    def set_typed(self, type_name: str, vrs: list[int], values: list) -> int: ...
    def get_typed(self, type_name: str, vrs: list[int]) -> tuple[int, list]: ...
    def set_debug_logging(self, on: bool) -> int: ...
    # Model Exchange
    def set_time(self, t: float) -> int: ...
    def set_continuous_states(self, x: Any, n: int) -> int: ...
    def get_continuous_states(self, x: Any, n: int) -> int: ...
    def get_derivatives(self, dx: Any, n: int) -> int: ...
    def get_event_indicators(self, z: Any, n: int) -> int: ...
    def get_nominals(self, x: Any, n: int) -> int: ...
    def enter_event_mode(self) -> int: ...
    def enter_continuous_time_mode(self) -> int: ...
    def update_discrete_states(self) -> tuple[int, bool]: ...
    def completed_integrator_step(self) -> tuple[int, bool]: ...


def load_library(path: str) -> ctypes.CDLL:
    """The FMU's shared library, loaded on its own (``RTLD_LOCAL``: two FMUs never share a symbol)."""
    return ctypes.CDLL(path, mode=ctypes.RTLD_LOCAL)
