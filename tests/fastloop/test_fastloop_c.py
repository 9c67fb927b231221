"""loop.c on its own: a C harness drives fl_advance over two fake FMUs (tests/fastloop/c/), checked
against the rows worked out here, and run under valgrind's memcheck when it is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

HARNESS = Path(__file__).with_name("c") / "loop_harness.c"


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    from cosim.master.fastloop.build import SOURCE

    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found: the C harness of loop.c cannot be built")
    exe = tmp_path_factory.mktemp("harness") / "loop_harness"
    subprocess.run([gcc, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(SOURCE.parent),
                    str(HARNESS), "-o", str(exe), "-lm"], check=True, capture_output=True, text=True)
    return exe


def _expected(fail_at: int | None):
    """Gauss-Seidel over the fakes: at point k both have taken k steps, y_i = 10 i + k; FMU 0's input
    is y_1, FMU 1's is y_0; rows at k = 0, 3, ..., 18 and the last, 20; t = 0.5 + 0.25 k."""
    ks = [k for k in range(21) if k % 3 == 0 or k == 20]
    if fail_at is not None:
        ks = [k for k in ks if k <= fail_at]
    return np.array([[0.5 + 0.25 * k, k, 10 + k, 10 + k, k] for k in ks], dtype=float)


def _run(exe: Path, *args: str, valgrind: bool = False) -> list[str]:
    cmd = [str(exe), *args]
    if valgrind:
        cmd = ["valgrind", "--error-exitcode=99", "--leak-check=full", "-q", *cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines()


def _rows(lines: list[str]) -> np.ndarray:
    n = int(lines[0].split()[1])
    return np.array([[float(x) for x in line.split()] for line in lines[1:1 + n]]).reshape(n, 5)


def test_chunked_run_records_the_rows_worked_out_by_hand(harness):
    lines = _run(harness)
    assert lines[-1] == "done"
    np.testing.assert_array_equal(_rows(lines), _expected(None))


def test_a_discard_stops_after_recording_its_point_and_reports_the_call(harness):
    lines = _run(harness, "9")  # fake FMU 1 rejects its 10th doStep (from k = 9)
    np.testing.assert_array_equal(_rows(lines), _expected(9))
    # k = 9, reason fmi-status (0), instance 1, call fmi2DoStep (3), status fmi2Discard (2), no exchange op
    assert lines[-1] == "stop 9 0 1 3 2 -1"


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed (apt-get install valgrind)")
def test_memcheck_finds_no_error_or_leak(harness):
    assert _run(harness, valgrind=True)[-1] == "done"
    assert _run(harness, "9", valgrind=True)[-1].startswith("stop 9")
