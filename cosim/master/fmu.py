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
import itertools
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import FMUCallError, FMULoadError, ParameterError
from cosim.results.manifest import sha256_of

#: Log buffers of the live FMI 2.0 instances, by the ``componentEnvironment`` token each passes to
#: its logger (see FMUInstance._make_callbacks); and by instance name, for a message without one.
_LOGS: dict[int, collections.deque] = {}
_LOGS_BY_NAME: dict[str, collections.deque] = {}
_TOKENS = itertools.count(1)

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def _route_log(env, instance_name, status, category, message) -> None:
    """The FMI 2.0 logger of every instance: the message into the log of the instance whose
    ``componentEnvironment`` token ``env`` is (by name for a message without one), so that two
    live instances of one name (two co-simulations of one study worker) each keep their own."""
    name = (instance_name or b"").decode("utf-8", "replace")
    target = _LOGS.get(env) if env else _LOGS_BY_NAME.get(name)
    if target is not None:
        target.append((int(status), (category or b"").decode("utf-8", "replace"),
                       (message or b"").decode("utf-8", "replace")))


_LOGGER = []


def _logger_thunk():
    """The one ctypes thunk of :func:`_route_log`, alive as long as the process.

    FMPy's C logger proxy keeps one Python callback for the whole process, the last one
    registered: a thunk owned by an instance would be freed with it while the proxy still calls
    it for the others (a crash when a kept instance logs after a newer one was freed).
    """
    if not _LOGGER:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _LOGGER.append(fmi2CallbackLoggerTYPE(_route_log))
    return _LOGGER[0]


def status_name(status: int) -> str:
    """``fmi2Status`` as text (``3`` -> ``"Error"``)."""
    return _STATUS[status] if 0 <= status < len(_STATUS) else f"status {status}"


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


def _run_member(name: str) -> bool:
    """Whether the master extracts archive member ``name``: all but the sources and other
    platforms' binaries (an FMU carries both; a study's workers each extract every FMU)."""
    import fmpy

    if name.startswith("sources/"):
        return False
    return not name.startswith("binaries/") or name.startswith(
        (f"binaries/{fmpy.platform}/", f"binaries/{fmpy.platform_tuple}/"))


def load_fmu(path: str | Path) -> FMUFile:
    """Check and extract an FMI 2.0 or 3.0 Co-Simulation FMU.

    Extracted are the model description, this platform's binary and any other file the FMU
    carries outside ``sources/`` and the other platforms' ``binaries/``; their CRCs are checked
    as they are extracted.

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
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise FMULoadError(f"{path} is a corrupted zip archive ({e}); rebuild it") from e
    if "modelDescription.xml" not in names:
        raise FMULoadError(f"{path} has no modelDescription.xml at its root, so it is not an FMU; rebuild it")
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions and lxml errors
        raise FMULoadError(f"{path}: modelDescription.xml cannot be read ({e}); rebuild the FMU") from e
    if md.fmiVersion not in ("2.0", "3.0"):
        raise FMULoadError(f"{path} is an FMI {md.fmiVersion} FMU; this master runs FMI 2.0 and 3.0 only")
    if md.coSimulation is None:
        raise FMULoadError(f"{path} does not support Co-Simulation (Model Exchange only); rebuild it as CS")
    if md.fmiVersion == "3.0":
        md = scalar_view(md)
    unzipdir = Path(tempfile.mkdtemp(prefix=f"cosim_{md.coSimulation.modelIdentifier}_"))
    try:
        fmpy.extract(str(path), unzipdir=str(unzipdir), include=_run_member)
    except zipfile.BadZipFile as e:  # a member's CRC
        shutil.rmtree(unzipdir, ignore_errors=True)
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
        raise FMULoadError(f"{path} is corrupted: member {bad!r} fails its CRC check; rebuild it") from e
    except Exception as e:
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise FMULoadError(f"{path} cannot be extracted ({e}); rebuild it") from e
    fmu = FMUFile(path=path, description=md, sha256=sha256_of(path), unzipdir=unzipdir)
    # the extraction folder goes with the object even if close() is never called
    weakref.finalize(fmu, shutil.rmtree, str(unzipdir), True)
    return fmu


#: A scalar of an FMI 3.0 array in the scalar view: ``(array value reference << ELEMENT_BITS) | offset``.
ELEMENT_BITS = 16


def scalar_view(md):
    """An FMI 3.0 model description as the master reads an FMI 2.0 one: one Real variable per
    element of each Float64 array (``q`` of 3 elements gives ``q[1]``, ``q[2]``, ``q[3]``;
    ``W_M`` of 3 x 3 x 5 gives ``W_M[1,1,1]`` .. ``W_M[3,3,5]`` in row-major order;
    ``der(x)`` gives ``der(x[1])`` ..), the names this project's FMI 2.0 FMUs have, so that
    connections, records and parameters are written the same way for both versions.

    Each element's value reference is ``(array vr << ELEMENT_BITS) | offset`` (decoded by
    :class:`FMUInstance`); ``md.fmi3`` keeps the original.  The independent variable ``time``
    and the variables of other types (the structural parameter ``n``) are left out.

    Raises
    ------
    FMULoadError
        An array has more than ``2**ELEMENT_BITS`` elements or a dimension without a value.
    """
    import copy
    import itertools

    by_vr = {v.valueReference: v for v in md.modelVariables}
    scalars, elements = [], {}
    for v in md.modelVariables:
        if v.type != "Float64" or v.causality == "independent":
            continue
        dims = []
        for d in v.dimensions or []:
            extent = d.start if d.start is not None else getattr(by_vr.get(d.valueReference), "start", None)
            if extent is None:
                raise FMULoadError(f"{md.coSimulation.modelIdentifier}: array {v.name} has a dimension "
                                   "without a value; this master needs fixed array sizes")
            dims.append(int(extent))
        index = list(itertools.product(*[range(1, e + 1) for e in dims])) if dims else [()]
        if len(index) >= 1 << ELEMENT_BITS:
            raise FMULoadError(f"{md.coSimulation.modelIdentifier}: array {v.name} has {len(index)} "
                               f"elements, more than this master's {1 << ELEMENT_BITS}")
        starts = str(v.start).split() if v.start is not None else None
        names = []
        for j, idx in enumerate(index):
            e = copy.copy(v)
            sub = f"[{','.join(map(str, idx))}]" if idx else ""
            if v.name.startswith("der(") and v.name.endswith(")"):
                e.name = f"der({v.name[4:-1]}{sub})"
            else:
                e.name = f"{v.name}{sub}"
            e.valueReference = (v.valueReference << ELEMENT_BITS) | j
            e.type = "Real"
            e.dimensions = []
            e.start = None if starts is None else float(starts[j if len(starts) > 1 else 0])
            scalars.append(e)
            names.append(e)
        elements[v.valueReference] = names
    outputs = []
    for u in md.outputs or []:
        for e in elements.get(u.variable.valueReference, []):
            w = copy.copy(u)
            w.variable = e
            w.dependencies = None if u.dependencies is None else [
                x for d in u.dependencies for x in elements.get(d.valueReference, [])]
            outputs.append(w)
    return _ScalarView(md, scalars, outputs)


class _ScalarView:
    """:func:`scalar_view`'s result: the FMI 3.0 description with scalar variables and outputs."""

    def __init__(self, md, variables, outputs) -> None:
        self.fmi3 = md
        self.modelVariables = variables
        self.outputs = outputs

    def __getattr__(self, name):
        return getattr(self.fmi3, name)


class _Fmi3Calls:
    """The FMI 2.0 calls the master makes, on an FMI 3.0 instance (names and signatures of
    ``fmi2*``, so :func:`cosim.master.stepper.advance` drives both versions alike).

    ``fmi2SetupExperiment`` records its arguments for ``fmi3EnterInitializationMode``;
    ``fmi2GetReal``/``fmi2SetReal`` take scalar-view value references (:func:`scalar_view`):
    a get reads each array named once and picks the elements, a set writes whole arrays, the
    elements not named keeping the values this object last set (the start values after
    instantiation and reset).  ``fmi2DoStep`` calls ``fmi3DoStep`` and returns its status.
    """

    def __init__(self, dll, md) -> None:
        c = ctypes
        self.p = c.c_void_p
        self._experiment = (0, 0.0, 0.0, 0, 0.0)
        self._starts = {}
        for v in md.modelVariables:
            vr = v.valueReference >> ELEMENT_BITS
            self._starts.setdefault(vr, []).append(v.start if v.start is not None else 0.0)
        self.reset_shadow()
        self._plans: dict[tuple[int, ...], tuple] = {}
        f = {}
        for name, args in (
            ("fmi3EnterInitializationMode", [c.c_void_p, c.c_int, c.c_double, c.c_double, c.c_int, c.c_double]),
            ("fmi3ExitInitializationMode", [c.c_void_p]),
            ("fmi3Terminate", [c.c_void_p]),
            ("fmi3Reset", [c.c_void_p]),
            ("fmi3GetFloat64", [c.c_void_p, c.POINTER(c.c_uint32), c.c_size_t, c.POINTER(c.c_double), c.c_size_t]),
            ("fmi3SetFloat64", [c.c_void_p, c.POINTER(c.c_uint32), c.c_size_t, c.POINTER(c.c_double), c.c_size_t]),
            ("fmi3DoStep", [c.c_void_p, c.c_double, c.c_double, c.c_int, c.POINTER(c.c_int), c.POINTER(c.c_int),
                            c.POINTER(c.c_int), c.POINTER(c.c_double)]),
        ):
            fn = dll[name]
            fn.argtypes, fn.restype = args, c.c_int
            f[name] = fn
        free = dll["fmi3FreeInstance"]
        free.argtypes, free.restype = [c.c_void_p], None
        f["fmi3FreeInstance"] = free
        self.f = f
        self._flags = (c.c_int(), c.c_int(), c.c_int(), c.c_double())
        self._flag_refs = tuple(c.byref(x) for x in self._flags)

    def reset_shadow(self) -> None:
        self._shadow = {vr: list(v) for vr, v in self._starts.items()}

    def table(self) -> dict:
        """The ``fmi2*`` callables, by name."""
        def named(fn, name):
            def call(*args):
                return fn(*args)
            call.__name__ = name
            return call
        return {
            "fmi2SetupExperiment": named(self.setup_experiment, "fmi2SetupExperiment"),
            "fmi2EnterInitializationMode": named(
                lambda c: self.f["fmi3EnterInitializationMode"](c, *self._experiment), "fmi3EnterInitializationMode"),
            "fmi2ExitInitializationMode": self.f["fmi3ExitInitializationMode"],
            "fmi2Terminate": self.f["fmi3Terminate"],
            "fmi2Reset": named(self.reset, "fmi3Reset"),
            "fmi2FreeInstance": self.f["fmi3FreeInstance"],
            "fmi2GetReal": named(self.get_real, "fmi3GetFloat64"),
            "fmi2SetReal": named(self.set_real, "fmi3SetFloat64"),
            "fmi2DoStep": named(self.do_step, "fmi3DoStep"),
        }

    def setup_experiment(self, c, tolerance_defined, tolerance, t0, stop_defined, t_stop) -> int:
        self._experiment = (int(tolerance_defined), float(tolerance), float(t0), int(stop_defined), float(t_stop))
        return 0

    def reset(self, c) -> int:
        status = self.f["fmi3Reset"](c)
        if status <= 1:
            self.reset_shadow()
        return status

    def _plan(self, vr, n):
        key = tuple(vr[:int(getattr(n, "value", n))])
        plan = self._plans.get(key)
        if plan is None:
            arrays = list(dict.fromkeys(r >> ELEMENT_BITS for r in key))
            offset, at = {}, 0
            for a in arrays:
                offset[a] = at
                at += len(self._starts[a]) if a in self._starts else 0
            picks = [offset[r >> ELEMENT_BITS] + (r & ((1 << ELEMENT_BITS) - 1)) for r in key]
            plan = (key, arrays, (ctypes.c_uint32 * max(len(arrays), 1))(*arrays), len(arrays),
                    (ctypes.c_double * max(at, 1))(), at, picks)
            self._plans[key] = plan
        return plan

    def get_real(self, c, vr, n, buf) -> int:
        key, arrays, avr, na, tmp, total, picks = self._plan(vr, n)
        status = self.f["fmi3GetFloat64"](c, avr, na, tmp, total)
        if status <= 1:
            for i, j in enumerate(picks):
                buf[i] = tmp[j]
        return status

    def set_real(self, c, vr, n, buf) -> int:
        key, arrays, avr, na, tmp, total, picks = self._plan(vr, n)
        new = {a: list(self._shadow[a]) for a in arrays}
        for i, r in enumerate(key):
            new[r >> ELEMENT_BITS][r & ((1 << ELEMENT_BITS) - 1)] = buf[i]
        at = 0
        for a in arrays:
            for x in new[a]:
                tmp[at] = x
                at += 1
        status = self.f["fmi3SetFloat64"](c, avr, na, tmp, total)
        if status <= 1:
            self._shadow.update(new)
        return status

    def do_step(self, c, t, h, no_set_prior) -> int:
        return self.f["fmi3DoStep"](c, t, h, no_set_prior, *self._flag_refs)


class FMUInstance:
    """One instantiated co-simulation slave with captured logging.

    An FMI 3.0 FMU runs through ``fmpy.fmi3.FMU3Slave``, its calls wrapped as the ``fmi2*``
    calls of an FMI 2.0 one (``_Fmi3Calls``, on the scalar view of :func:`scalar_view`).
    Its :attr:`raw` functions are Python callables, which the compiled stepping loop refuses
    (``FastLoopUnsupported``), so a run with an FMI 3.0 FMU takes the Python loop.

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
        self.fmi_version = 3 if getattr(fmu.description, "fmi3", None) is not None else 2
        if self.fmi_version == 3:
            self._init_fmi3(debug_logging)
            return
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

    def _init_fmi3(self, debug_logging: bool) -> None:
        from fmpy.fmi3 import FMU3Slave

        fmu = self.fmu
        try:
            self.slave = FMU3Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipdir),
                                   modelIdentifier=fmu.model_identifier, instanceName=self.name)
        except Exception as e:
            raise FMULoadError(
                f"{fmu.path}: the shared library for this platform cannot be loaded ({e}); rebuild the FMU"
            ) from e
        log = self.log

        def log_message(env, status, category, message):  # noqa: ARG001 (FMI signature)
            log.append((int(status), (category or b"").decode("utf-8", "replace"),
                        (message or b"").decode("utf-8", "replace")))

        try:
            self.slave.instantiate(loggingOn=debug_logging, logMessage=log_message)
        except Exception as e:
            raise FMUCallError(f"{self.name}: fmi3InstantiateCoSimulation failed ({e})"
                               + (f"; FMU log: {self.recent_log()}" if self.log else "")) from e
        if debug_logging:
            self.slave.setDebugLogging(True, [])
        self.component = self.slave.component
        self._fmi3 = _Fmi3Calls(self.slave.dll, fmu.description)
        self.functions = self._fmi3.table()
        self.raw = {k: self.functions[k] for k in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")}
        self.raw_component = ctypes.c_void_p(self.component)

    def _make_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions

        self._log_token = next(_TOKENS)
        _LOGS[self._log_token] = _LOGS_BY_NAME[self.name] = self.log
        cb = fmi2CallbackFunctions()
        cb.logger = _logger_thunk()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = self._log_token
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
        _LOGS.pop(getattr(self, "_log_token", None), None)
        self.component = None
        self.slave.component = None
        try:
            self.slave.freeLibrary()
        except Exception:  # pragma: no cover
            pass
