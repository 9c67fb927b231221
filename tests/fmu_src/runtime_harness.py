"""Drive a built FMU through FMPy's low-level FMI 2.0 calls while recording its log.

FMPy raises :class:`fmpy.fmi1.FMICallException` for a status worse than fmi2Warning; the tests
use :func:`status` to get the code and :attr:`Slave.messages` to read what the FMU logged.
"""

from __future__ import annotations

import zipfile
from ctypes import byref, c_char, c_size_t, c_uint, c_double, cast, POINTER
from pathlib import Path

import numpy as np
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
)

from tests.shared_fmus import set_by_type

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def status(call, *args, **kwargs) -> int:
    """Status code of an FMPy call (0 when it returned normally)."""
    try:
        call(*args, **kwargs)
    except FMICallException as exc:
        return exc.status
    return OK


def unzip(fmu: Path, where: Path) -> Path:
    """Extract ``fmu`` into ``where`` (once) and return the folder."""
    if not (where / "modelDescription.xml").exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(where)
    return where


class Slave:
    """One instance of an extracted FMU with a recording logger.

    ``messages`` holds ``(instance_name, status, category, text)`` per logger call.
    """

    def __init__(self, unzipdir: Path, name: str = "instance", logging_on: bool = False,
                 guid: str | None = None, instantiate: bool = True) -> None:
        self.md = read_model_description(str(unzipdir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[str, int, str, str]] = []

        def logger(env, instance_name, stat, category, message):
            self.messages.append((instance_name.decode(), stat, category.decode(),
                                  message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.name = name
        if instantiate:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    # -- shorthands -------------------------------------------------------------------------
    def refs(self, names) -> list[int]:
        return [self.vr[n] for n in names]

    def _type(self, name: str) -> str:
        return next(v.type for v in self.md.modelVariables if v.name == name)

    def get(self, *names: str) -> np.ndarray:
        out = []
        for n in names:
            t = self._type(n)
            getter = {"Boolean": self.fmu.getBoolean, "Enumeration": self.fmu.getInteger,
                      "Integer": self.fmu.getInteger}.get(t, self.fmu.getReal)
            out.append(float(getter([self.vr[n]])[0]))
        return np.array(out)

    def set(self, **values: float) -> None:
        self.set_names(list(values), list(values.values()))

    def set_names(self, names, values) -> None:
        set_by_type(self.fmu, self.md, dict(zip(names, values)))

    def initialize(self, start_time: float = 0.0, stop_time: float | None = None, **params) -> None:
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        if params:
            self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def time(self) -> float:
        from fmpy.fmi2 import fmi2LastSuccessfulTime

        return self.fmu.getRealStatus(fmi2LastSuccessfulTime)

    def errors(self) -> list[str]:
        return [m[3] for m in self.messages if m[1] == ERROR]

    def last_error(self) -> str:
        errs = self.errors()
        return errs[-1] if errs else ""

    # -- FMU state as bytes -----------------------------------------------------------------
    def serialize(self, state) -> bytes:
        size = c_size_t()
        self.fmu.fmi2SerializedFMUstateSize(self.fmu.component, state, byref(size))
        buf = (c_char * size.value)()
        self.fmu.fmi2SerializeFMUstate(self.fmu.component, state, buf, size)
        return bytes(buf.raw)

    def deserialize(self, blob: bytes):
        buf = (c_char * len(blob)).from_buffer_copy(blob) if blob else (c_char * 1)()
        state = fmi2FMUstate()
        self.fmu.fmi2DeSerializeFMUstate(self.fmu.component, buf, len(blob), byref(state))
        return state

    def free(self) -> None:
        self.fmu.fmi2FreeInstance(self.fmu.component)


def c_refs(refs) -> object:
    arr = (c_uint * len(refs))(*refs)
    return cast(arr, POINTER(c_uint))


def c_reals(values) -> object:
    arr = (c_double * len(values))(*values)
    return cast(arr, POINTER(c_double))
