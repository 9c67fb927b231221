"""The win64 DLL of every FMI 3.0 FMU, executed: ``c/fmu_driver3.c`` runs the script of
:mod:`test_interop_wine` on the ``x86_64-linux`` .so (natively) and on the ``x86_64-windows``
.dll (under Wine), and every output and local agrees; the FMI 3.0 .so computes bit for bit what
the FMI 2.0 .so of the same model computes.

The script is the FMI 2.0 one in FMI 3.0 form: the same non-default parameters
(:data:`interop_setup.PARAMETERS`, each set as its whole array, the other elements at their
start values), the same :data:`test_interop_wine.N_STEPS` steps of :data:`test_interop_wine.H`
with the same inputs (:func:`test_interop_wine.input_sequence`), each input array set whole before
each step, every output and local array read after it.  The columns are matched to the FMI 2.0
scalars by name (``W_M[1,2,3]`` is element (1, 2, 3) of ``W_M`` in row-major order, ``der(x[2])``
element 2 of ``der(x)``).

Bit for bit: as for FMI 2.0, the win64 DLL takes sin, cos and exp from mingw-w64's libmingwex,
which rounds some arguments otherwise than glibc
(``test_interop_wine.test_mingw_sin_cos_exp_round_some_arguments_otherwise_than_glibc``), so
the two platforms agree to about 1e-15 of each variable's scale.  On one platform the two FMI
versions run the same runtime, model code and compiler flags: equal bits, for Linux and, under
Wine, for Windows (tested), so which FMUs are bit for bit across the platforms is the FMI 2.0
module's measured ``BIT_FOR_BIT``, asserted here again.
"""

from __future__ import annotations

import itertools
import zipfile
from pathlib import Path

import numpy as np
import pytest

from interop_setup import PARAMETERS, SPECS, model_spec
from test_interop_wine import BIT_FOR_BIT, H, N_STEPS, RTOL, Extracted, input_sequence, unzipped
from win64_build import MINGW_INSTALL, dll_exports, dll_imports, have_mingw, pe_machine
from wine_driver import WINE, DriverFailed, bits, build_twice, run_driver, script, windows_path

DRIVER3_C = Path(__file__).parent / "c" / "fmu_driver3.c"


@pytest.fixture(scope="session")
def drivers3(wine, tmp_path_factory):
    """:data:`DRIVER3_C` built natively (``fmu_driver3``) and for win64 (``fmu_driver3.exe``);
    skips with the ``wine`` fixture when mingw-w64 or Wine is missing."""
    return build_twice(DRIVER3_C, tmp_path_factory.mktemp("driver3"), ("-ldl",))


@pytest.fixture(scope="session")
def fmu3_paths(tmp_path_factory) -> dict[str, Path]:
    """Model identifier -> the FMI 3.0 ``.fmu`` of the same spec as :func:`conftest.fmu_paths`."""
    from fmu_src import build_fmu

    out = tmp_path_factory.mktemp("interop_fmus3")
    return {ident: Path(build_fmu(model_spec(ident), out, fmi_version=3)) for ident in SPECS}


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The FMI 2.0 scalar names of an FMI 3.0 variable's elements, in row-major order:
    ``q`` (3,) -> ``q[1]`` .. ``q[3]``; ``der(W_G)`` (3, 5) -> ``der(W_G[1,1])`` ..; a scalar is
    its own name."""
    if not shape:
        return [name]
    der = name.startswith("der(") and name.endswith(")")
    base = name[4:-1] if der else name
    names = [f"{base}[{','.join(map(str, idx))}]"
             for idx in itertools.product(*(range(1, d + 1) for d in shape))]
    return [f"der({n})" for n in names] if der else names


class Extracted3:
    """One FMI 3.0 FMU unzipped: its token, binaries, resource folder and Float64 variables."""

    def __init__(self, fmu: Path, where: Path):
        md, mid, self.so, self.dll, self.resources = unzipped(fmu, where, "x86_64-linux", "x86_64-windows")
        self.ident, self.token, self.h = mid, md.guid, H
        by_vr = {v.valueReference: v for v in md.modelVariables}
        self.vr, self.shape, self.start, self.elements = {}, {}, {}, {}
        floats = [v for v in md.modelVariables if v.type == "Float64" and v.causality != "independent"]
        for v in sorted(floats, key=lambda v: v.valueReference):
            shape = tuple(int(d.start) if d.start is not None else int(by_vr[d.valueReference].start)
                          for d in v.dimensions or [])
            self.vr[v.name], self.shape[v.name] = v.valueReference, shape
            self.elements[v.name] = element_names(v.name, shape)
            if v.start is not None:
                self.start[v.name] = [float(x) for x in str(v.start).split()]
        ordered = sorted(floats, key=lambda v: v.valueReference)
        self.inputs = [v.name for v in ordered if v.causality == "input"]
        # event_indicator: FMI 3.0's variable of the Model Exchange event indicators, which FMI
        # 2.0 reads with fmi2GetEventIndicators instead (no FMI 2.0 scalar to compare with)
        self.read = [v.name for v in ordered if v.causality in ("output", "local") and v.name != "event_indicator"]
        self.outputs = [v.name for v in ordered if v.causality == "output"]

    def size(self, name: str) -> int:
        return len(self.elements[name])

    def columns(self, names: list[str]) -> list[str]:
        """The FMI 2.0 names of the elements of ``names``, in the order the driver prints them."""
        return [e for n in names for e in self.elements[n]]


def script3(fmu: Extracted3, parameters: dict[str, float], read: list[str], inputs: np.ndarray) -> str:
    """The driver's script (see ``c/fmu_driver3.c``): ``parameters`` by FMI 2.0 scalar name (each
    array set whole, from its start values), ``read`` arrays printed, one row of ``inputs`` (the
    elements of :attr:`Extracted3.inputs` in order) set before each step of ``fmu.h``."""
    values = {}
    for scalar, x in parameters.items():
        array = next(n for n, e in fmu.elements.items() if scalar in e)
        values.setdefault(array, list(fmu.start[array]))[fmu.elements[array].index(scalar)] = x
    lines = [f"set {fmu.vr[n]} " + " ".join(bits(x) for x in v) for n, v in values.items()]
    lines += ["get " + " ".join(f"{fmu.vr[n]}:{fmu.size(n)}" for n in read), "init"]
    for row in inputs:
        at = 0
        for name in fmu.inputs:
            k = fmu.size(name)
            lines.append(f"set {fmu.vr[name]} " + " ".join(bits(float(x)) for x in row[at:at + k]))
            at += k
        assert at == len(row)
        lines.append(f"step {bits(fmu.h)} 1")
    return "\n".join(lines) + "\n"


def role(ident: str) -> str:
    return "plant" if ident == "ManipulatorPlant" else "controller"


@pytest.fixture(scope="session")
def extracted3(fmu3_paths, tmp_path_factory) -> dict[str, Extracted3]:
    return {ident: Extracted3(p, tmp_path_factory.mktemp(f"wine3_{ident}"))
            for ident, p in fmu3_paths.items()}


@pytest.fixture(scope="session")
def extracted2(fmu_paths, tmp_path_factory) -> dict[str, Extracted]:
    return {ident: Extracted(p, tmp_path_factory.mktemp(f"wine2_{ident}")) for ident, p in fmu_paths.items()}


def windows_resources(folder: Path) -> str:
    """An FMI 3.0 resource path as the DLL sees it under Wine (a native path, trailing ``\\``)."""
    return windows_path(folder) + "\\"


@pytest.fixture(scope="session")
def runs3(drivers3, wine, extracted3) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """FMU -> (rows of the x86_64-linux .so, rows of the x86_64-windows .dll under Wine)."""
    native, exe = drivers3
    out = {}
    for ident, fmu in extracted3.items():
        text = script3(fmu, PARAMETERS[role(ident)], fmu.read, input_sequence(fmu))
        linux = run_driver([str(native)], str(fmu.so), fmu.token, f"{fmu.resources}/", text)
        windows = run_driver([WINE, str(exe)], windows_path(fmu.dll), fmu.token,
                             windows_resources(fmu.resources), text, env=wine)
        out[ident] = (linux, windows)
    return out


@pytest.fixture(scope="session")
def runs2(drivers, wine, extracted2, extracted3) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """FMU -> (linux64 .so rows, win64 .dll rows) of the FMI 2.0 FMU (``c/fmu_driver.c``), reading
    the FMI 2.0 scalars of the FMI 3.0 read arrays, in their order."""
    native, exe = drivers
    out = {}
    for ident, fmu2 in extracted2.items():
        fmu3 = extracted3[ident]
        parameters = {fmu2.vr[name]: x for name, x in PARAMETERS[role(ident)].items()}
        assert fmu3.columns(fmu3.inputs) == fmu2.inputs
        text = script(parameters, [fmu2.vr[n] for n in fmu3.columns(fmu3.read)], fmu2.h,
                      [fmu2.vr[n] for n in fmu2.inputs], input_sequence(fmu2))
        linux = run_driver([str(native)], str(fmu2.so), fmu2.guid, fmu2.resources.as_uri(), text)
        windows = run_driver([WINE, str(exe)], windows_path(fmu2.dll), fmu2.guid,
                             "file:///" + windows_path(fmu2.resources).replace("\\", "/"), text, env=wine)
        out[ident] = (linux, windows)
    return out


def relative_differences(reference: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Per column: the largest difference relative to the column's largest magnitude in
    ``reference`` (0 where both are all zero)."""
    scale = np.max(np.abs(reference), axis=0)
    err = np.max(np.abs(other - reference), axis=0)
    return np.divide(err, scale, out=np.where(err > 0, np.inf, 0.0), where=scale > 0)


@pytest.mark.parametrize("ident", SPECS)
def test_fmi3_win64_dll_computes_what_the_linux_so_computes(runs3, extracted3, ident):
    linux, windows = runs3[ident]
    fmu = extracted3[ident]
    names = ["time", *fmu.columns(fmu.read)]
    assert linux.shape == windows.shape == (N_STEPS + 1, len(names))
    assert np.all(np.isfinite(linux)) and np.all(np.isfinite(windows))
    np.testing.assert_array_equal(windows[:, 0], linux[:, 0])          # the communication points
    rel = relative_differences(linux, windows)
    bad = [f"{names[j]}: {rel[j]:.3g}" for j in np.flatnonzero(rel > RTOL)]
    assert not bad, f"{ident}: win64 differs from linux64 by more than {RTOL:g} relative: {bad}"
    outputs = [names.index(n) for n in fmu.columns(fmu.outputs)]
    assert outputs and np.all(np.ptp(linux[:, outputs], axis=0) > 1e-3)  # every output moves


@pytest.mark.parametrize("ident", SPECS)
def test_fmi3_bit_for_bit_where_measured(runs3, extracted3, ident):
    linux, windows = runs3[ident]
    same = np.array_equal(linux.view(np.int64), windows.view(np.int64))
    names = ["time", *extracted3[ident].columns(extracted3[ident].read)]
    differing = [n for j, n in enumerate(names) if not np.array_equal(linux[:, j], windows[:, j])]
    assert same == BIT_FOR_BIT[ident], (
        f"{ident}: bit for bit {same}, expected {BIT_FOR_BIT[ident]} (update BIT_FOR_BIT); "
        f"variables that differ: {differing[:10]}")


@pytest.mark.parametrize("ident", SPECS)
def test_fmi3_and_fmi2_compute_the_same_bits_on_each_platform(runs3, runs2, ident):
    """Same runtime, model code and flags: the FMI 3.0 rows equal the FMI 2.0 rows of the same
    script, on Linux and on Windows."""
    linux3, windows3 = runs3[ident]
    linux2, windows2 = runs2[ident]
    assert linux3.shape == linux2.shape
    assert np.array_equal(linux3.view(np.int64), linux2.view(np.int64))
    assert np.array_equal(windows3.view(np.int64), windows2.view(np.int64))


@pytest.mark.parametrize("ident", SPECS)
def test_fmi3_win64_dll_exports_only_fmi3_functions(extracted3, ident):
    if not have_mingw():
        pytest.skip(f"mingw-w64 is not installed, so the FMUs ship no win64 binary: {MINGW_INSTALL}")
    dll = extracted3[ident].dll
    assert pe_machine(dll) == "pei-x86-64"
    exports = dll_exports(dll)
    assert len(exports) == 75 and all(n.startswith("fmi3") for n in exports), sorted(exports)
    assert dll_imports(dll) == {"KERNEL32.dll", "msvcrt.dll"}


@pytest.mark.parametrize("ident", SPECS)
def test_fmi3_fmu_with_both_platforms_validates(fmu3_paths, ident):
    from fmpy.validation import validate_fmu

    if not have_mingw():
        pytest.skip(f"mingw-w64 is not installed, so the FMUs ship no win64 binary: {MINGW_INSTALL}")
    with zipfile.ZipFile(fmu3_paths[ident]) as zf:
        binaries = {n for n in zf.namelist() if n.startswith("binaries/")}
    assert binaries == {f"binaries/x86_64-linux/{ident}.so", f"binaries/x86_64-windows/{ident}.dll"}
    assert validate_fmu(str(fmu3_paths[ident])) == []


@pytest.mark.parametrize("bad", ["nan_input", "wrong_token", "non_finite_state"])
def test_a_refused_fmi3_call_is_the_same_status_and_message_under_wine(drivers3, wine, extracted3, bad):
    native, exe = drivers3
    ident = "ManipulatorPlant" if bad == "non_finite_state" else "ARNNController"
    fmu = extracted3[ident]
    token = "{00000000-0000-0000-0000-000000000000}" if bad == "wrong_token" else fmu.token
    inputs = input_sequence(fmu)[:3]
    if bad == "nan_input":
        inputs[2, 1] = np.nan                                # q[2] before the third step
    elif bad == "non_finite_state":
        inputs[2, :] = 1e300                                 # tau before the third step
    text = script3(fmu, {}, [fmu.outputs[0]], inputs)
    failed = {}
    for platform, command, binary, resources, env in (
            ("linux", [str(native)], str(fmu.so), f"{fmu.resources}/", None),
            ("windows", [WINE, str(exe)], windows_path(fmu.dll), windows_resources(fmu.resources), wine)):
        with pytest.raises(DriverFailed) as info:
            run_driver(command, binary, token, resources, text, env=env)
        failed[platform] = info.value
    linux, windows = failed["linux"], failed["windows"]
    assert linux.returncode == windows.returncode == 3, windows.stderr
    assert windows.stderr.replace("\r\n", "\n") == linux.stderr
    assert windows.stdout.replace("\r\n", "\n") == linux.stdout
    assert "fmi2" not in linux.stderr
    step_line = [i for i, line in enumerate(text.splitlines(), 1) if line.startswith("step")]
    if bad == "wrong_token":
        assert linux.stdout == ""
        assert (f'fmi3InstantiateCoSimulation: instantiationToken mismatch: got "{token}", this binary '
                f'of ARNNController has "{fmu.token}"') in linux.stderr
        assert "fmu_driver3: fmi3InstantiateCoSimulation returned NULL" in linux.stderr
    elif bad == "nan_input":
        assert len(linux.stdout.splitlines()) == 3           # the initial row and two steps
        nan_line = step_line[1] + 1                          # q, the first input set of step 3
        assert f"fmi3SetFloat64: variable q[2] (vr {fmu.vr['q']}) = nan refused" in linux.stderr
        assert f"fmu_driver3: fmi3SetFloat64 returned fmi3Error (script line {nan_line})" in linux.stderr
    else:
        assert len(linux.stdout.splitlines()) == 3
        t0 = float(linux.stdout.splitlines()[-1].split()[0])
        assert "[fmi3Discard] logStatusError: fmi3DoStep: the state became non-finite" in linux.stderr
        assert f"(lastSuccessfulTime = {t0:.16g})" in linux.stderr
        assert f"fmu_driver3: fmi3DoStep returned fmi3Discard (script line {step_line[2]})" in linux.stderr
