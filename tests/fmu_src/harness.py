"""One harness for the runtime tests: an instance of an FMI 2.0 or FMI 3.0 FMU, Co-Simulation or
Model Exchange, driven through the raw C entry points (ctypes, no importer in between that would
raise or hide a status), recording what the FMU logs.

Every test is written once and parametrised over :data:`APIS` (version, interface): names of
variables are the scalar element names of the FMI 2.0 FMUs (``x[1]``, ``q[2]``); an FMI 3.0
instance maps them onto its arrays (a read reads the array and picks the element; a write writes
the whole array, the other elements keeping what this harness last wrote, their start values at
first).  Function names in messages come from :func:`function` (``function(3, "GetReal")`` is
``"fmi3GetFloat64"``).

Calls that a test expects to succeed (:meth:`Instance.get`, :meth:`Instance.set`,
:meth:`Instance.initialize`, ...) raise :class:`CallFailed` with the status and the FMU's last
error otherwise; :func:`status` turns that back into the status code.
"""

from __future__ import annotations

import ctypes
import itertools
import zipfile
from ctypes import POINTER, byref, c_bool, c_char, c_char_p, c_double, c_int, c_int64, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
from fmpy import read_model_description

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
VERSIONS = (2, 3)
INTERFACES = ("cs", "me")
#: Every (version, interface) the runtime offers.
APIS = tuple((v, i) for v in VERSIONS for i in INTERFACES)
#: The Co-Simulation APIs.
CS_APIS = ((2, "cs"), (3, "cs"))

#: FMI 3.0 spellings of the functions whose FMI 2.0 and 3.0 names differ.
_FMI3_NAMES = {
    "GetReal": "GetFloat64", "SetReal": "SetFloat64", "GetInteger": "GetInt64", "SetInteger": "SetInt64",
    "GetFMUstate": "GetFMUState", "SetFMUstate": "SetFMUState", "FreeFMUstate": "FreeFMUState",
    "SerializedFMUstateSize": "SerializedFMUStateSize", "SerializeFMUstate": "SerializeFMUState",
    "DeSerializeFMUstate": "DeserializeFMUState", "GetDerivatives": "GetContinuousStateDerivatives",
    "NewDiscreteStates": "UpdateDiscreteStates", "SetupExperiment": "EnterInitializationMode",
}


def function(version: int, name: str) -> str:
    """The FMI function of ``version`` called ``name`` in FMI 2.0 (``"DoStep"`` -> ``fmi3DoStep``)."""
    return f"fmi2{name}" if version == 2 else f"fmi3{_FMI3_NAMES.get(name, name)}"


class CallFailed(Exception):
    """A call the test expected to succeed returned ``status``."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(f"status {status}: {message}")
        self.status = status


def status(call, *args, **kwargs) -> int:
    """Status code of a harness call (0 when it returned normally)."""
    try:
        result = call(*args, **kwargs)
    except CallFailed as exc:
        return exc.status
    return result if isinstance(result, int) and not isinstance(result, bool) else OK


def unzip(fmu: Path, where: Path) -> Path:
    """Extract ``fmu`` into ``where`` (once) and return the folder."""
    if not (where / "modelDescription.xml").exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(where)
    return where


def uints(values) -> ctypes.Array:
    return (c_uint * max(len(values), 1))(*values)


def doubles(values) -> ctypes.Array:
    return (c_double * max(len(values), 1))(*values)


class _Element:
    """Where an element name lives: the value reference of its variable, its offset there, the
    number of elements, the FMI type and the start value."""

    def __init__(self, vr: int, offset: int, size: int, type_: str, start) -> None:
        self.vr, self.offset, self.size, self.type, self.start = vr, offset, size, type_, start


def _start(type_: str, text):
    if text is None:
        return 0.0
    if type_ == "Boolean":
        return 1.0 if str(text).strip().lower() in ("true", "1") else 0.0
    return float(text)


class Instance:
    """One instance (module docstring).

    Parameters
    ----------
    unzipdir
        The extracted FMU.
    version, interface
        2 or 3; ``"cs"`` or ``"me"``.
    name
        Instance name.
    logging_on
        ``loggingOn`` at instantiation.
    token
        The GUID / instantiation token to pass (default: the model description's).
    instantiate
        Instantiate now (else call :meth:`instantiate`).
    """

    def __init__(self, unzipdir: Path, version: int = 2, interface: str = "cs", name: str = "instance",
                 logging_on: bool = False, token: str | None = None, instantiate: bool = True) -> None:
        self.version, self.interface, self.name = version, interface, name
        self.md = read_model_description(str(unzipdir))
        mid = (self.md.coSimulation or self.md.modelExchange).modelIdentifier
        folder = "linux64" if version == 2 else "x86_64-linux"
        self.dll = ctypes.CDLL(str(Path(unzipdir) / "binaries" / folder / f"{mid}.so"))
        self.token = token or self.md.guid
        self.messages: list[tuple[str, int, str, str]] = []
        self._elements: dict[str, _Element] = {}
        self._shadow: dict[int, list[float]] = {}
        self._index()
        self._callbacks = self._make_callbacks()
        self.c = None
        self._experiment = (False, 0.0, 0.0, False, 0.0)
        if instantiate:
            self.instantiate(logging_on)

    # -- set-up -----------------------------------------------------------------------------

    def _index(self) -> None:
        by_vr = {v.valueReference: v for v in self.md.modelVariables}
        for v in self.md.modelVariables:
            if self.version == 2:
                self._elements[v.name] = _Element(v.valueReference, 0, 1, v.type, _start(v.type, v.start))
                continue
            if v.type not in ("Float64", "Boolean", "Enumeration"):
                continue
            dims = [int(d.start) if d.start is not None else int(by_vr[d.valueReference].start)
                    for d in v.dimensions or []]
            index = list(itertools.product(*[range(1, e + 1) for e in dims])) if dims else [()]
            starts = str(v.start).split() if v.start is not None else [None]
            values = []
            for j, idx in enumerate(index):
                sub = f"[{','.join(map(str, idx))}]" if idx else ""
                name = f"der({v.name[4:-1]}{sub})" if v.name.startswith("der(") else f"{v.name}{sub}"
                start = _start(v.type, starts[j if len(starts) > 1 else 0])
                self._elements[name] = _Element(v.valueReference, j, len(index),
                                                "Real" if v.type == "Float64" else v.type, start)
                values.append(start)
            self._shadow[v.valueReference] = values
            self._elements.setdefault(v.name, _Element(v.valueReference, -1, len(index),
                                                       "Real" if v.type == "Float64" else v.type, None))

    def _make_callbacks(self):
        if self.version == 2:
            from fmpy import calloc, free
            from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                   fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

            def logger(env, instance_name, stat, category, message):
                self.messages.append((instance_name.decode(), stat, category.decode(),
                                      message.decode().replace("%%", "%")))

            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(logger)
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            return cb
        from fmpy.fmi3 import fmi3LogMessageCallback

        def log(env, stat, category, message):
            self.messages.append((self.name, stat, category.decode(), message.decode()))

        return fmi3LogMessageCallback(log)

    def instantiate(self, logging_on: bool = False, token: str | None = None, name: str | None = None,
                    interface: str | None = None):
        """Instantiate (again); the component, or None (the refusal is in :attr:`messages`)."""
        token = (token or self.token).encode()
        name_b = (self.name if name is None else name).encode()
        interface = interface or self.interface
        if self.version == 2:
            f = self.dll.fmi2Instantiate
            f.restype = c_void_p
            f.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
            self.c = f(name_b, 0 if interface == "me" else 1, token, b"", ctypes.addressof(self._callbacks),
                       0, int(logging_on))
        elif interface == "me":
            f = self.dll.fmi3InstantiateModelExchange
            f.restype = c_void_p
            f.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_void_p, type(self._callbacks)]
            self.c = f(name_b, token, b"", False, logging_on, None, self._callbacks)
        else:
            from fmpy.fmi3 import fmi3LogMessageCallback

            f = self.dll.fmi3InstantiateCoSimulation
            f.restype = c_void_p
            f.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, c_void_p, c_size_t,
                          c_void_p, fmi3LogMessageCallback, c_void_p]
            self.c = f(name_b, token, b"", False, logging_on, False, False, None, 0, None, self._callbacks, None)
        return self.c

    def fn(self, name: str):
        """The FMU's function ``name`` (FMI 2.0 spelling), returning an int."""
        f = getattr(self.dll, function(self.version, name))
        f.restype = c_int
        return f

    def __call__(self, name: str, *args) -> int:
        """``fmi<v><name>(instance, *args)`` with ctypes arguments, the status."""
        return self.fn(name)(c_void_p(self.c), *args)

    def _ok(self, st: int, what: str) -> int:
        if st > WARNING:
            raise CallFailed(st, f"{what}: {self.last_error()}")
        return st

    # -- messages ---------------------------------------------------------------------------

    def errors(self) -> list[str]:
        return [m[3] for m in self.messages if m[1] == ERROR]

    def last_error(self) -> str:
        errs = self.errors()
        return errs[-1] if errs else ""

    def f(self, name: str) -> str:
        """The name this instance's API gives FMI 2.0 function ``name`` (``"DoStep"``)."""
        return function(self.version, name)

    # -- life cycle -------------------------------------------------------------------------

    def setup(self, start_time: float = 0.0, stop_time: float | None = None) -> int:
        if self.version == 2:
            return self("SetupExperiment", c_int(0), c_double(0.0), c_double(start_time),
                        c_int(stop_time is not None), c_double(stop_time or 0.0))
        self._experiment = (False, 0.0, start_time, stop_time is not None, stop_time or 0.0)
        return OK

    def enter_init(self) -> int:
        if self.version == 2:
            return self("EnterInitializationMode")
        tol_def, tol, t0, stop_def, stop = self._experiment
        return self("EnterInitializationMode", c_bool(tol_def), c_double(tol), c_double(t0), c_bool(stop_def),
                    c_double(stop))

    def exit_init(self) -> int:
        return self("ExitInitializationMode")

    def initialize(self, start_time: float = 0.0, stop_time: float | None = None, **params) -> None:
        """Set up, set ``params``, enter and exit initialisation (Model Exchange: then the event
        update and Continuous-Time Mode)."""
        self._ok(self.setup(start_time, stop_time), "setup")
        if params:
            self.set(**params)
        self._ok(self.enter_init(), "enter initialisation")
        self._ok(self.exit_init(), "exit initialisation")
        if self.interface == "me":
            self._ok(self.new_discrete_states()[0], "event update")
            self._ok(self("EnterContinuousTimeMode"), "enter continuous-time mode")

    def terminate(self) -> int:
        return self("Terminate")

    def reset(self) -> int:
        st = self("Reset")
        if st <= WARNING:
            for e in self._elements.values():
                if e.offset >= 0 and self.version == 3:
                    self._shadow[e.vr][e.offset] = e.start
        return st

    def free(self) -> None:
        if self.c is not None:
            f = getattr(self.dll, f"fmi{self.version}FreeInstance")
            f.restype = None
            f(c_void_p(self.c))
            self.c = None

    # -- values -----------------------------------------------------------------------------

    def element(self, name: str) -> _Element:
        return self._elements[name]

    def type_of(self, name: str) -> str:
        return self._elements[name].type

    def _typed_call(self, kind: str, type_: str):
        suffix = {"Real": "Real", "Boolean": "Boolean", "Enumeration": "Integer", "Integer": "Integer"}[type_]
        return kind + suffix

    def _buffer(self, type_: str, n: int):
        if type_ == "Real":
            return (c_double * max(n, 1))()
        if self.version == 2:
            return (c_int * max(n, 1))()
        return ((c_bool if type_ == "Boolean" else c_int64) * max(n, 1))()

    def get_status(self, *names: str) -> tuple[int, np.ndarray]:
        """Read the element names; (status, values as floats)."""
        out = np.zeros(len(names))
        groups: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            groups.setdefault(self.type_of(n), []).append(i)
        for type_, idx in groups.items():
            if self.version == 2:
                refs = [self._elements[names[i]].vr for i in idx]
                buf = self._buffer(type_, len(refs))
                st = self(self._typed_call("Get", type_), uints(refs), c_size_t(len(refs)), buf)
                if st > WARNING:
                    return st, out
                out[idx] = [float(v) for v in buf[:len(refs)]]
                continue
            arrays = list(dict.fromkeys(self._elements[names[i]].vr for i in idx))
            sizes = [len(self._shadow[a]) for a in arrays]
            total = sum(sizes)
            buf = self._buffer(type_, total)
            st = self(self._typed_call("Get", type_), uints(arrays), c_size_t(len(arrays)), buf, c_size_t(total))
            if st > WARNING:
                return st, out
            offsets = dict(zip(arrays, np.cumsum([0, *sizes[:-1]])))
            for i in idx:
                e = self._elements[names[i]]
                out[i] = float(buf[offsets[e.vr] + e.offset])
        return OK, out

    def get(self, *names: str) -> np.ndarray:
        st, values = self.get_status(*names)
        self._ok(st, f"get {names}")
        return values

    def set_status(self, values: dict) -> int:
        """Write ``{element name: value}``; the status."""
        groups: dict[str, list[str]] = {}
        for n in values:
            groups.setdefault(self.type_of(n), []).append(n)
        for type_, names in groups.items():
            if self.version == 2:
                refs = [self._elements[n].vr for n in names]
                vals = [values[n] for n in names]
                buf = self._buffer(type_, len(refs))
                for i, v in enumerate(vals):
                    buf[i] = v if type_ == "Real" else int(v)
                st = self(self._typed_call("Set", type_), uints(refs), c_size_t(len(refs)), buf)
            else:
                arrays = list(dict.fromkeys(self._elements[n].vr for n in names))
                new = {a: list(self._shadow[a]) for a in arrays}
                for n in names:
                    e = self._elements[n]
                    new[e.vr][e.offset] = values[n]
                flat = [x for a in arrays for x in new[a]]
                buf = self._buffer(type_, len(flat))
                for i, v in enumerate(flat):
                    buf[i] = v if type_ == "Real" else (bool(v) if type_ == "Boolean" else int(v))
                st = self(self._typed_call("Set", type_), uints(arrays), c_size_t(len(arrays)), buf,
                          c_size_t(len(flat)))
                if st <= WARNING:
                    self._shadow.update(new)
            if st > WARNING:
                return st
        return OK

    def set(self, **values) -> None:
        self._ok(self.set_status(values), f"set {values}")

    def set_names(self, names, values) -> None:
        self._ok(self.set_status(dict(zip(names, values))), f"set {list(names)}")

    def time(self) -> float:
        """The FMU's time: FMI 2.0 Co-Simulation fmi2LastSuccessfulTime, else the time variable
        (FMI 3.0) or the time last set (FMI 2.0 Model Exchange)."""
        if self.version == 2 and self.interface == "cs":
            value = c_double()
            self._ok(self.fn("GetRealStatus")(c_void_p(self.c), c_int(2), byref(value)), "time")
            return value.value
        if self.version == 3:
            return float(self.get("time")[0])
        return self._me_time

    # -- stepping ---------------------------------------------------------------------------

    def step(self, t: float, h: float) -> int:
        """Co-Simulation: one doStep, its status.  Model Exchange: one RK4 step of the states
        by the harness (set time, set states, get derivatives), the worst status."""
        if self.interface == "me":
            return self.me_rk4(t, h)
        if self.version == 2:
            return self("DoStep", c_double(t), c_double(h), c_int(1))
        flags = (c_bool(), c_bool(), c_bool())
        last = c_double()
        return self("DoStep", c_double(t), c_double(h), c_bool(True), byref(flags[0]), byref(flags[1]),
                    byref(flags[2]), byref(last))

    _me_time = 0.0

    def n_states(self) -> int:
        """The number of continuous states (of the der(...) elements)."""
        return sum(1 for n, e in self._elements.items() if n.startswith("der(") and e.offset >= 0)

    def states(self) -> tuple[int, np.ndarray]:
        n = self.n_states()
        x = doubles([0.0] * n)
        st = self("GetContinuousStates", x, c_size_t(n))
        return st, np.array(x[:n])

    def derivatives(self) -> tuple[int, np.ndarray]:
        n = self.n_states()
        dx = doubles([0.0] * n)
        st = self("GetDerivatives", dx, c_size_t(n))
        return st, np.array(dx[:n])

    def set_time(self, t: float) -> int:
        self._me_time = t
        return self("SetTime", c_double(t))

    def set_states(self, x) -> int:
        return self("SetContinuousStates", doubles(list(x)), c_size_t(len(x)))

    def event_indicators(self, n: int) -> tuple[int, np.ndarray]:
        z = doubles([0.0] * n)
        st = self("GetEventIndicators", z, c_size_t(n))
        return st, np.array(z[:n])

    def new_discrete_states(self) -> tuple[int, bool]:
        """The event update (FMI 2.0 fmi2NewDiscreteStates, FMI 3.0 fmi3UpdateDiscreteStates):
        (status, whether the FMU changed its continuous states)."""
        if self.version == 2:
            from fmpy.fmi2 import fmi2EventInfo

            info = fmi2EventInfo()
            st = self("NewDiscreteStates", byref(info))
            return st, bool(info.valuesOfContinuousStatesChanged)
        flags = [c_bool() for _ in range(5)]
        nxt = c_double()
        st = self("NewDiscreteStates", *[byref(f) for f in flags], byref(nxt))
        return st, bool(flags[3].value)

    def me_rk4(self, t: float, h: float) -> int:
        """One classical RK4 step of the Model Exchange states from ``t`` (the modes held)."""
        worst = OK
        st, x = self.states()
        worst = max(worst, st)
        ks = []
        for c, dt in ((0.0, 0.0), (0.5, 0.5 * h), (0.5, 0.5 * h), (1.0, h)):
            xs = x if not ks else x + dt * ks[-1]
            worst = max(worst, self.set_time(t + c * h), self.set_states(xs))
            st, k = self.derivatives()
            worst = max(worst, st)
            ks.append(k)
        worst = max(worst, self.set_time(t + h),
                    self.set_states(x + h / 6.0 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])))
        return worst

    # -- FMU states -------------------------------------------------------------------------

    def get_state(self, state: c_void_p | None = None) -> c_void_p:
        state = state if state is not None else c_void_p()
        self._ok(self("GetFMUstate", byref(state)), "get FMU state")
        return state

    def set_state(self, state) -> int:
        return self._ok(self("SetFMUstate", state), "set FMU state")

    def free_state(self, state) -> int:
        return self._ok(self("FreeFMUstate", byref(state)), "free FMU state")

    def serialize(self, state) -> bytes:
        size = c_size_t()
        self._ok(self("SerializedFMUstateSize", state, byref(size)), "size")
        buf = (c_char * size.value)()
        self._ok(self("SerializeFMUstate", state, buf, size), "serialize")
        return bytes(buf.raw)

    def deserialize(self, blob: bytes) -> c_void_p:
        buf = (c_char * max(len(blob), 1)).from_buffer_copy(blob or b"\0")
        state = c_void_p()
        self._ok(self("DeSerializeFMUstate", buf, c_size_t(len(blob)), byref(state)), "deserialize")
        return state

    # -- derivatives ------------------------------------------------------------------------

    def directional(self, unknowns: list[str], knowns: list[str], seed) -> np.ndarray:
        """d(unknowns)/d(knowns) . seed, by element names (FMI 3.0: whole arrays only)."""
        if self.version == 2:
            u = [self._elements[n].vr for n in unknowns]
            k = [self._elements[n].vr for n in knowns]
            out = doubles([0.0] * len(u))
            self._ok(self("GetDirectionalDerivative", uints(u), c_size_t(len(u)), uints(k), c_size_t(len(k)),
                          doubles(list(seed)), out), "directional derivative")
            return np.array(out[:len(u)])
        u = [self._elements[n].vr for n in unknowns]
        k = [self._elements[n].vr for n in knowns]
        n_u = sum(self._elements[n].size for n in unknowns)
        out = doubles([0.0] * n_u)
        self._ok(self("GetDirectionalDerivative", uints(u), c_size_t(len(u)), uints(k), c_size_t(len(k)),
                      doubles(list(seed)), c_size_t(len(seed)), out, c_size_t(n_u)), "directional derivative")
        return np.array(out[:n_u])


__all__ = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "APIS", "CS_APIS", "VERSIONS", "INTERFACES",
           "CallFailed", "Instance", "function", "status", "unzip", "uints", "doubles", "c_char_p", "c_size_t",
           "c_double", "c_bool", "c_int", "byref", "c_void_p", "POINTER"]
