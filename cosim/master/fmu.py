"""One FMU file, loaded: checked, extracted, its model description read, its log captured.

:func:`load_fmu` turns every way an FMU file can be unusable (missing, not a
zip archive, truncated, no or unreadable ``modelDescription.xml``, not FMI
2.0 Co-Simulation, no binary for this platform) into one
:class:`~cosim.errors.FMULoadError` whose message names the file and says
what to do.

:class:`FMUInstance` owns one ``fmpy.fmi2.FMU2Slave`` and the FMI callbacks.
Log messages arrive through FMPy's logger proxy (which formats the
printf-style message in C) into ``FMUInstance.log``, so the master can
quote the FMU's own words when a call fails.
"""

from __future__ import annotations

import collections
import ctypes
import hashlib
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import FMUCallError, FMULoadError, ParameterError

#: Instance name -> its log buffer; filled while instances exist (see FMUInstance._make_callbacks).
_LOGS: dict[str, collections.deque] = {}

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def status_name(status: int) -> str:
    """``fmi2Status`` as text (``3`` -> ``"Error"``)."""
    return _STATUS[status] if 0 <= status < len(_STATUS) else f"status {status}"


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class FMUFile:
    """An FMU file that has been checked and extracted.

    Attributes
    ----------
    path
        The ``.fmu`` file.
    description
        Its :class:`fmpy.model_description.ModelDescription`.
    sha256
        Hash of the file, for the result metadata.
    unzipdir
        Temporary extraction folder, removed by :meth:`close`.
    """

    path: Path
    description: object
    sha256: str
    unzipdir: Path
    _owned: bool = field(default=True, repr=False)

    @property
    def guid(self) -> str:
        return self.description.guid

    @property
    def model_identifier(self) -> str:
        return self.description.coSimulation.modelIdentifier

    def close(self) -> None:
        """Remove the extraction folder."""
        if self._owned and self.unzipdir.exists():
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def load_fmu(path: str | Path) -> FMUFile:
    """Check and extract an FMI 2.0 Co-Simulation FMU.

    Raises
    ------
    FMULoadError
        Naming the file and what is wrong with it.
    """
    import fmpy

    path = Path(path)
    if not path.is_file():
        raise FMULoadError(
            f"FMU file {path} does not exist; build the FMUs with 'arnn-cosim build' "
            "(or fmu_src.build_fmu) or pass the right path"
        )
    if not zipfile.is_zipfile(path):
        raise FMULoadError(f"{path} is not an FMU: it is not a zip archive (corrupted or truncated?); rebuild it")
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise FMULoadError(f"{path} is a corrupted zip archive ({e}); rebuild it") from e
    if bad is not None:
        raise FMULoadError(f"{path} is corrupted: member {bad!r} fails its CRC check; rebuild it")
    if "modelDescription.xml" not in names:
        raise FMULoadError(f"{path} has no modelDescription.xml at its root, so it is not an FMU; rebuild it")
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions and lxml errors
        raise FMULoadError(f"{path}: modelDescription.xml cannot be read ({e}); rebuild the FMU") from e
    if md.fmiVersion != "2.0":
        raise FMULoadError(f"{path} is an FMI {md.fmiVersion} FMU; this master runs FMI 2.0 only")
    if md.coSimulation is None:
        raise FMULoadError(f"{path} does not support Co-Simulation (Model Exchange only); rebuild it as CS")
    unzipdir = Path(tempfile.mkdtemp(prefix=f"cosim_{md.coSimulation.modelIdentifier}_"))
    try:
        fmpy.extract(str(path), unzipdir=str(unzipdir))
    except Exception as e:
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise FMULoadError(f"{path} cannot be extracted ({e}); rebuild it") from e
    fmu = FMUFile(path=path, description=md, sha256=sha256_of(path), unzipdir=unzipdir)
    # the extraction folder goes with the object even if close() is never called
    weakref.finalize(fmu, shutil.rmtree, str(unzipdir), True)
    return fmu


class FMUInstance:
    """One instantiated co-simulation slave with captured logging.

    Parameters
    ----------
    fmu
        The loaded file.
    name
        Instance name (``"plant"``, ``"controller"``); used in every message.
    debug_logging
        Passed as ``loggingOn`` to ``fmi2Instantiate``.  Error messages are
        captured either way (the runtime logs errors regardless).
    log_size
        How many recent log messages to keep.
    """

    def __init__(self, fmu: FMUFile, name: str, debug_logging: bool = False, log_size: int = 50) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.fmu = fmu
        self.name = name
        self.log: collections.deque[tuple[int, str, str]] = collections.deque(maxlen=log_size)
        self.variables = {v.name: v for v in fmu.description.modelVariables}
        try:
            self.slave = FMU2Slave(
                guid=fmu.guid,
                unzipDirectory=str(fmu.unzipdir),
                modelIdentifier=fmu.model_identifier,
                instanceName=name,
            )
        except Exception as e:
            raise FMULoadError(
                f"{fmu.path}: the shared library for this platform cannot be loaded ({e}); rebuild the FMU"
            ) from e
        self._callbacks = self._make_callbacks()
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=debug_logging)
        if debug_logging:
            # loggingOn alone leaves the categories to the FMU (this project's
            # runtime then logs warnings and errors only); an empty category
            # list asks for all of them, call and step traces included.
            self.slave.setDebugLogging(True, [])
        self.functions = self.slave._functions
        self.component = self.slave.component
        #: Raw entry points without ``argtypes`` for the stepping loop: ctypes then
        #: skips per-argument conversion (about half the cost of a call), so every
        #: argument must be passed as a ctypes object of the exact C type.
        self.raw = {}
        for fname in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"):
            fn = self.slave.dll[fname]  # a fresh function object, not FMPy's
            fn.restype = ctypes.c_int
            fn.argtypes = None
            self.raw[fname] = fn
        self.raw_component = ctypes.c_void_p(self.component)

    def _make_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        _LOGS[self.name] = self.log

        def logger(env, instance_name, status, category, message):  # noqa: ARG001 (FMI signature)
            # FMPy's C logger proxy keeps one Python callback for the whole process
            # (the last one registered), so route each message by the instance name
            # the FMU passes, not by which closure happens to be called.
            name = (instance_name or b"").decode("utf-8", "replace")
            target = _LOGS.get(name)
            if target is not None:
                target.append((int(status), (category or b"").decode("utf-8", "replace"),
                               (message or b"").decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._logger_ref = cb.logger  # keep the ctypes thunk alive
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # pragma: no cover - proxy is part of every fmpy wheel
            pass
        return cb

    def recent_log(self, min_status: int = 0, n: int = 5) -> str:
        """The last ``n`` log messages with status >= ``min_status``, joined."""
        msgs = [f"[{status_name(s)}] {m}" for s, _, m in self.log if s >= min_status]
        return " | ".join(msgs[-n:])

    # -- FMI calls with errors turned into FMUCallError (set-up, not the loop) --

    def call(self, fname: str, *args) -> int:
        """Call the raw ``fmi2*`` function ``fname`` and raise on Error/Fatal."""
        status = self.functions[fname](self.component, *args)
        if status > 1:
            raise FMUCallError(
                f"{self.name}: {fname} returned {status_name(status)}"
                + (f"; FMU log: {self.recent_log()}" if self.log else "")
            )
        return status

    def set_parameters(self, values: dict[str, float]) -> None:
        """Set parameters by name, checking names, causality, type and finiteness first."""
        import math
        import numbers

        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        groups: dict[str, list[tuple[int, float]]] = {"Real": [], "Integer": [], "Boolean": []}
        for name, value in values.items():
            v = self.variables.get(name)
            if v is None:
                import difflib

                close = difflib.get_close_matches(name, list(self.variables), n=3)
                raise ParameterError(
                    f"{self.name}: no variable {name!r}"
                    + (f"; did you mean {', '.join(map(repr, close))}?" if close else "")
                )
            if v.causality != "parameter":
                raise ParameterError(
                    f"{self.name}.{name} has causality {v.causality!r}; only parameters can be set "
                    "before a run (inputs are driven by connections)"
                )
            if v.type not in groups:
                raise ParameterError(f"{self.name}.{name} is of type {v.type}, which this master cannot set")
            is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (is_number and math.isfinite(float(value))) and not (v.type == "Boolean" and isinstance(value, bool)):
                raise ParameterError(f"{self.name}.{name} = {value!r}: a parameter value must be a finite number")
            groups[v.type].append((int(v.valueReference), value))
        for typ, items in groups.items():
            if not items:
                continue
            n = len(items)
            vr = (fmi2ValueReference * n)(*[i[0] for i in items])
            ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}[typ]
            val = (ctype * n)(*[(float(i[1]) if typ == "Real" else int(i[1])) for i in items])
            try:
                self.call(f"fmi2Set{typ}", vr, n, val)
            except FMUCallError as e:
                raise ParameterError(
                    f"{self.name}: the FMU refused the parameter values "
                    f"{', '.join(f'{k}={v!r}' for k, v in values.items())}: {e}"
                ) from e

    def get_reals(self, names: list[str]) -> list[float]:
        """Read Real variables by name (set-up and metadata, not the loop)."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        n = len(names)
        vr = (fmi2ValueReference * n)(*[int(self.variables[k].valueReference) for k in names])
        out = (fmi2Real * n)()
        self.call("fmi2GetReal", vr, n, out)
        return list(out)

    def reset(self) -> bool:
        """``fmi2Terminate`` then ``fmi2Reset``: the instance as just instantiated, for another run.

        Returns whether the FMU accepted both (an instance it refuses is to be freed instead).
        """
        if self.component is None:
            return False
        self.log.clear()
        if self.functions["fmi2Terminate"](self.component) > 1:
            return False
        return self.functions["fmi2Reset"](self.component) <= 1

    def free(self, terminate: bool) -> None:
        """``fmi2Terminate`` (when the FMU is in a state that allows it) then ``fmi2FreeInstance``."""
        if self.component is None:
            return
        if terminate:
            self.functions["fmi2Terminate"](self.component)
        self.functions["fmi2FreeInstance"](self.component)
        self.component = None
        self.slave.component = None
        try:
            self.slave.freeLibrary()
        except Exception:  # pragma: no cover
            pass
