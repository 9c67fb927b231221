"""The packager: :class:`~fmu_src.spec.ModelSpec` → ``<out_dir>/<model_identifier>.fmu``.

Steps (each in its own module): variable table (``variables.py``) → CasADi C code
(``codegen.py``) → per-FMU glue (``model_c.py``) → compile with the shared runtime in ``c/``
(``compile.py``) → ``modelDescription.xml`` (``model_description.py``) → zip.

The FMU holds ``binaries/<platform>/<id>.so``, ``binaries/win64/<id>.dll`` when Debian's
mingw-w64 cross compiler is installed (else a :class:`~fmu_src.errors.Win64Unavailable` warning,
once per process, and linux64 only), and ``sources/`` with everything needed to rebuild
those binaries (the runtime, the generated C and the FMI headers; the compilation units are listed in
``<SourceFiles>``), so ``fmpy compile`` or any FMI importer can rebuild it.

The GUID is derived from a SHA-256 of everything that determines the FMU (the spec's variable
table and serialised CasADi functions, the runtime sources, the generator modules, the compiler flags, whether a win64
binary is built and with which flags, and this packager's version); an existing FMU with the same GUID is not rebuilt.
"""

from __future__ import annotations

import datetime
import functools
import hashlib
import os
import shutil
import tempfile
import uuid
import warnings
import xml.etree.ElementTree as ET
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmu_src import closed_loop, codegen, fmi3
from fmu_src.compile import CFLAGS, WIN64_CC, WIN64_CFLAGS, compile_shared, compile_win64, win64_compiler
from fmu_src.errors import BuildError, Win64Unavailable
from fmu_src.fmi_headers import FMI2_HEADERS, headers_dir
from fmu_src.model_c import model_c_source
from fmu_src.model_description import model_description_xml
from fmu_src.spec import ModelSpec
from fmu_src.variables import variable_table

#: Bump when the packager's output changes for the same spec.
PACKAGER_VERSION = "4"

C_DIR = Path(__file__).resolve().parent / "c"
#: Shared runtime files, copied into every FMU's sources/.
RUNTIME_FILES = ("fmu_runtime.h", "fmu_entries.h", "fmu_runtime.c", "fmu_state.c",
                 "fmu_operations.c", "fmi2_functions.c")
#: The compilation units of the runtime an FMI 2.0 binary is built from (FMI 3.0: fmi3.py).
RUNTIME_UNITS = ("fmu_runtime.c", "fmu_state.c", "fmu_operations.c")
#: The packager's modules that write the generated C and the XML (hashed with the spec, so that a
#: change of the generator rebuilds the FMUs).
GENERATOR_FILES = ("codegen.py", "rk4.py", "switching.py", "model_c.py", "variables.py",
                   "model_description.py", "spec.py", "ranges.py", "closed_loop.py")


def builds_win64() -> bool:
    """Whether :func:`build_fmu` adds ``binaries/win64/<id>.dll`` (the cross compiler is here)."""
    return win64_compiler() is not None


@functools.cache
def _warn_no_win64() -> None:
    """Warn that no win64 binary is built; cached, so once per process."""
    warnings.warn(f"{WIN64_CC} is not installed: the FMUs get binaries/linux64 only, no "
                  "binaries/win64 (apt-get install gcc-mingw-w64-x86-64 to add them)",
                  Win64Unavailable, stacklevel=3)


def platform() -> str:
    """FMI 2.0 platform folder name of this machine (``linux64`` here)."""
    import fmpy  # local: fmpy takes about half a second to import; the packager needs only this name

    return fmpy.platform


def spec_hash(spec: ModelSpec, fmi_version: int = 2) -> str:
    """SHA-256 (hex) of everything that determines the FMU built from ``spec`` for FMI
    ``fmi_version`` (the FMI 2.0 hash is that of the packager without an FMI 3.0 option)."""
    h = hashlib.sha256()

    def put(text: str | bytes) -> None:
        data = text.encode() if isinstance(text, str) else text
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)

    put(f"arnn-cosim fmu_src packager {PACKAGER_VERSION}")
    put(" ".join(CFLAGS))
    put("win64 " + " ".join(WIN64_CFLAGS) if builds_win64() else "no win64")
    put(spec.model_identifier)
    put(spec.description)
    for group in (spec.parameters, spec.inputs, spec.outputs, spec.states):
        put(repr(group))
    put(repr(sorted(spec.local_outputs)))
    put(repr(spec.default_max_internal_step))
    put(spec.max_internal_step_reason)
    put(repr((spec.default_step, spec.default_stop_time)))
    for fun in (spec.ode, spec.output, spec.initial_state):
        put(fun.serialize())
    if spec.loop is not None:  # a closed loop: the two models its period steps, and the wiring
        put(spec.loop.scheme)
        put(repr((spec.loop.controller_inputs, spec.loop.plant_inputs, spec.loop.held)))
        for sub in (spec.loop.plant, spec.loop.controller):
            put(spec_hash(sub, 2))
    for name in RUNTIME_FILES:
        put((C_DIR / name).read_bytes())
    for name in GENERATOR_FILES:
        put((C_DIR.parent / name).read_bytes())
    for name in FMI2_HEADERS:
        put((headers_dir() / name).read_bytes())
    if fmi_version == 3:
        put("fmi 3.0")
        for name in fmi3.FMI3_RUNTIME_FILES:
            put((C_DIR / name).read_bytes())
        put((C_DIR.parent / "fmi3.py").read_bytes())
        for name in fmi3.FMI3_HEADERS:
            put((headers_dir() / name).read_bytes())
    return h.hexdigest()


def guid_of_hash(digest: str) -> str:
    """The modelDescription GUID for a spec hash: ``{uuid}`` from its first 128 bits."""
    return "{" + str(uuid.UUID(hex=digest[:32])) + "}"


def fmu_guid(fmu: Path) -> str | None:
    """GUID recorded in an FMU's modelDescription.xml, or None if unreadable."""
    try:
        with zipfile.ZipFile(fmu) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None
    return root.get("guid") or root.get("instantiationToken")


def write_sources(spec: ModelSpec, work: Path, guid: str, digest: str,
                  fmi_version: int = 2) -> tuple[list[str], str]:
    """Fill ``work/sources`` (runtime, headers, generated C); return the compilation units and
    the modelDescription text."""
    if fmi_version == 3:
        return _write_sources_fmi3(spec, work, guid, digest)
    mid = spec.model_identifier
    src = work / "sources"
    src.mkdir(parents=True, exist_ok=True)
    for name in RUNTIME_FILES:
        shutil.copyfile(C_DIR / name, src / name)
    for name in FMI2_HEADERS:
        shutil.copyfile(headers_dir() / name, src / name)
    table = variable_table(spec)
    generated = codegen.generate(spec, src)
    loop = closed_loop.write_parts(spec, src, generated) if spec.loop is not None else None
    (src / f"{mid}_model.c").write_text(model_c_source(spec, table, generated, guid, loop))
    units = [*RUNTIME_UNITS, "fmi2_functions.c", f"{mid}_model.c", *(loop.units if loop else ())]
    xml = model_description_xml(
        spec, table, generated, guid,
        generation_tool=f"arnn-cosim fmu_src packager {PACKAGER_VERSION} (spec sha256 {digest})",
        source_files=units,
        generation_date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    )
    return units, xml


def _write_sources_fmi3(spec: ModelSpec, work: Path, token: str, digest: str) -> tuple[list[str], str]:
    """:func:`write_sources` of an FMI 3.0 FMU (:mod:`fmu_src.fmi3`): the same runtime, CasADi
    code and glue, the FMI 3.0 entry points and the adjoint function."""
    mid = spec.model_identifier
    src = work / "sources"
    src.mkdir(parents=True, exist_ok=True)
    for name in fmi3.FMI3_RUNTIME_FILES:
        shutil.copyfile(C_DIR / name, src / name)
    for name in (*FMI2_HEADERS, *fmi3.FMI3_HEADERS):
        shutil.copyfile(headers_dir() / name, src / name)
    table = variable_table(spec)
    fmi3.fmi3_arrays(table)  # refuse a table that has no FMI 3.0 form before generating
    generated = codegen.generate(spec, src)
    loop = closed_loop.write_parts(spec, src, generated) if spec.loop is not None else None
    (src / f"{mid}_model.c").write_text(model_c_source(spec, table, generated, token, loop))
    units = [*RUNTIME_UNITS, "fmi3_functions.c", f"{mid}_model.c", *(loop.units if loop else ()),
             *fmi3.write_fmi3_sources(spec, table, generated, src)]
    (src / "buildDescription.xml").write_text(fmi3.build_description_xml(spec, units))
    xml = fmi3.model_description_xml(
        spec, table, generated, token,
        generation_tool=f"arnn-cosim fmu_src packager {PACKAGER_VERSION} (FMI 3.0, spec sha256 {digest})",
        generation_date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    )
    return units, xml


def build_fmu(spec: ModelSpec, out_dir: str | os.PathLike, *,
              build_dir: str | os.PathLike | None = None, force: bool = False,
              fmi_version: int = 2) -> Path:
    """Build ``out_dir/<model_identifier>.fmu`` from ``spec`` and return its path.

    Parameters
    ----------
    spec
        The model.
    out_dir
        Folder for the FMU (created if missing).
    build_dir
        Keep the generated sources and the binary there (emptied first); by default a
        temporary folder that is removed afterwards.
    force
        Rebuild even if ``out_dir`` already holds an FMU with the same GUID (same spec hash).
    fmi_version
        2 (the default: FMI 2.0 Co-Simulation) or 3 (FMI 3.0 Co-Simulation with array variables,
        :mod:`fmu_src.fmi3`).  Both come from the same runtime and compute the same values; an
        FMI 3.0 FMU is written to ``out_dir/<model_identifier>.fmu`` too, so give the two
        versions different folders.

    Warns
    -----
    Win64Unavailable
        Once per process, when ``x86_64-w64-mingw32-gcc`` is not installed: the FMU then holds
        ``binaries/linux64`` only.

    Raises
    ------
    BuildError
        The compiler (or the win64 cross compiler) failed (its output is in the message) or the FMU could not be written.
    SpecError
        The spec uses a name the packager reserves.
    """
    if fmi_version not in (2, 3):
        raise BuildError(f"fmi_version must be 2 or 3, not {fmi_version!r}")
    out_dir = Path(out_dir)
    mid = spec.model_identifier
    target = out_dir / f"{mid}.fmu"
    digest = spec_hash(spec, fmi_version)
    guid = guid_of_hash(digest)
    if not force and cached(target, guid):
        if build_dir is not None:
            _unpack(target, Path(build_dir))
        return target
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{mid}-build-") as tmp:
        work = Path(build_dir) if build_dir is not None else Path(tmp)
        if build_dir is not None and work.exists():
            shutil.rmtree(work)
        work.mkdir(parents=True, exist_ok=True)
        units, xml = write_sources(spec, work, guid, digest, fmi_version)
        (work / "modelDescription.xml").write_text(xml)
        binaries = _compile(work, mid, units, fmi_version)
        if len(binaries) == 1:
            _warn_no_win64()  # here, so that the warning points at the caller of build_fmu
        _zip(work, binaries, target, guid)
    return target


def _compile(work: Path, mid: str, units: list[str], fmi_version: int) -> list[Path]:
    """Compile ``work/sources`` into the linux64 binary, and the win64 one when the cross compiler
    is here; return the binaries' paths."""
    folders = ((platform(), "win64") if fmi_version == 2
               else (fmi3.platform_folder(), "x86_64-windows"))
    binary = work / "binaries" / folders[0] / f"{mid}.so"
    sources = [work / "sources" / u for u in units]
    binaries = [binary]
    if builds_win64():
        # the two compilers run side by side (each is one process waiting in a thread)
        dll = work / "binaries" / folders[1] / f"{mid}.dll"
        with ThreadPoolExecutor(max_workers=2) as pool:
            jobs = [pool.submit(compile_shared, sources, work / "sources", binary),
                    pool.submit(compile_win64, sources, work / "sources", dll)]
            for job in jobs:
                job.result()
        binaries.append(dll)
    else:
        compile_shared(sources, work / "sources", binary)
    return binaries


def _zip(work: Path, binaries: list[Path], target: Path, guid: str) -> None:
    """Zip the modelDescription, the binaries and the sources into ``target`` atomically (a
    partial file renamed into place, removed on failure) and record its checksum beside it."""
    partial = target.parent / f".{target.name}.{os.getpid()}.part"
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(work / "modelDescription.xml", "modelDescription.xml")
            for b in binaries:
                zf.write(b, b.relative_to(work).as_posix())
            for f in sorted((work / "sources").iterdir()):
                zf.write(f, f"sources/{f.name}")
        checksum = _sha256(partial)
        os.replace(partial, target)
        _checksum_path(target).write_text(f"{checksum} {guid}\n")
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise BuildError(f"writing {target} failed: {exc}") from exc


def _checksum_path(fmu: Path) -> Path:
    return fmu.with_name(f".{fmu.name}.sha256")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def cached(fmu: Path, guid: str) -> bool:
    """Whether ``fmu`` is this packager's build for ``guid``, unaltered since it was written.

    The GUID names what the FMU was built from; the SHA-256 recorded beside it (``.<name>.sha256``)
    says the file is still the one written.  A binary changed after the build, a truncated or
    replaced file, or a missing record is not reused: the FMU is rebuilt.
    """
    record = _checksum_path(fmu)
    if not (fmu.is_file() and record.is_file()) or fmu_guid(fmu) != guid:
        return False
    try:
        checksum, recorded_guid = record.read_text().split()
    except (OSError, ValueError):
        return False
    return recorded_guid == guid and _sha256(fmu) == checksum


def _unpack(fmu: Path, folder: Path) -> None:
    """The content of a cached FMU into ``folder`` (what ``build_dir`` keeps after a build)."""
    if folder.exists():
        shutil.rmtree(folder)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
