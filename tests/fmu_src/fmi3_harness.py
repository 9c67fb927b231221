"""Build and drive the FMI 3.0 FMUs (plant and the four controllers of cosim.registry).

The FMUs are built once per test session into ``<basetemp>/fmus3`` (a second build of the same
spec is a cache hit of :func:`fmu_src.build_fmu`), the FMI 2.0 ones into ``<basetemp>/fmus2``.
:class:`Slave3` drives one instance through the raw ``fmi3*`` entry points (ctypes, no FMPy
wrapper that would raise), recording what the FMU logs.
"""

from __future__ import annotations

import ctypes
import zipfile
from ctypes import POINTER, byref, c_bool, c_char, c_double, c_int, c_size_t, c_uint32, c_uint64, c_void_p
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi3 import fmi3LogMessageCallback

from fmu_src import build_fmu

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
IDENTIFIERS = ("ManipulatorPlant", "ARNNController", "RBFNNController", "BacksteppingController",
               "PDController")


def built(tmp_path_factory, identifier: str, fmi_version: int = 3) -> Path:
    """The FMU of ``identifier`` (cosim.registry's default spec) for ``fmi_version``."""
    from cosim.registry import MODELS

    folder = tmp_path_factory.getbasetemp() / f"fmus{fmi_version}"
    return build_fmu(MODELS[identifier].spec(), folder, fmi_version=fmi_version)


def unzipped(tmp_path_factory, fmu: Path) -> Path:
    where = tmp_path_factory.getbasetemp() / f"unzip3_{fmu.stem}_{fmu.parent.name}"
    if not (where / "modelDescription.xml").exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(where)
    return where


def vrs(arr) -> object:
    return (c_uint32 * max(len(arr), 1))(*arr)


def doubles(arr) -> object:
    return (c_double * max(len(arr), 1))(*arr)


class Slave3:
    """One FMI 3.0 Co-Simulation instance on the raw entry points.

    ``messages`` holds ``(status, category, text)`` per log message; ``vr`` maps variable names
    to value references and ``size`` to their element counts.
    """

    def __init__(self, unzipdir: Path, name: str = "instance", token: str | None = None,
                 instantiate: bool = True, event_mode: bool = False, logging_on: bool = False) -> None:
        self.md = read_model_description(str(unzipdir))
        mid = self.md.coSimulation.modelIdentifier
        self.dll = ctypes.CDLL(str(unzipdir / "binaries" / "x86_64-linux" / f"{mid}.so"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.size = {}
        by_vr = {v.valueReference: v for v in self.md.modelVariables}
        for v in self.md.modelVariables:
            n = 1
            for d in v.dimensions or []:
                n *= int(d.start) if d.start is not None else int(by_vr[d.valueReference].start)
            self.size[v.name] = n
        self.messages: list[tuple[int, str, str]] = []

        def log(env, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._log = fmi3LogMessageCallback(log)
        f = self.dll.fmi3InstantiateCoSimulation
        f.restype = c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, c_bool, c_bool, c_bool, c_bool,
                      POINTER(c_uint32), c_size_t, c_void_p, fmi3LogMessageCallback, c_void_p]
        self.token = token or self.md.guid
        self.c = None
        if instantiate:
            self.c = f(name.encode(), self.token.encode(), b"", False, logging_on, event_mode, False,
                       None, 0, None, self._log, None)

    def __call__(self, function: str, *args) -> int:
        """``fmi3<function>(instance, *args)``, status as int."""
        fn = getattr(self.dll, f"fmi3{function}")
        fn.restype = c_int
        return fn(c_void_p(self.c), *args)

    # -- shorthands -------------------------------------------------------------------------
    def get(self, *names: str) -> np.ndarray:
        n = sum(self.size[k] for k in names)
        out = (c_double * max(n, 1))()
        st = self("GetFloat64", vrs([self.vr[k] for k in names]), c_size_t(len(names)), out, c_size_t(n))
        assert st == OK, self.last_error()
        return np.array(out[:n])

    def set_status(self, values: dict) -> int:
        names = list(values)
        flat = np.concatenate([np.atleast_1d(np.asarray(values[k], dtype=float)) for k in names])
        return self("SetFloat64", vrs([self.vr[k] for k in names]), c_size_t(len(names)),
                    doubles(flat), c_size_t(len(flat)))

    def set(self, **values) -> None:
        assert self.set_status(values) == OK, self.last_error()

    def enter_init(self, t0: float = 0.0, stop: float | None = None) -> int:
        return self("EnterInitializationMode", c_bool(False), c_double(0.0), c_double(t0),
                    c_bool(stop is not None), c_double(stop or 0.0))

    def initialize(self, t0: float = 0.0, stop: float | None = None, **params) -> None:
        if params:
            self.set(**params)
        assert self.enter_init(t0, stop) == OK, self.last_error()
        assert self("ExitInitializationMode") == OK, self.last_error()

    def step(self, t: float, h: float) -> tuple[int, float]:
        flags = (c_bool(), c_bool(), c_bool())
        last = c_double()
        st = self("DoStep", c_double(t), c_double(h), c_bool(True), byref(flags[0]), byref(flags[1]),
                  byref(flags[2]), byref(last))
        return st, last.value

    def errors(self) -> list[str]:
        return [m[2] for m in self.messages if m[0] == ERROR]

    def last_error(self) -> str:
        errs = self.errors()
        return errs[-1] if errs else ""

    # -- FMU state --------------------------------------------------------------------------
    def get_state(self, state=None) -> c_void_p:
        state = state if state is not None else c_void_p()
        assert self("GetFMUState", byref(state)) == OK, self.last_error()
        return state

    def serialize(self, state) -> bytes:
        size = c_size_t()
        assert self("SerializedFMUStateSize", state, byref(size)) == OK
        buf = (c_char * size.value)()
        assert self("SerializeFMUState", state, buf, size) == OK
        return bytes(buf.raw)

    def deserialize(self, blob: bytes) -> tuple[int, c_void_p]:
        buf = (c_char * max(len(blob), 1)).from_buffer_copy(blob or b"\0")
        state = c_void_p()
        st = self("DeserializeFMUState", buf, c_size_t(len(blob)), byref(state))
        return st, state

    def free(self) -> None:
        if self.c is not None:
            fn = self.dll.fmi3FreeInstance
            fn.restype = None
            fn(c_void_p(self.c))
            self.c = None


__all__ = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "IDENTIFIERS", "built", "unzipped", "Slave3",
           "vrs", "doubles", "c_uint64", "c_size_t", "c_double", "c_bool", "byref", "c_void_p"]
