"""The FMI 2.0 binding: one instance of an FMI 2.0 FMU, Co-Simulation or Model Exchange.

The calls go straight to the FMU's C functions through ctypes (FMPy's type definitions of the
standard's headers, no FMPy wrapper: its methods raise on a status, the master wants the
status).  The exchange functions of the stepping loop are the FMU's own ``fmi2GetReal``,
``fmi2SetReal`` and ``fmi2DoStep`` without ``argtypes`` (ctypes then skips its per-argument
conversion, about half the cost of a call; every argument must be a ctypes object of the exact
C type), which the compiled loop calls through their addresses.

The log: the instance's callback structure carries a logger that is a closure over this
binding's :class:`~cosim.master.fmi_api.Log`, so each instance gets its own messages.  This
project's FMUs format their messages themselves (``%`` doubled for the printf format the
logger receives); a message of another FMU that relies on variadic arguments is recorded with
its format unexpanded.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.master.fmi_api import CO_SIMULATION, MODEL_EXCHANGE, Log, load_library, plain_message

_c = ctypes


@dataclass
class _Exchange:
    component: Any
    get_real: Any
    set_real: Any
    do_step: Any


class Fmi2Binding:
    """One FMI 2.0 instance (:class:`cosim.master.fmi_api.Binding`).

    Parameters
    ----------
    fmu
        The loaded file (:class:`cosim.master.fmu.FMUFile`).
    name
        Instance name.
    interface
        ``"co-simulation"`` or ``"model-exchange"``.
    debug_logging
        ``loggingOn``, and every log category switched on.
    log_size
        How many recent messages ``log`` keeps.

    Raises
    ------
    OSError
        The shared library does not load.
    RuntimeError
        ``fmi2Instantiate`` returned NULL (the message is in ``log``).
    """

    version = 2

    def __init__(self, fmu, name: str, interface: str = CO_SIMULATION, debug_logging: bool = False,
                 log_size: int = 50) -> None:
        import fmpy
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.interface = interface
        self.name = name
        self.log = Log(maxlen=log_size)
        md = fmu.description
        mid = (md.modelExchange if interface == MODEL_EXCHANGE else md.coSimulation).modelIdentifier
        path = Path(fmu.unzipdir) / "binaries" / fmpy.platform / (mid + fmpy.sharedLibraryExtension)
        self.dll = load_library(str(path))
        log = self.log

        def logger(env, instance_name, status, category, message):  # noqa: ARG001 (FMI signature)
            log.append((int(status), (category or b"").decode("utf-8", "replace"), plain_message(message)))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keeps the thunks alive as long as the instance
        self._f = {}
        for fname, args, res in (
            ("fmi2Instantiate", [_c.c_char_p, _c.c_int, _c.c_char_p, _c.c_char_p,
                                 _c.POINTER(fmi2CallbackFunctions), _c.c_int, _c.c_int], _c.c_void_p),
            ("fmi2FreeInstance", [_c.c_void_p], None),
            ("fmi2SetDebugLogging", [_c.c_void_p, _c.c_int, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2SetupExperiment", [_c.c_void_p, _c.c_int, _c.c_double, _c.c_double, _c.c_int, _c.c_double],
             _c.c_int),
            ("fmi2EnterInitializationMode", [_c.c_void_p], _c.c_int),
            ("fmi2ExitInitializationMode", [_c.c_void_p], _c.c_int),
            ("fmi2Terminate", [_c.c_void_p], _c.c_int),
            ("fmi2Reset", [_c.c_void_p], _c.c_int),
            ("fmi2GetReal", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2SetReal", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2GetInteger", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2SetInteger", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2GetBoolean", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
            ("fmi2SetBoolean", [_c.c_void_p, _c.c_void_p, _c.c_size_t, _c.c_void_p], _c.c_int),
        ):
            fn = self.dll[fname]
            fn.argtypes, fn.restype = args, res
            self._f[fname] = fn
        resources = (Path(fmu.unzipdir) / "resources").as_uri()
        self.component = self._f["fmi2Instantiate"](
            name.encode(), 0 if interface == MODEL_EXCHANGE else 1, md.guid.encode(), resources.encode(),
            _c.byref(cb), 0, 1 if debug_logging else 0)
        if not self.component:
            raise RuntimeError(f"fmi2Instantiate returned NULL; FMU log: {self.log.recent()}")
        if debug_logging:
            self.set_debug_logging(True)
        raw = {}
        for fname in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"):
            fn = self.dll[fname]  # a fresh function object, not the one with argtypes
            fn.restype = _c.c_int
            fn.argtypes = None
            raw[fname] = fn
        #: The stepping loop's functions (see the module docstring).
        self.exchange = _Exchange(_c.c_void_p(self.component), raw["fmi2GetReal"], raw["fmi2SetReal"],
                                  raw["fmi2DoStep"])
        if interface == MODEL_EXCHANGE:
            self._model_exchange_functions()

    #: The FMI function behind each operation, for messages.
    CALLS = {"setup_experiment": "fmi2SetupExperiment", "enter_initialization_mode": "fmi2EnterInitializationMode",
             "exit_initialization_mode": "fmi2ExitInitializationMode", "terminate": "fmi2Terminate",
             "reset": "fmi2Reset", "get_reals": "fmi2GetReal", "set_reals": "fmi2SetReal",
             "do_step": "fmi2DoStep", "set_time": "fmi2SetTime", "set_continuous_states": "fmi2SetContinuousStates",
             "get_continuous_states": "fmi2GetContinuousStates", "get_derivatives": "fmi2GetDerivatives",
             "get_event_indicators": "fmi2GetEventIndicators", "get_nominals": "fmi2GetNominalsOfContinuousStates",
             "enter_event_mode": "fmi2EnterEventMode", "enter_continuous_time_mode": "fmi2EnterContinuousTimeMode",
             "update_discrete_states": "fmi2NewDiscreteStates",
             "completed_integrator_step": "fmi2CompletedIntegratorStep",
             "Real": "fmi2SetReal", "Boolean": "fmi2SetBoolean", "Integer": "fmi2SetInteger",
             "Enumeration": "fmi2SetInteger"}

    def _model_exchange_functions(self) -> None:
        from fmpy.fmi2 import fmi2EventInfo

        self._event_info = fmi2EventInfo()
        self._flags = (_c.c_int(), _c.c_int())
        for fname, args in (
            ("fmi2SetTime", [_c.c_void_p, _c.c_double]),
            ("fmi2SetContinuousStates", [_c.c_void_p, _c.c_void_p, _c.c_size_t]),
            ("fmi2GetContinuousStates", [_c.c_void_p, _c.c_void_p, _c.c_size_t]),
            ("fmi2GetDerivatives", [_c.c_void_p, _c.c_void_p, _c.c_size_t]),
            ("fmi2GetEventIndicators", [_c.c_void_p, _c.c_void_p, _c.c_size_t]),
            ("fmi2GetNominalsOfContinuousStates", [_c.c_void_p, _c.c_void_p, _c.c_size_t]),
            ("fmi2EnterEventMode", [_c.c_void_p]),
            ("fmi2EnterContinuousTimeMode", [_c.c_void_p]),
            ("fmi2NewDiscreteStates", [_c.c_void_p, _c.c_void_p]),
            ("fmi2CompletedIntegratorStep", [_c.c_void_p, _c.c_int, _c.c_void_p, _c.c_void_p]),
        ):
            fn = self.dll[fname]
            fn.argtypes, fn.restype = args, _c.c_int
            self._f[fname] = fn

    # -- the common calls --------------------------------------------------------------------

    def set_debug_logging(self, on: bool) -> int:
        """``fmi2SetDebugLogging(on)`` for every category."""
        return self._f["fmi2SetDebugLogging"](self.component, 1 if on else 0, 0, None)

    def setup_experiment(self, t0: float, t_stop: float | None) -> int:
        return self._f["fmi2SetupExperiment"](self.component, 0, 0.0, float(t0), t_stop is not None,
                                              float(t_stop or 0.0))

    def enter_initialization_mode(self) -> int:
        return self._f["fmi2EnterInitializationMode"](self.component)

    def exit_initialization_mode(self) -> int:
        return self._f["fmi2ExitInitializationMode"](self.component)

    def terminate(self) -> int:
        return self._f["fmi2Terminate"](self.component)

    def reset(self) -> int:
        return self._f["fmi2Reset"](self.component)

    def free(self) -> None:
        if self.component:
            self._f["fmi2FreeInstance"](self.component)
            self.component = None
            self.exchange.component = _c.c_void_p()

    def get_reals(self, vr, n, buf) -> int:
        """``fmi2GetReal`` of ctypes arrays (value references, ``n``, values)."""
        return self._f["fmi2GetReal"](self.component, vr, n, buf)

    def set_reals(self, vr, n, buf) -> int:
        return self._f["fmi2SetReal"](self.component, vr, n, buf)

    def set_typed(self, type_name: str, vrs: list[int], values: list) -> int:
        """Set variables of one FMI 2.0 type (``"Real"``, ``"Integer"``, ``"Enumeration"``,
        ``"Boolean"``) to Python values."""
        n = len(vrs)
        refs = (_c.c_uint * max(n, 1))(*vrs)
        if type_name == "Real":
            return self.set_reals(refs, n, (_c.c_double * max(n, 1))(*[float(v) for v in values]))
        ints = (_c.c_int * max(n, 1))(*[int(v) for v in values])
        fname = "fmi2SetBoolean" if type_name == "Boolean" else "fmi2SetInteger"
        return self._f[fname](self.component, refs, n, ints)

    def get_typed(self, type_name: str, vrs: list[int]) -> tuple[int, list]:
        n = len(vrs)
        refs = (_c.c_uint * max(n, 1))(*vrs)
        if type_name == "Real":
            out = (_c.c_double * max(n, 1))()
            return self.get_reals(refs, n, out), list(out[:n])
        out = (_c.c_int * max(n, 1))()
        fname = "fmi2GetBoolean" if type_name == "Boolean" else "fmi2GetInteger"
        status = self._f[fname](self.component, refs, n, out)
        return status, [bool(v) if type_name == "Boolean" else int(v) for v in out[:n]]

    # -- Model Exchange ----------------------------------------------------------------------

    def set_time(self, t: float) -> int:
        return self._f["fmi2SetTime"](self.component, t)

    def set_continuous_states(self, x, n: int) -> int:
        return self._f["fmi2SetContinuousStates"](self.component, x, n)

    def get_continuous_states(self, x, n: int) -> int:
        return self._f["fmi2GetContinuousStates"](self.component, x, n)

    def get_derivatives(self, dx, n: int) -> int:
        return self._f["fmi2GetDerivatives"](self.component, dx, n)

    def get_event_indicators(self, z, n: int) -> int:
        return self._f["fmi2GetEventIndicators"](self.component, z, n)

    def get_nominals(self, x, n: int) -> int:
        return self._f["fmi2GetNominalsOfContinuousStates"](self.component, x, n)

    def enter_event_mode(self) -> int:
        return self._f["fmi2EnterEventMode"](self.component)

    def enter_continuous_time_mode(self) -> int:
        return self._f["fmi2EnterContinuousTimeMode"](self.component)

    def update_discrete_states(self) -> tuple[int, bool]:
        """``fmi2NewDiscreteStates``: (status, whether the continuous states were changed)."""
        status = self._f["fmi2NewDiscreteStates"](self.component, _c.byref(self._event_info))
        return status, bool(self._event_info.valuesOfContinuousStatesChanged)

    def completed_integrator_step(self) -> tuple[int, bool]:
        """``fmi2CompletedIntegratorStep``: (status, whether the FMU asks for an event)."""
        enter, term = self._flags
        status = self._f["fmi2CompletedIntegratorStep"](self.component, 1, _c.byref(enter), _c.byref(term))
        return status, bool(enter.value)
