"""Complete instance life cycles leak nothing, for every API (FMI 2.0 and 3.0, Co-Simulation and
Model Exchange): one C driver (c/lifecycle_driver.c), the cycle written once over a table of
each version's operations, run under valgrind memcheck on the toy model and on the paper's
FMUs.  FMI 2.0's allocation callbacks also count live blocks (zero at the end, also without
valgrind); FMI 3.0 allocates with the C library, which memcheck counts."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmi3_harness import built, unzipped
from fmu_src.fmi_headers import headers_dir
from harness import APIS

DRIVER = Path(__file__).parent / "c" / "lifecycle_driver.c"


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("driver") / "lifecycle_driver"
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(headers_dir()),
                    str(DRIVER), "-o", str(exe), "-ldl", "-lm"], check=True)
    return exe


def _args(where: Path, version: int, interface: str, cycles: int) -> list[str]:
    """The driver's arguments: an input and an output (the first of each, their element count),
    the numbers of states and event indicators."""
    md = read_model_description(str(where))
    mid = (md.coSimulation or md.modelExchange).modelIdentifier
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    if version == 2:
        first_in, n_in = inputs[0].valueReference, sum(1 for v in inputs if v.name.split("[")[0] == inputs[0].name.split("[")[0])
        first_out, n_out = outputs[0].valueReference, sum(1 for v in outputs if v.name.split("[")[0] == outputs[0].name.split("[")[0])
        n_x, n_z = len(md.derivatives), md.numberOfEventIndicators or 0
        so = where / "binaries" / "linux64" / f"{mid}.so"
    else:
        def size(v):
            n = 1
            for d in v.dimensions or []:
                n *= int(d.start) if d.start is not None else 3
            return n
        first_in, n_in = inputs[0].valueReference, size(inputs[0])
        first_out, n_out = outputs[0].valueReference, size(outputs[0])
        by_vr = {v.valueReference: v for v in md.modelVariables}
        n_x = sum(size(by_vr[u.variable.valueReference]) for u in md.derivatives)
        n_z = sum(size(by_vr[u.variable.valueReference]) for u in md.eventIndicators)
        so = where / "binaries" / "x86_64-linux" / f"{mid}.so"
    return [str(version), interface, str(so), md.guid, str(first_in), str(n_in), str(first_out), str(n_out),
            str(n_x), str(n_z), str(cycles)]


def _memcheck(driver: Path, args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=all",
                           "--errors-for-leak-kinds=all", "--error-exitcode=99", str(driver), *args],
                          capture_output=True, text=True, timeout=1200)


def _ok(proc: subprocess.CompletedProcess, cycles: int) -> None:
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    # three errors per cycle, each logged: the wrong token, the NaN, the corrupted blob
    assert f"cycles={cycles} live_blocks=0 errors_logged={3 * cycles}" in proc.stdout, proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("api", APIS, ids=lambda a: f"fmi{a[0]}-{a[1]}")
def test_toy_life_cycles_leak_nothing_under_valgrind(toy_dirs, driver, api):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind): the leak test needs memcheck")
    cycles = 2000
    proc = _memcheck(driver, _args(toy_dirs[api[0]], *api, cycles))
    _ok(proc, cycles)
    assert "ERROR SUMMARY: 0 errors" in proc.stderr and "All heap blocks were freed" in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("api", APIS, ids=lambda a: f"fmi{a[0]}-{a[1]}")
@pytest.mark.parametrize("mid", ["ManipulatorPlant", "ARNNController"])
def test_paper_fmus_life_cycles_leak_nothing_under_valgrind(tmp_path_factory, driver, api, mid):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind): the leak test needs memcheck")
    where = unzipped(tmp_path_factory, built(tmp_path_factory, mid, api[0]))
    proc = _memcheck(driver, _args(where, *api, 100))
    _ok(proc, 100)
    assert "ERROR SUMMARY: 0 errors" in proc.stderr and "All heap blocks were freed" in proc.stderr


@pytest.mark.parametrize("api", APIS, ids=lambda a: f"fmi{a[0]}-{a[1]}")
def test_life_cycles_balance_allocations_without_valgrind(tmp_path_factory, driver, api):
    where = unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant", api[0]))
    proc = subprocess.run([str(driver), *_args(where, *api, 500)], capture_output=True, text=True, timeout=300)
    _ok(proc, 500)
