"""The win64 DLL of every FMU, executed: ``c/fmu_driver.c`` runs the same script on the linux64 .so
(natively) and on the win64 .dll (under Wine), and every output and local agrees.

The script sets the interop tests' non-default parameters (:data:`interop_setup.PARAMETERS`), then
takes :data:`N_STEPS` steps of :data:`H` with inputs that change every step: the plant
gets a torque of tens of N m on each joint (its disturbance tau_d is on by default); a controller
gets q, qd a fraction of its reference trajectory away from it, so z1, z2 and the adaptive laws
are far from zero.  Every variable read after each step must agree within :data:`RTOL` of its
largest magnitude over the run.

Bit for bit: the win64 DLL takes sin, cos and exp from mingw-w64's libmingwex, linked into it (it
imports no maths from msvcrt.dll), not from glibc, and the two round about 0.1 % of arguments
differently (``test_mingw_sin_cos_exp_round_some_arguments_otherwise_than_glibc``), so the outputs
agree to about 1e-15 of each variable's scale rather than exactly; :data:`BIT_FOR_BIT` is what was
measured.  Under Wine the DLL's own code runs on the CPU unchanged, so Windows should give the
same bits.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from interop_setup import PARAMETERS, SPECS
from wine_driver import LIBM_PROBE_C, WINE, DriverFailed, build_twice, run, run_driver, script, windows_path

#: Steps per run (of the FMU's default experiment step, 1e-3 s).
N_STEPS = 400
#: The communication step (s): 400 steps of 1 ms let every output move (the FMUs' default
#: experiment, the paper's 1e-5 s, would cover 4 ms only).
H = 1e-3
#: Agreement of the two platforms, relative to each variable's largest magnitude over the run.
RTOL = 1e-12
#: Which FMUs compute every variable bit for bit on both platforms (measured).
BIT_FOR_BIT = {
    "ManipulatorPlant": False,
    "ARNNController": False,
    "RBFNNController": False,
    "BacksteppingController": False,
    "PDController": False,
}


def unzipped(fmu, where, linux: str, windows: str):
    """``(model description, identifier, .so, .dll, resources)`` of ``fmu`` extracted into
    ``where``, with the platform folders ``binaries/<linux>``, ``binaries/<windows>``."""
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    md = read_model_description(str(fmu))
    mid = md.coSimulation.modelIdentifier
    return (md, mid, where / "binaries" / linux / f"{mid}.so", where / "binaries" / windows / f"{mid}.dll",
            where / "resources")


class Extracted:
    """One FMU unzipped: its GUID, binaries, resource location and variables."""

    def __init__(self, fmu, where):
        md, mid, self.so, self.dll, self.resources = unzipped(fmu, where, "linux64", "win64")
        self.ident, self.guid, self.h = mid, md.guid, H
        self.vr = {v.name: v.valueReference for v in md.modelVariables if v.type == "Real"}
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.read = [v.name for v in md.modelVariables if v.causality in ("output", "local")]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]


@pytest.fixture(scope="session")
def extracted(fmu_paths, tmp_path_factory) -> dict[str, Extracted]:
    return {ident: Extracted(p, tmp_path_factory.mktemp(f"wine_{ident}")) for ident, p in fmu_paths.items()}


def input_sequence(fmu: Extracted) -> np.ndarray:
    """One row of inputs per step, at the step's start time t = k h."""
    t = np.arange(N_STEPS)[:, None] * fmu.h
    j = np.arange(1, 4)[None, :]
    if fmu.ident == "ManipulatorPlant":                       # tau[1..3], N m
        tau = 30.0 * np.sin(5.0 * t + j) + np.array([40.0, 15.0, 3.0])
        return tau
    # q[1..3], qd[1..3]: 0.8 of the default reference (amplitudes 1, 0.5, 1 rad) plus an offset
    amplitude, omega = np.array([1.0, 0.5, 1.0]), np.array([1.5, 2.0, 1.5])
    q = 0.8 * amplitude * np.sin(omega * t) + 0.1 * j
    qd = 0.8 * amplitude * omega * np.cos(omega * t) - 0.2
    return np.hstack([q, qd])


def fmu_script(fmu: Extracted) -> str:
    role = "plant" if fmu.ident == "ManipulatorPlant" else "controller"
    parameters = {fmu.vr[name]: value for name, value in PARAMETERS[role].items()}
    return script(parameters, [fmu.vr[n] for n in fmu.read], fmu.h,
                  [fmu.vr[n] for n in fmu.inputs], input_sequence(fmu))


@pytest.fixture(scope="session")
def runs(drivers, wine, extracted) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """FMU -> (rows of the linux64 .so, rows of the win64 .dll under Wine)."""
    native, exe = drivers
    out = {}
    for ident, fmu in extracted.items():
        text = fmu_script(fmu)
        linux = run_driver([str(native)], str(fmu.so), fmu.guid, fmu.resources.as_uri(), text)
        windows = run_driver([WINE, str(exe)], windows_path(fmu.dll), fmu.guid,
                             "file:///" + windows_path(fmu.resources).replace("\\", "/"), text, env=wine)
        out[ident] = (linux, windows)
    return out


@pytest.mark.parametrize("ident", SPECS)
def test_win64_dll_computes_what_the_linux_so_computes(runs, extracted, ident):
    linux, windows = runs[ident]
    names = ["time", *extracted[ident].read]
    assert linux.shape == windows.shape == (N_STEPS + 1, len(names))
    assert np.all(np.isfinite(linux)) and np.all(np.isfinite(windows))
    np.testing.assert_array_equal(windows[:, 0], linux[:, 0])          # the communication points
    scale = np.max(np.abs(linux), axis=0)
    err = np.max(np.abs(windows - linux), axis=0)
    bad = [f"{names[j]}: {err[j]:.3g} of {scale[j]:.3g}" for j in np.flatnonzero(err > RTOL * scale)]
    assert not bad, f"{ident}: win64 differs from linux64 by more than {RTOL:g} relative: {bad}"
    # the run goes somewhere: every output moves
    outputs = [names.index(n) for n in extracted[ident].outputs]
    assert outputs and np.all(np.ptp(linux[:, outputs], axis=0) > 1e-3)


@pytest.mark.parametrize("ident", SPECS)
def test_bit_for_bit_where_measured(runs, extracted, ident):
    linux, windows = runs[ident]
    same = np.array_equal(linux.view(np.int64), windows.view(np.int64))
    differing = [n for j, n in enumerate(["time", *extracted[ident].read])
                 if not np.array_equal(linux[:, j], windows[:, j])]
    assert same == BIT_FOR_BIT[ident], (
        f"{ident}: bit for bit {same}, expected {BIT_FOR_BIT[ident]} (update BIT_FOR_BIT and the "
        f"README's win64 paragraph); variables that differ: {differing[:10]}")


@pytest.mark.parametrize("bad", ["nan_input", "wrong_guid"])
def test_a_refused_call_is_an_error_status_under_wine_as_on_linux(drivers, wine, extracted, bad):
    native, exe = drivers
    fmu = extracted["ARNNController"]
    guid = "{00000000-0000-0000-0000-000000000000}" if bad == "wrong_guid" else fmu.guid
    inputs = input_sequence(fmu)[:3]
    inputs[2, 1] = np.nan                                    # q[2] before the third step
    text = script({}, [fmu.vr["tau[1]"]], fmu.h, [fmu.vr[n] for n in fmu.inputs], inputs)
    failed = {}
    for platform, command, binary, env in (("linux64", [str(native)], str(fmu.so), None),
                                           ("win64", [WINE, str(exe)], windows_path(fmu.dll), wine)):
        with pytest.raises(DriverFailed) as info:
            run_driver(command, binary, guid, "file:///unused", text, env=env)
        failed[platform] = info.value
    linux, windows = failed["linux64"], failed["win64"]
    assert linux.returncode == windows.returncode == 3, windows.stderr
    assert windows.stderr.replace("\r\n", "\n") == linux.stderr
    assert windows.stdout.replace("\r\n", "\n") == linux.stdout
    if bad == "wrong_guid":
        assert linux.stdout == ""
        assert f'GUID mismatch: got "{guid}", this binary of ARNNController has "{fmu.guid}"' in linux.stderr
        assert "fmu_driver: fmi2Instantiate returned NULL" in linux.stderr
    else:
        assert len(linux.stdout.splitlines()) == 3           # the initial row and two steps
        nan_line = text.splitlines().index(f"set {fmu.vr['q[2]']} 7ff8000000000000") + 1
        assert f"fmi2SetReal: variable q[2] (vr {fmu.vr['q[2]']}) = nan refused" in linux.stderr
        assert f"fmu_driver: fmi2SetReal returned fmi2Error (script line {nan_line})" in linux.stderr


def test_mingw_sin_cos_exp_round_some_arguments_otherwise_than_glibc(drivers, wine, rng, tmp_path):
    # Why BIT_FOR_BIT is all False: the same probe built against glibc and mingw-w64's libm.
    native, exe = build_twice(LIBM_PROBE_C, tmp_path, ("-lm",))
    # the arguments the FMUs meet: angles and phases, and the RBF exponents -||x - c||^2 / b^2 <= 0
    x = np.concatenate([rng.uniform(-10.0, 10.0, 100_000), -rng.exponential(5.0, 100_000)])
    args = tmp_path / "x.bin"
    x.tofile(args)
    for command, env in (([str(native), str(args), str(tmp_path / "glibc.bin")], None),
                         ([WINE, str(exe), windows_path(args), windows_path(tmp_path / "mingw.bin")], wine)):
        returncode, _, err = run(command, env=env)
        assert returncode == 0, err
    glibc = np.fromfile(tmp_path / "glibc.bin").reshape(-1, 3)
    mingw = np.fromfile(tmp_path / "mingw.bin").reshape(-1, 3)
    assert glibc.shape == mingw.shape == (len(x), 3)
    for j, name in enumerate(("sin", "cos", "exp")):
        a, b = glibc[:, j], mingw[:, j]
        differ = np.mean(a != b)
        assert 0 < differ < 0.01, f"{name}: {differ:.4%} of the arguments differ"
        assert np.all(np.abs(a - b) <= 2.0**-51 * np.maximum(1.0, np.abs(a))), name
