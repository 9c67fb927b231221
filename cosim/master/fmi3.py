"""The FMI 3.0 binding: one instance of an FMI 3.0 FMU, Co-Simulation or Model Exchange.

Every call is the FMI 3.0 one (``fmi3InstantiateCoSimulation``, ``fmi3GetFloat64``,
``fmi3DoStep``, ...), through ctypes on the FMU's C functions.  The master names variables by
the scalar view (:func:`cosim.master.fmu.scalar_view`): element ``j`` of the array with value
reference ``a`` is ``(a << ELEMENT_BITS) | j``.  A read of scalar-view references reads each
array named once and picks the elements (``_Plan``); a write writes whole arrays, the
elements not named keeping the values this binding last wrote to them (their start values after
instantiation and reset).  When the references name whole arrays in order, the values go
straight between the master's buffer and the FMU, with no copy.

The exchange of the stepping loop (``Fmi3Binding.exchange``) are callables with the
signature of the FMI 2.0 functions the loop calls (``(component, vr, n, buf)``,
``(component, t, h, no_set_prior)``), named after the FMI 3.0 function they call, that also
describe themselves to the compiled loop (``fastloop``: the address of ``fmi3GetFloat64`` /
``fmi3SetFloat64`` / ``fmi3DoStep``, the array value references and the gather buffer), which
then calls the FMI 3.0 functions directly.

The log: ``logMessage`` is a closure over this binding's :class:`~cosim.master.fmi_api.Log`.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

from cosim.master.fmi_api import CO_SIMULATION, ELEMENT_BITS, MODEL_EXCHANGE, Log, load_library

_c = ctypes
_MASK = (1 << ELEMENT_BITS) - 1

#: The C type of each FMI 3.0 value type the binding reads and writes, and its functions.
_TYPES = {"Float64": (_c.c_double, "Float64"), "Real": (_c.c_double, "Float64"),
          "Boolean": (_c.c_bool, "Boolean"), "Enumeration": (_c.c_int64, "Int64"),
          "Int64": (_c.c_int64, "Int64")}


class _Plan:
    """A read or write of the scalar-view references ``key``: the arrays they name (each once,
    in order of first appearance), their value references and element count, and for each
    reference its position among the arrays' elements (``picks``).  ``direct``: the references
    are the arrays' elements in order, so the master's buffer is the FMU's."""

    def __init__(self, key: tuple[int, ...], sizes: dict[int, int], ctype) -> None:
        self.key = key
        arrays = list(dict.fromkeys(r >> ELEMENT_BITS for r in key))
        offset, at = {}, 0
        for a in arrays:
            offset[a] = at
            at += sizes[a]
        self.arrays = arrays
        self.vr = (_c.c_uint32 * max(len(arrays), 1))(*arrays)
        self.n_arrays = len(arrays)
        self.n_values = at
        self.picks = [offset[r >> ELEMENT_BITS] + (r & _MASK) for r in key]
        self.direct = self.picks == list(range(at))
        self.tmp = (ctype * max(at, 1))()
        self.c_picks = (_c.c_longlong * max(len(self.picks), 1))(*self.picks)


class _Call:
    """An exchange function of the stepping loop (module docstring)."""

    def __init__(self, binding: Fmi3Binding, kind: str) -> None:
        self.binding = binding
        self.kind = kind
        self.__name__ = {"get": "fmi3GetFloat64", "set": "fmi3SetFloat64", "step": "fmi3DoStep"}[kind]

    def __call__(self, component, *args) -> int:
        b = self.binding
        if self.kind == "get":
            return b.get_reals(*args)
        if self.kind == "set":
            return b.set_reals(*args)
        t, h, _ = args
        return b.do_step(t, h)

    def fastloop(self, vr=None, n=0) -> dict[str, Any]:
        """What the compiled loop calls instead: the FMI 3.0 function's address and, for a read
        or write, the plan of ``vr[:n]`` (its arrays, their element count, the gather buffer
        and the picks; no buffer when direct)."""
        b = self.binding
        fn = b.raw[self.__name__]
        out: dict[str, Any] = {"version": 3, "fn": _c.cast(fn, _c.c_void_p).value}
        if self.kind != "step":
            plan = b.plan(tuple(vr[:int(getattr(n, "value", n))]), "Float64")
            if self.kind == "set":
                b.fill_from_shadow(plan)
            out.update(plan=plan, vr=plan.vr, n_arrays=plan.n_arrays, n_values=plan.n_values,
                       tmp=None if plan.direct else plan.tmp, picks=plan.c_picks, n_picks=len(plan.picks))
        return out


class _Exchange:
    def __init__(self, binding: Fmi3Binding) -> None:
        self.component = _c.c_void_p(binding.component)
        self.get_real = _Call(binding, "get")
        self.set_real = _Call(binding, "set")
        self.do_step = _Call(binding, "step")


def _scalar_view(md) -> tuple[dict[int, int], dict[int, list]]:
    """Per array value reference: its number of elements and their start values (0 when none),
    from the scalar view's variables (one per element)."""
    sizes: dict[int, int] = {}
    starts: dict[int, list] = {}
    for v in md.modelVariables:
        a = v.valueReference >> ELEMENT_BITS
        sizes[a] = sizes.get(a, 0) + 1
        starts.setdefault(a, []).append(v.start if v.start is not None else 0)
    return sizes, starts


def _functions(dll, log_callback) -> dict[str, Any]:
    """The FMI 3.0 functions the binding calls, by name, with their C argument and result types."""
    p, sz, d, b = _c.c_void_p, _c.c_size_t, _c.c_double, _c.c_bool
    vrs = _c.POINTER(_c.c_uint32)
    f = {}
    for fname, args, res in (
        ("fmi3InstantiateCoSimulation", [_c.c_char_p, _c.c_char_p, _c.c_char_p, b, b, b, b, vrs, sz, p,
                                         log_callback, p], p),
        ("fmi3InstantiateModelExchange", [_c.c_char_p, _c.c_char_p, _c.c_char_p, b, b, p, log_callback], p),
        ("fmi3FreeInstance", [p], None),
        ("fmi3SetDebugLogging", [p, b, sz, p], _c.c_int),
        ("fmi3EnterInitializationMode", [p, b, d, d, b, d], _c.c_int),
        ("fmi3ExitInitializationMode", [p], _c.c_int),
        ("fmi3Terminate", [p], _c.c_int),
        ("fmi3Reset", [p], _c.c_int),
        ("fmi3GetFloat64", [p, p, sz, p, sz], _c.c_int),
        ("fmi3SetFloat64", [p, p, sz, p, sz], _c.c_int),
        ("fmi3GetBoolean", [p, p, sz, p, sz], _c.c_int),
        ("fmi3SetBoolean", [p, p, sz, p, sz], _c.c_int),
        ("fmi3GetInt64", [p, p, sz, p, sz], _c.c_int),
        ("fmi3SetInt64", [p, p, sz, p, sz], _c.c_int),
        ("fmi3DoStep", [p, d, d, b, p, p, p, p], _c.c_int),
        ("fmi3SetTime", [p, d], _c.c_int),
        ("fmi3SetContinuousStates", [p, p, sz], _c.c_int),
        ("fmi3GetContinuousStates", [p, p, sz], _c.c_int),
        ("fmi3GetContinuousStateDerivatives", [p, p, sz], _c.c_int),
        ("fmi3GetEventIndicators", [p, p, sz], _c.c_int),
        ("fmi3GetNominalsOfContinuousStates", [p, p, sz], _c.c_int),
        ("fmi3EnterEventMode", [p], _c.c_int),
        ("fmi3EnterContinuousTimeMode", [p], _c.c_int),
        ("fmi3UpdateDiscreteStates", [p, p, p, p, p, p, p], _c.c_int),
        ("fmi3CompletedIntegratorStep", [p, b, p, p], _c.c_int),
    ):
        fn = dll[fname]
        fn.argtypes, fn.restype = args, res
        f[fname] = fn
    return f


class Fmi3Binding:
    """One FMI 3.0 instance (:class:`cosim.master.fmi_api.Binding`); the parameters are those of
    :class:`cosim.master.fmi2.Fmi2Binding`.

    Raises
    ------
    OSError
        The shared library does not load.
    RuntimeError
        The instantiate function returned NULL (the message is in ``log``).
    """

    version = 3

    CALLS = {"setup_experiment": "fmi3EnterInitializationMode",
             "enter_initialization_mode": "fmi3EnterInitializationMode",
             "exit_initialization_mode": "fmi3ExitInitializationMode", "terminate": "fmi3Terminate",
             "reset": "fmi3Reset", "get_reals": "fmi3GetFloat64", "set_reals": "fmi3SetFloat64",
             "do_step": "fmi3DoStep", "set_time": "fmi3SetTime", "set_continuous_states": "fmi3SetContinuousStates",
             "get_continuous_states": "fmi3GetContinuousStates",
             "get_derivatives": "fmi3GetContinuousStateDerivatives",
             "get_event_indicators": "fmi3GetEventIndicators", "get_nominals": "fmi3GetNominalsOfContinuousStates",
             "enter_event_mode": "fmi3EnterEventMode", "enter_continuous_time_mode": "fmi3EnterContinuousTimeMode",
             "update_discrete_states": "fmi3UpdateDiscreteStates",
             "completed_integrator_step": "fmi3CompletedIntegratorStep",
             "Real": "fmi3SetFloat64", "Boolean": "fmi3SetBoolean", "Enumeration": "fmi3SetInt64",
             "Integer": "fmi3SetInt64"}

    def __init__(self, fmu, name: str, interface: str = CO_SIMULATION, debug_logging: bool = False,
                 log_size: int = 50) -> None:
        # local: fmpy.fmi3 takes about half a second to import, and only an FMI 3.0 instance needs it
        import fmpy
        from fmpy.fmi3 import fmi3LogMessageCallback

        self.interface = interface
        self.name = name
        self.log = Log(maxlen=log_size)
        md = fmu.description
        raw_md = getattr(md, "fmi3", md)
        mid = (raw_md.modelExchange if interface == MODEL_EXCHANGE else raw_md.coSimulation).modelIdentifier
        path = Path(fmu.unzipdir) / "binaries" / fmpy.platform_tuple / (mid + fmpy.sharedLibraryExtension)
        self.dll = load_library(str(path))
        log = self.log

        def log_message(env, status, category, message):  # noqa: ARG001 (FMI signature)
            log.append((int(status), (category or b"").decode("utf-8", "replace"),
                        (message or b"").decode("utf-8", "replace")))

        self._log_message = fmi3LogMessageCallback(log_message)  # alive as long as the instance
        self._sizes, self._starts = _scalar_view(md)
        self._plans: dict[tuple, _Plan] = {}
        self.reset_shadow()
        self._f = f = _functions(self.dll, fmi3LogMessageCallback)
        #: The FMI 3.0 functions the compiled loop calls, by name (fresh objects, no argtypes).
        self.raw = {fname: self.dll[fname] for fname in ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")}
        self._experiment = (False, 0.0, 0.0, False, 0.0)
        self._flags = tuple(_c.c_bool() for _ in range(6))
        self._last = _c.c_double()
        self._next_time = _c.c_double()
        resources = str(Path(fmu.unzipdir) / "resources").encode()
        if interface == MODEL_EXCHANGE:
            self.component = f["fmi3InstantiateModelExchange"](name.encode(), md.guid.encode(), resources, False,
                                                               debug_logging, None, self._log_message)
        else:
            self.component = f["fmi3InstantiateCoSimulation"](name.encode(), md.guid.encode(), resources, False,
                                                              debug_logging, False, False, None, 0, None,
                                                              self._log_message, None)
        if not self.component:
            raise RuntimeError(f"{self.CALLS['setup_experiment'].replace('EnterInitializationMode', 'Instantiate')}"
                               f" returned NULL; FMU log: {self.log.recent()}")
        if debug_logging:
            self.set_debug_logging(True)
        self.exchange = _Exchange(self)

    # -- the scalar view ---------------------------------------------------------------------

    def reset_shadow(self) -> None:
        """The values the binding assumes for every array: the start values (after
        instantiation and reset)."""
        self._shadow = {a: list(v) for a, v in self._starts.items()}
        for plan in self._plans.values():
            self.fill_from_shadow(plan)

    def plan(self, key: tuple[int, ...], type_name: str) -> _Plan:
        """The ``_Plan`` of the references ``key`` for values of ``type_name``."""
        plan = self._plans.get((key, type_name))
        if plan is None:
            plan = _Plan(key, self._sizes, _TYPES[type_name][0])
            self.fill_from_shadow(plan)
            self._plans[(key, type_name)] = plan
        return plan

    def fill_from_shadow(self, plan: _Plan) -> None:
        at = 0
        for a in plan.arrays:
            for x in self._shadow.get(a, [0.0] * self._sizes.get(a, 0)):
                plan.tmp[at] = x
                at += 1

    def _get(self, type_name: str, vr, n, buf) -> int:
        plan = self.plan(tuple(vr[:int(getattr(n, "value", n))]), type_name)
        fn = self._f[f"fmi3Get{_TYPES[type_name][1]}"]
        target = buf if plan.direct and type_name in ("Float64", "Real") else plan.tmp
        status = fn(self.component, plan.vr, plan.n_arrays, target, plan.n_values)
        if status <= 1 and target is plan.tmp:
            for i, j in enumerate(plan.picks):
                buf[i] = plan.tmp[j]
        return status

    def _set(self, type_name: str, vr, n, buf) -> int:
        plan = self.plan(tuple(vr[:int(getattr(n, "value", n))]), type_name)
        for i, j in enumerate(plan.picks):
            plan.tmp[j] = buf[i]
        fn = self._f[f"fmi3Set{_TYPES[type_name][1]}"]
        status = fn(self.component, plan.vr, plan.n_arrays, plan.tmp, plan.n_values)
        if status <= 1:
            at = 0
            for a in plan.arrays:
                self._shadow[a] = list(plan.tmp[at:at + self._sizes[a]])
                at += self._sizes[a]
        return status

    # -- the common calls --------------------------------------------------------------------

    def set_debug_logging(self, on: bool) -> int:
        return self._f["fmi3SetDebugLogging"](self.component, on, 0, None)

    def setup_experiment(self, t0: float, t_stop: float | None) -> int:
        """Records the start and stop time for ``enter_initialization_mode`` (FMI 3.0 passes
        them there)."""
        self._experiment = (False, 0.0, float(t0), t_stop is not None, float(t_stop or 0.0))
        return 0

    def enter_initialization_mode(self) -> int:
        return self._f["fmi3EnterInitializationMode"](self.component, *self._experiment)

    def exit_initialization_mode(self) -> int:
        return self._f["fmi3ExitInitializationMode"](self.component)

    def terminate(self) -> int:
        return self._f["fmi3Terminate"](self.component)

    def reset(self) -> int:
        status = self._f["fmi3Reset"](self.component)
        if status <= 1:
            self.reset_shadow()
        return status

    def free(self) -> None:
        if self.component:
            self._f["fmi3FreeInstance"](self.component)
            self.component = None
            self.exchange.component = _c.c_void_p()

    def get_reals(self, vr, n, buf) -> int:
        """``fmi3GetFloat64`` of scalar-view references (ctypes arrays: references, ``n``, values)."""
        return self._get("Float64", vr, n, buf)

    def set_reals(self, vr, n, buf) -> int:
        return self._set("Float64", vr, n, buf)

    def do_step(self, t, h) -> int:
        ev, term, early = self._flags[:3]
        return self._f["fmi3DoStep"](self.component, float(getattr(t, "value", t)), float(getattr(h, "value", h)),
                                     True, _c.byref(ev), _c.byref(term), _c.byref(early), _c.byref(self._last))

    def set_typed(self, type_name: str, vrs: list[int], values: list) -> int:
        n = len(vrs)
        ctype = _TYPES[type_name][0]
        buf = (ctype * max(n, 1))(*[bool(v) if ctype is _c.c_bool else (int(v) if ctype is _c.c_int64 else float(v))
                                    for v in values])
        return self._set(type_name, (_c.c_uint32 * max(n, 1))(*vrs), n, buf)

    def get_typed(self, type_name: str, vrs: list[int]) -> tuple[int, list]:
        n = len(vrs)
        buf = (_TYPES[type_name][0] * max(n, 1))()
        status = self._get(type_name, (_c.c_uint32 * max(n, 1))(*vrs), n, buf)
        return status, list(buf[:n])

    # -- Model Exchange ----------------------------------------------------------------------

    def set_time(self, t: float) -> int:
        return self._f["fmi3SetTime"](self.component, t)

    def set_continuous_states(self, x, n: int) -> int:
        return self._f["fmi3SetContinuousStates"](self.component, x, n)

    def get_continuous_states(self, x, n: int) -> int:
        return self._f["fmi3GetContinuousStates"](self.component, x, n)

    def get_derivatives(self, dx, n: int) -> int:
        return self._f["fmi3GetContinuousStateDerivatives"](self.component, dx, n)

    def get_event_indicators(self, z, n: int) -> int:
        return self._f["fmi3GetEventIndicators"](self.component, z, n)

    def get_nominals(self, x, n: int) -> int:
        return self._f["fmi3GetNominalsOfContinuousStates"](self.component, x, n)

    def enter_event_mode(self) -> int:
        return self._f["fmi3EnterEventMode"](self.component)

    def enter_continuous_time_mode(self) -> int:
        return self._f["fmi3EnterContinuousTimeMode"](self.component)

    def update_discrete_states(self) -> tuple[int, bool]:
        """``fmi3UpdateDiscreteStates``: (status, whether the continuous states were changed)."""
        need, term, nominals, values, defined = self._flags[:5]
        status = self._f["fmi3UpdateDiscreteStates"](self.component, _c.byref(need), _c.byref(term),
                                                     _c.byref(nominals), _c.byref(values), _c.byref(defined),
                                                     _c.byref(self._next_time))
        return status, bool(values.value)

    def completed_integrator_step(self) -> tuple[int, bool]:
        enter, term = self._flags[:2]
        status = self._f["fmi3CompletedIntegratorStep"](self.component, True, _c.byref(enter), _c.byref(term))
        return status, bool(enter.value)
