"""The plant's benchmarks run in their short mode (``--smoke``) and print what they promise.

Their figures are measurements, not assertions: these tests check that each benchmark runs to the
end and prints its table and, for ``spatial_dynamics.py``, the last line's format.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def run(script: str, *args: str) -> list[str]:
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--smoke", *args],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.strip().splitlines()


def test_spatial_dynamics_smoke():
    for tool, hint in (("valgrind", "apt-get install valgrind"), ("g++", "apt-get install g++")):
        if shutil.which(tool) is None:
            pytest.skip(f"benchmarks/spatial_dynamics.py needs {tool} ({hint})")
    pytest.importorskip("pinocchio", reason="pip install pin (setup.sh installs it)")
    lines = run("spatial_dynamics.py")
    last = re.fullmatch(r"ur5 = (\d+) instr, panda = (\d+) instr, ratio to pinocchio aba: ur5 = ([\d.]+), "
                        r"panda = ([\d.]+)", lines[-1])
    assert last, lines[-1]
    assert all(int(last.group(i)) > 100 for i in (1, 2)) and all(float(last.group(i)) > 0 for i in (3, 4))
    assert any(line.startswith("panda FMU build:") for line in lines)


def test_plant_derivation_smoke():
    lines = run("plant_derivation.py")
    assert lines[-1].startswith("ur5") and "skipped" in lines[-1]


def test_plant_fmu_speed_smoke():
    lines = run("plant_fmu_speed.py", "--robot", "ur5")
    assert lines[0].startswith("spec derivation:") and len(lines) == 5
