"""The coupled system as an SSP 1.0 file: ``SystemStructure.ssd`` plus the FMUs, zipped.

SSP (System Structure and Parameterization, Modelica Association, version 1.0) describes a
system of FMUs: its components and their connectors, the connections between them, parameter
values and a default experiment.  An ``.ssp`` file is a zip archive with ``SystemStructure.ssd``
at its root and the FMUs it refers to (here under ``resources/``).  Any SSP 1.0 importer can
load it; this project tests ``fmpy.ssp`` and libcosim (``tests/interop/test_interop_ssp.py``).

What :func:`system_structure_xml` writes, from the FMUs' own model descriptions:

* one ``ssd:Component`` per FMU instance (``source="resources/<modelIdentifier>.fmu"``) with an
  ``ssd:Connector`` for every input and output (``kind``, ``ssc:Real`` and the unit);
* ``ssd:ParameterBindings`` with inline ``ssv:ParameterSet`` values for the parameters given
  (only those: every other parameter keeps the FMU's start value);
* one ``ssd:Connection`` per connection, checked first exactly as the project's master checks
  them (:func:`cosim.master.connections.check_connections`: causality, type, unit, every input driven
  once);
* ``ssd:Units`` for every unit the connectors use, with SI base-unit exponents from the FMU's
  ``UnitDefinitions``;
* ``ssd:DefaultExperiment`` with ``startTime`` and ``stopTime``, and the communication step as
  the Open Simulation Platform annotation (``osp:FixedStepAlgorithm baseStepSize``), which
  libcosim reads; SSP 1.0 itself has no place for a step size.

The file is checked against the SSP 1.0 ``SystemStructureDescription.xsd`` that ``fmpy`` ships
(``fmpy/ssp/schema``) before it is written (:func:`validate_ssd`).

Known behaviour of the importers (tested): ``fmpy.ssp.simulate_ssp`` ignores the SSD's
parameter bindings (it takes parameters only through its own ``parameter_set`` argument), starts
every connected input at 0 for the first step, and labels each result row with the time at the
*start* of the step whose end values it holds; libcosim applies the bindings and reads the step
from the annotation, but passes no stop time to the FMUs (it ignores ``stopTime``).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.master.connections import Connection, as_connections, check_connections
from cosim.errors import CosimError, FMULoadError, ParameterError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: The SSD's file name inside an ``.ssp`` (fixed by the standard).
SSD_NAME = "SystemStructure.ssd"
#: Folder of the FMUs inside the ``.ssp``.
RESOURCES = "resources"
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _number(x: float) -> str:
    return repr(float(x))


def _read_description(path: Path):
    from fmpy import read_model_description

    if not Path(path).is_file():
        raise FMULoadError(f"FMU {path} does not exist; build it with 'arnn-cosim build' or pass its path")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds; report one
        raise FMULoadError(f"cannot read the model description of {path}: {exc}") from exc


def _unit_of(v) -> str:
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) or ""


def _check_times(h: float, t0: float, t_stop: float) -> None:
    if not (h > 0 and math.isfinite(h)):
        raise CosimError(f"communication step h must be a positive finite number, not {h!r}")
    if not (math.isfinite(t0) and math.isfinite(t_stop) and t_stop > t0):
        raise CosimError(f"t_stop ({t_stop!r}) must be a finite time after t0 ({t0!r})")


def _check_system(descriptions: Mapping[str, object], paths: Mapping[str, Path], conns: list[Connection],
                  parameters: Mapping[str, Mapping[str, float]]) -> None:
    """The connections and the parameter values of :func:`system_structure_xml` (see its Raises)."""
    check_connections(descriptions, conns)
    for inst, values in parameters.items():
        if inst not in descriptions:
            raise ParameterError(f"parameters given for unknown FMU instance {inst!r}; instances: {list(descriptions)}")
        table = {v.name: v for v in descriptions[inst].modelVariables}
        for pname, value in values.items():
            v = table.get(pname)
            if v is None or v.causality != "parameter":
                raise ParameterError(f"{inst}: {pname!r} is not a parameter of {paths[inst].name}")
            if not math.isfinite(float(value)):
                raise ParameterError(f"{inst}.{pname}: value {value!r} is not a finite number")


def _component(elements, inst: str, md, path: Path, values: Mapping[str, float], units_used: dict) -> None:
    """One FMU instance as an ``ssd:Component``: its Real connectors and its parameter bindings
    (the units it uses added to ``units_used``)."""
    comp = ET.SubElement(elements, _q("ssd", "Component"), {
        "name": inst,
        "type": "application/x-fmu-sharedlibrary",
        "source": f"{RESOURCES}/{path.name}",
    })
    connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
    for v in md.modelVariables:
        if v.causality not in ("input", "output"):
            continue
        if v.type != "Real":
            raise CosimError(f"{inst}.{v.name} is {v.type}; this exporter writes Real connectors only")
        c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": v.name, "kind": v.causality})
        unit = _unit_of(v)
        ET.SubElement(c, _q("ssc", "Real"), {"unit": unit} if unit else {})
        if unit:
            units_used[unit] = next((u for u in md.unitDefinitions if u.name == unit), None)
    if values:
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
        pv = ET.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = ET.SubElement(pv, _q("ssv", "ParameterSet"), {"version": "1.0", "name": f"{inst}_parameters"})
        plist = ET.SubElement(pset, _q("ssv", "Parameters"))
        for pname, value in values.items():
            p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": pname})
            ET.SubElement(p, _q("ssv", "Real"), {"value": _number(value)})


def _default_experiment(root, t0: float, t_stop: float, h: float) -> None:
    """The ``ssd:DefaultExperiment``, with the step as the OSP ``FixedStepAlgorithm`` annotation."""
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                               {"startTime": _number(t0), "stopTime": _number(t_stop)})
    annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    algorithm = ET.SubElement(annotation, _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": _number(h)})


def system_structure_xml(
    fmus: Mapping[str, str | Path],
    connections: Iterable[Connection | str],
    h: float,
    t_stop: float,
    t0: float = 0.0,
    parameters: Mapping[str, Mapping[str, float]] | None = None,
    name: str = "ARNNManipulator",
    description: str = "",
) -> str:
    """The text of ``SystemStructure.ssd`` for the FMU instances ``fmus`` and ``connections``.

    Parameters
    ----------
    fmus
        Instance name -> ``.fmu`` path; the component ``source`` is
        ``resources/<file name>``.
    connections
        ``"a.y -> b.u"`` strings or :class:`~cosim.master.connections.Connection` objects.
    h
        Communication step (s), written as the OSP ``FixedStepAlgorithm`` annotation.
    t_stop, t0
        Default experiment stop and start time (s).
    parameters
        Instance name -> {parameter name -> value}, written as inline parameter bindings.
    name, description
        Of the system.

    Raises
    ------
    ConnectionConfigError
        A connection does not fit the FMUs (see :func:`cosim.master.connections.check_connections`).
    ParameterError
        A parameter names an unknown instance, a non-parameter, or is not finite.
    CosimError
        ``h``, ``t0`` or ``t_stop`` are not usable, or the result fails the SSP 1.0 schema.
    """
    _check_times(h, t0, t_stop)
    paths = {inst: Path(p) for inst, p in fmus.items()}
    descriptions = {inst: _read_description(p) for inst, p in paths.items()}
    conns = as_connections(connections)
    parameters = parameters or {}
    _check_system(descriptions, paths, conns, parameters)
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": name})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": name, **({"description": description} if description else {})})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units_used: dict[str, object] = {}
    for inst, md in descriptions.items():
        _component(elements, inst, md, paths[inst], parameters.get(inst, {}), units_used)
    connections_el = ET.SubElement(system, _q("ssd", "Connections"))
    for c in conns:
        ET.SubElement(connections_el, _q("ssd", "Connection"), {
            "startElement": c.src, "startConnector": c.src_var,
            "endElement": c.dst, "endConnector": c.dst_var,
        })
    if units_used:
        units = ET.SubElement(root, _q("ssd", "Units"))
        for unit, definition in sorted(units_used.items()):
            u = ET.SubElement(units, _q("ssc", "Unit"), {"name": unit})
            ET.SubElement(u, _q("ssc", "BaseUnit"), _base_unit_attributes(definition))
    _default_experiment(root, t0, t_stop, h)
    ET.indent(root, space="  ")
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    validate_ssd(text)
    return text


def _base_unit_attributes(definition) -> dict[str, str]:
    """``ssc:BaseUnit`` attributes from an fmpy ``Unit`` (SI exponents, factor, offset)."""
    base = getattr(definition, "baseUnit", None)
    if base is None:
        return {}
    attrs = {}
    for b in _BASE_UNITS:
        e = int(getattr(base, b, 0) or 0)
        if e:
            attrs[b] = str(e)
    factor = float(getattr(base, "factor", 1.0) or 1.0)
    offset = float(getattr(base, "offset", 0.0) or 0.0)
    if factor != 1.0:
        attrs["factor"] = _number(factor)
    if offset != 0.0:
        attrs["offset"] = _number(offset)
    return attrs


def schema_path() -> Path:
    """The SSP 1.0 ``SystemStructureDescription.xsd`` shipped with fmpy."""
    import fmpy

    path = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    if not path.is_file():
        raise CosimError(f"fmpy {fmpy.__version__} ships no SSP schema at {path}; install fmpy >= 0.3.20")
    return path


def validate_ssd(text: str | bytes) -> None:
    """Check an SSD against the SSP 1.0 schema; :class:`~cosim.errors.CosimError` listing every violation."""
    from lxml import etree

    schema = etree.XMLSchema(etree.parse(str(schema_path())))
    data = text.encode() if isinstance(text, str) else text
    try:
        doc = etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        raise CosimError(f"the SSD is not well-formed XML: {exc}") from exc
    if not schema.validate(doc):
        problems = "\n".join(f"  line {e.line}: {e.message}" for e in schema.error_log)
        raise CosimError(f"the SSD does not conform to the SSP 1.0 schema:\n{problems}")


def write_ssp(
    path: str | Path,
    fmus: Mapping[str, str | Path],
    connections: Iterable[Connection | str],
    h: float,
    t_stop: float,
    t0: float = 0.0,
    parameters: Mapping[str, Mapping[str, float]] | None = None,
    name: str = "ARNNManipulator",
    description: str = "",
) -> Path:
    """Write ``path`` (an ``.ssp`` zip: ``SystemStructure.ssd`` and ``resources/<fmu>``); return it.

    The arguments are those of :func:`system_structure_xml`.  Two instances may share one FMU
    file; it is stored once.  The archive is written to a temporary name and renamed, so a
    failed export never leaves a partial file.
    """
    path = Path(path)
    text = system_structure_xml(fmus, connections, h, t_stop, t0, parameters, name, description)
    files = {Path(p).name: Path(p) for p in fmus.values()}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.part")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_NAME, text)
            for fname, src in sorted(files.items()):
                zf.write(src, f"{RESOURCES}/{fname}")
        partial.replace(path)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise CosimError(f"writing {path} failed: {exc}") from exc
    return path
