"""The CI runner of the benchmarks' short modes (``.ci/benchmarks-smoke``).

CI runs every ``benchmarks/*.py --smoke`` with it; these tests run it on a folder of stand-in
scripts, so that what it reports for a benchmark that works, crashes, hangs or has no short mode
is checked without the cost of the real benchmarks.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNNER = ROOT / ".ci" / "benchmarks-smoke"

SMOKE = "import argparse\nap = argparse.ArgumentParser()\nap.add_argument('--smoke', action='store_true')\n"

pytestmark = pytest.mark.skipif(shutil.which("bash") is None or shutil.which("timeout") is None,
                                reason="the runner is a bash script using coreutils' timeout")


def _run(folder: Path, **env) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(RUNNER), str(folder)], capture_output=True, text=True,
                          env={**os.environ, "PYTHON": sys.executable, **env}, timeout=120)


def test_every_short_mode_runs_and_its_figures_are_shown(tmp_path):
    (tmp_path / "a.py").write_text(SMOKE + "args = ap.parse_args()\nprint('figure', 1.5 if args.smoke else 9)\n")
    (tmp_path / "b.py").write_text(SMOKE + "ap.parse_args()\nprint('other figure 2.5')\n")
    proc = _run(tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "figure 1.5" in proc.stdout and "other figure 2.5" in proc.stdout
    assert f"ok      {tmp_path}/a.py" in proc.stdout and f"ok      {tmp_path}/b.py" in proc.stdout


def test_a_crash_a_missing_short_mode_and_a_hang_each_fail_by_name_and_the_rest_still_run(tmp_path):
    (tmp_path / "a_crash.py").write_text("from cosim.no_such_module import PLANT\n")
    (tmp_path / "b_no_smoke.py").write_text("import argparse\nargparse.ArgumentParser().parse_args()\n")
    (tmp_path / "c_hangs.py").write_text(SMOKE + "ap.parse_args()\nimport time\ntime.sleep(60)\n")
    (tmp_path / "d_fine.py").write_text(SMOKE + "ap.parse_args()\nprint('still ran')\n")
    proc = _run(tmp_path, SMOKE_TIMEOUT="2")
    assert proc.returncode == 1
    out = proc.stdout
    assert "No module named 'cosim.no_such_module'" in out  # the benchmark's own output is shown
    assert f"FAILED  {tmp_path}/a_crash.py: failed with exit status 1" in out
    assert f"FAILED  {tmp_path}/b_no_smoke.py: has no --smoke option" in out
    assert f"FAILED  {tmp_path}/c_hangs.py: took more than 2 s" in out
    assert "still ran" in out and f"ok      {tmp_path}/d_fine.py" in out


def test_an_empty_folder_is_a_failure_not_a_pass(tmp_path):
    proc = _run(tmp_path)
    assert proc.returncode == 1
    assert "no benchmark in" in proc.stderr


def test_ci_runs_the_runner_on_the_benchmarks_after_the_tests():
    lines = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()
             if ln.strip() and not ln.lstrip().startswith("#")]
    assert lines.index("bash .ci/benchmarks-smoke") > lines.index(".venv/bin/python -m pytest")
