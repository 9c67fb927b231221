"""One FMU file, loaded: checked, extracted, its model description read; and one instance of it.

:func:`load_fmu` turns every way an FMU file can be unusable (missing, not a
zip archive, truncated, no or unreadable ``modelDescription.xml``, not FMI
2.0 or 3.0, no binary for this platform) into one
:class:`~cosim.errors.FMULoadError` whose message names the file and says
what to do.

:class:`FMUInstance` is one Co-Simulation member of a run: the binding of its FMI version
(:mod:`cosim.master.fmi2`, :mod:`cosim.master.fmi3`, one protocol,
:class:`cosim.master.fmi_api.Binding`) with the master's operations on top (initialisation with
errors turned into :class:`~cosim.errors.FMUCallError`, parameters set by name with their FMI
type, reset, free).  :func:`member` makes the member of an instance: this one, or with Model
Exchange options :class:`cosim.master.model_exchange.ModelExchangeMember`.  Each instance keeps
its own log (``FMUInstance.log``), so the master can quote the FMU's own words when a call fails.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import FMUCallError, FMULoadError, ParameterError
from cosim.master.fmi_api import CO_SIMULATION, ELEMENT_BITS, status_name
from cosim.results.manifest import sha256_of

__all__ = ["FMUFile", "FMUInstance", "load_fmu", "member", "scalar_view", "status_name", "sha256_of",
           "ELEMENT_BITS"]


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
    def version(self) -> int:
        """The FMI version: 2 or 3."""
        return 3 if getattr(self.description, "fmi3", None) is not None else 2

    @property
    def model_identifier(self) -> str:
        md = self.description
        return (md.coSimulation or md.modelExchange).modelIdentifier

    @property
    def has_model_exchange(self) -> bool:
        """Whether the FMU offers Model Exchange."""
        return self.description.modelExchange is not None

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
    if md.coSimulation is None and md.modelExchange is None:
        raise FMULoadError(f"{path} offers neither Co-Simulation nor Model Exchange; rebuild it")
    if md.fmiVersion == "3.0":
        md = scalar_view(md)
    unzipdir = Path(tempfile.mkdtemp(prefix=f"cosim_{(md.coSimulation or md.modelExchange).modelIdentifier}_"))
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


def _start(v, text: str):
    """One element's start value from its text: a float, an int or a bool by the type."""
    if v.type == "Boolean":
        return text.strip().lower() in ("true", "1")
    if v.type in ("Enumeration", "Int64", "Int32", "UInt64", "UInt32"):
        return int(text)
    return float(text)


def scalar_view(md):
    """An FMI 3.0 model description as the master reads an FMI 2.0 one: one variable per
    element of each array (``q`` of 3 elements gives ``q[1]``, ``q[2]``, ``q[3]``;
    ``W_M`` of 3 x 3 x 5 gives ``W_M[1,1,1]`` .. ``W_M[3,3,5]`` in row-major order;
    ``der(x)`` gives ``der(x[1])`` ..), the names this project's FMI 2.0 FMUs have, so that
    connections, records and parameters are written the same way for both versions.  A
    ``Float64`` element has the type ``"Real"`` of FMI 2.0; ``Boolean`` and ``Enumeration``
    keep theirs.

    Each element's value reference is ``(array vr << ELEMENT_BITS) | offset`` (decoded by
    :class:`cosim.master.fmi3.Fmi3Binding`); ``md.fmi3`` keeps the original.  Left out: the
    independent variable ``time``, the event indicators (the Model Exchange member reads them
    with ``fmi3GetEventIndicators``), and the variables of other types (the structural
    parameter ``n``).

    Raises
    ------
    FMULoadError
        An array has more than ``2**ELEMENT_BITS`` elements or a dimension without a value.
    """
    import copy
    import itertools

    by_vr = {v.valueReference: v for v in md.modelVariables}
    indicators = {u.variable.valueReference for u in getattr(md, "eventIndicators", None) or []}
    mid = (md.coSimulation or md.modelExchange).modelIdentifier
    scalars, elements = [], {}
    for v in md.modelVariables:
        if v.type not in ("Float64", "Boolean", "Enumeration") or v.causality == "independent" \
                or v.valueReference in indicators:
            continue
        dims = []
        for d in v.dimensions or []:
            extent = d.start if d.start is not None else getattr(by_vr.get(d.valueReference), "start", None)
            if extent is None:
                raise FMULoadError(f"{mid}: array {v.name} has a dimension without a value; this master "
                                   "needs fixed array sizes")
            dims.append(int(extent))
        index = list(itertools.product(*[range(1, e + 1) for e in dims])) if dims else [()]
        if len(index) >= 1 << ELEMENT_BITS:
            raise FMULoadError(f"{mid}: array {v.name} has {len(index)} elements, more than this master's "
                               f"{1 << ELEMENT_BITS}")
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
            e.type = "Real" if v.type == "Float64" else v.type
            e.dimensions = []
            e.start = None if starts is None else _start(v, starts[j if len(starts) > 1 else 0])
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


class FMUInstance:
    """One instantiated Co-Simulation member with its own log (module docstring).

    Parameters
    ----------
    fmu
        The loaded file.
    name
        Instance name (``"plant"``, ``"controller"``); used in every message.
    debug_logging
        ``loggingOn`` at instantiation, and every log category switched on.  Error messages are
        captured either way (the runtime logs errors regardless).
    log_size
        How many recent log messages to keep.
    interface
        ``"co-simulation"`` (this class) or ``"model-exchange"`` (the binding a
        :class:`cosim.master.model_exchange.ModelExchangeMember` builds on).
    """

    def __init__(self, fmu: FMUFile, name: str, debug_logging: bool = False, log_size: int = 50,
                 interface: str = CO_SIMULATION) -> None:
        from cosim.master.fmi2 import Fmi2Binding
        from cosim.master.fmi3 import Fmi3Binding

        self.fmu = fmu
        self.name = name
        self.variables = {v.name: v for v in fmu.description.modelVariables}
        self.fmi_version = fmu.version
        if interface == CO_SIMULATION and fmu.description.coSimulation is None:
            raise FMULoadError(f"{fmu.path} has no Co-Simulation interface (Model Exchange only); "
                               "give the instance Model Exchange options to integrate it")
        kind = Fmi3Binding if fmu.version == 3 else Fmi2Binding
        try:
            self.binding = kind(fmu, name, interface, debug_logging, log_size)
        except OSError as e:
            raise FMULoadError(
                f"{fmu.path}: the shared library for this platform cannot be loaded ({e}); rebuild the FMU"
            ) from e
        except RuntimeError as e:
            raise FMUCallError(f"{name}: {e}") from e
        self.log = self.binding.log
        #: The stepping loop's exchange (:class:`cosim.master.fmi_api.Exchange`).
        self.exchange = self.binding.exchange

    @property
    def component(self):
        return self.binding.component

    def recent_log(self, min_status: int = 0, n: int = 5) -> str:
        """The last ``n`` log messages with status >= ``min_status``, joined."""
        return self.log.recent(min_status, n)

    # -- FMI calls with errors turned into FMUCallError (set-up, not the loop) --

    def _check(self, operation: str, status: int) -> int:
        if status > 1:
            raise FMUCallError(
                f"{self.name}: {self.binding.CALLS.get(operation, operation)} returned {status_name(status)}"
                + (f"; FMU log: {self.recent_log()}" if self.log else "")
            )
        return status

    def setup_experiment(self, t0: float, t_stop: float | None) -> None:
        """The experiment's start and stop time (FMI 2.0 ``fmi2SetupExperiment``; FMI 3.0 passes
        them to ``fmi3EnterInitializationMode``)."""
        self._check("setup_experiment", self.binding.setup_experiment(t0, t_stop))

    def enter_initialization_mode(self) -> None:
        self._check("enter_initialization_mode", self.binding.enter_initialization_mode())

    def exit_initialization_mode(self) -> None:
        self._check("exit_initialization_mode", self.binding.exit_initialization_mode())

    def write_reals(self, vr, n, buf) -> None:
        """Set Real values (ctypes arrays of the master's value references and values)."""
        self._check("set_reals", self.binding.set_reals(vr, n, buf))

    def read_reals(self, vr, n, buf) -> None:
        """Read Real values into a ctypes buffer."""
        self._check("get_reals", self.binding.get_reals(vr, n, buf))

    def set_parameters(self, values: dict[str, object]) -> None:
        """Set parameters by name, checking names, causality, type and value first.

        A Real takes a finite number; a Boolean ``True``/``False`` (or 0/1, or ``"true"``/
        ``"false"``); an Enumeration its item's value or name (``integrator=1`` or
        ``integrator="euler"``).  A refused value is named in the :class:`~fmu_src.errors.ParameterError`.
        """
        groups: dict[str, list[tuple[int, object]]] = {}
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
            groups.setdefault(v.type, []).append((int(v.valueReference), _value_for(self.name, v, value)))
        for typ, items in groups.items():
            status = self.binding.set_typed(typ, [i[0] for i in items], [i[1] for i in items])
            if status > 1:
                raise ParameterError(
                    f"{self.name}: the FMU refused the parameter values "
                    f"{', '.join(f'{k}={v!r}' for k, v in values.items())}: "
                    f"{self.binding.CALLS.get(typ, typ)} returned {status_name(status)}"
                    + (f"; FMU log: {self.recent_log()}" if self.log else "")
                )

    def get_reals(self, names: list[str]) -> list[float]:
        """Read Real variables by name (set-up and metadata, not the loop)."""
        n = len(names)
        vr = (ctypes.c_uint * max(n, 1))(*[int(self.variables[k].valueReference) for k in names])
        out = (ctypes.c_double * max(n, 1))()
        self.read_reals(vr, n, out)
        return list(out[:n])

    def get_values(self, names: list[str]) -> dict[str, object]:
        """Read parameters or variables of any of the master's types by name."""
        out: dict[str, object] = {}
        by_type: dict[str, list[str]] = {}
        for k in names:
            by_type.setdefault(self.variables[k].type, []).append(k)
        for typ, ks in by_type.items():
            status, vals = self.binding.get_typed(typ, [int(self.variables[k].valueReference) for k in ks])
            self._check("get_reals", status)
            out.update(zip(ks, vals))
        return {k: out[k] for k in names}

    def reset(self) -> bool:
        """Terminate then reset: the instance as just instantiated, for another run.

        Returns whether the FMU accepted both (an instance it refuses is to be freed instead).
        """
        if self.component is None:
            return False
        self.log.clear()
        if self.binding.terminate() > 1:
            return False
        return self.binding.reset() <= 1

    def free(self, terminate: bool) -> None:
        """Terminate (when the FMU is in a state that allows it) then free the instance."""
        if self.component is None:
            return
        if terminate:
            self.binding.terminate()
        self.binding.free()


def _value_for(instance: str, v, value):
    """The value to hand the binding for variable ``v`` (its FMI type), or a ParameterError."""
    import math
    import numbers

    from fmu_src.ranges import Choice

    where = f"{instance}.{v.name}"
    if v.type == "Real":
        if isinstance(value, bool) or not (isinstance(value, numbers.Real) and math.isfinite(float(value))):
            raise ParameterError(f"{where} = {value!r}: a parameter value must be a finite number")
        return float(value)
    if v.type == "Boolean":
        return Choice.of_boolean().check(where, value)
    if v.type == "Enumeration":
        items = tuple((item.name, int(item.value)) for item in v.declaredType.items)
        return Choice(items).check(where, value)
    if v.type == "Integer":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ParameterError(f"{where} = {value!r}: an Integer parameter takes an integer")
        return int(value)
    raise ParameterError(f"{where} is of type {v.type}, which this master cannot set")


def member(fmu: FMUFile, name: str, debug_logging: bool = False, model_exchange=None):
    """The member of a run for instance ``name``: an :class:`FMUInstance` (Co-Simulation), or with
    ``model_exchange`` options (:class:`cosim.master.model_exchange.ModelExchangeOptions`, or a
    mapping of its fields) a :class:`cosim.master.model_exchange.ModelExchangeMember` that
    integrates the FMU's Model Exchange interface itself."""
    if model_exchange is None:
        return FMUInstance(fmu, name, debug_logging=debug_logging)
    from cosim.master.model_exchange import ModelExchangeMember, ModelExchangeOptions

    options = model_exchange if isinstance(model_exchange, ModelExchangeOptions) else \
        ModelExchangeOptions(**dict(model_exchange))
    return ModelExchangeMember(fmu, name, options, debug_logging=debug_logging)
