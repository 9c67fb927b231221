"""Run ``fmi-sim`` (crates.io, the rust-fmi project) on one FMU, or say why it cannot run here.

fmi-sim is an FMI 2.0 / 3.0 simulator independent of FMPy: its own bindings of the standard's C
headers (crate ``fmi-sys``), its own model-description reader (``fmi-schema``) and its own
Co-Simulation loop, modelled on the Reference FMUs' ``fmusim``.  Install it with::

    cargo install fmi-sim --version 0.7.0 --locked --root ~/.cache/arnn-cosim/tools

(Rust >= 1.85, the crate is edition 2024; ``fmi-sys`` runs bindgen, which needs libclang:
``apt-get install libclang-dev`` on Debian).  ``.ci/run`` does this when the binary is missing.

What fmi-sim 0.7.0 does in Co-Simulation (read from its ``src/sim/fmi3/{cs,io,schema}.rs``):

* communication points ``t_k = t_start + k * output_interval`` (``--output-interval``; its
  ``--step`` option is not used in Co-Simulation) until ``t_k >= t_stop`` (``-f``, also passed
  to ``fmi3EnterInitializationMode``; the last point is not clipped to it, so ``t_stop`` should
  be a multiple of the interval);
* before each ``fmi3DoStep(t_k, ...)`` it sets every continuous input to the input CSV's linear
  interpolation at ``t_k`` (at a sample time: that sample itself); it records every variable
  of causality ``output`` after ``fmi3ExitInitializationMode`` and after each step, before the
  next inputs are set, and writes them as CSV with the header ``time,<outputs...>``;
* it reads and writes every variable as one scalar (``fmi3GetFloat64`` / ``fmi3SetFloat64``
  with ``nValues = 1``) and reads no ``<Dimension>``: an array variable must have exactly one
  element (the FMUs refuse any other ``nValues`` with ``fmi3Error`` and a message);
* its model-description reader (crate ``fmi-schema`` 0.8.0, the newest) parses ``<Float64>``
  strictly with a list of attributes that lacks ``unit``, ``displayUnit``, ``quantity``,
  ``nominal``, ``relativeQuantity`` and ``unbounded`` (all allowed by the FMI 3.0 schema), so
  it refuses every FMU whose ``Float64`` variables carry a unit:
  ``Error: unknown field "unit" in element "FmiFloat64"``.  :func:`without_float64_units`
  writes a copy of an FMU whose ``modelDescription.xml`` lacks those attributes; the binary
  and every other file are the same bytes.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

from interop_tools import ToolUnavailable

#: The version the tests were written against (its behaviour is described above).
VERSION = "0.7.0"
#: Where ``.ci/run`` installs it (``cargo install --root``); override with ``ARNN_COSIM_TOOLS``.
TOOLS_ROOT = Path(os.environ.get("ARNN_COSIM_TOOLS", Path.home() / ".cache" / "arnn-cosim" / "tools"))
INSTALL = (f"cargo install fmi-sim --version {VERSION} --locked --root {TOOLS_ROOT} "
           "(needs Rust >= 1.85 and libclang: apt-get install libclang-dev); .ci/run does this")


def fmi_sim_executable() -> Path:
    """The ``fmi-sim`` binary: ``TOOLS_ROOT/bin/fmi-sim``, else the one on ``PATH``.

    Raises
    ------
    ToolUnavailable
        Neither exists, or the binary does not run; the message says how to install it.
    """
    candidate = TOOLS_ROOT / "bin" / "fmi-sim"
    exe = candidate if candidate.is_file() else shutil.which("fmi-sim")
    if exe is None:
        raise ToolUnavailable(f"fmi-sim is not installed: {INSTALL}")
    try:
        version(Path(exe))
    except (OSError, subprocess.SubprocessError, ValueError) as exc:
        raise ToolUnavailable(f"{exe} does not run ({exc}); reinstall: {INSTALL}") from exc
    return Path(exe)


def version(exe: Path) -> str:
    """The version ``fmi-sim --version`` reports (``"0.7.0"``).

    fmi-sim 0.7.0 prints ``Error: fmi-sim 0.7.0`` to stderr and exits with status 1 (its
    argument parser's ``--version`` result is returned as an error), so the status is not
    checked, only the text.
    """
    proc = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
    match = re.search(r"\bfmi-sim (\d+\.\d+\.\d+)", proc.stdout + proc.stderr)
    if match is None:
        raise ValueError(f"no version in the output of {exe} --version: {proc.stdout + proc.stderr!r}")
    return match.group(1)


def write_input_csv(path: Path, t: np.ndarray, columns: dict[str, np.ndarray]) -> Path:
    """An input file for ``fmi-sim -i``: a ``time`` column, then one column per input.

    Values are written with ``repr`` (the shortest decimal that reads back as the same double).
    """
    names = ["time", *columns]
    rows = zip(t, *columns.values())
    path.write_text(",".join(names) + "\n"
                    + "".join(",".join(repr(float(v)) for v in row) + "\n" for row in rows))
    return path


def read_output_csv(path: Path) -> dict[str, np.ndarray]:
    """fmi-sim's output file as ``{column: float64 array}`` (``time`` among them)."""
    lines = path.read_text().splitlines()
    names = lines[0].split(",")
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]], dtype=float)
    return {name: values[:, j] for j, name in enumerate(names)}


def run_fmi_sim(exe: Path, fmu: Path, out: Path, t_stop: float, interval: float,
                input_csv: Path | None = None, init_values: dict[str, float] | None = None,
                ) -> subprocess.CompletedProcess:
    """``fmi-sim --model fmu [-i input_csv] -o out co-simulation -s 0 -f t_stop --output-interval ...``.

    ``init_values`` become ``--init-values name=value`` (set before initialization).  The FMU's
    log messages go to stderr (``RUST_LOG=warn``, no Rust backtraces).  Returns the finished process, whatever its
    exit status.
    """
    cmd = [str(exe), "--model", str(fmu), "-o", str(out)]
    if input_csv is not None:
        cmd += ["-i", str(input_csv)]
    cmd += ["co-simulation", "-s", "0", "-f", repr(float(t_stop)), "--output-interval", repr(float(interval))]
    for name, value in (init_values or {}).items():
        cmd += ["--init-values", f"{name}={value!r}"]
    env = {**os.environ, "RUST_LOG": "warn", "RUST_BACKTRACE": "0"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


def without_float64_units(fmu: Path, out: Path) -> Path:
    """A copy of ``fmu`` at ``out`` without the ``unit`` attributes of its ``<Float64>`` variables.

    Only ``modelDescription.xml`` changes (``unit="..."`` removed from each ``<Float64`` start
    tag; the ``<UnitDefinitions>`` stay, fmi-sim reads them); every other member is copied byte
    for byte.
    """
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                stripped = re.sub(r'(<Float64\b[^>]*?)\s+unit="[^"]*"', r"\1", text)
                left = [v.get("name") for v in ET.fromstring(stripped).iter("Float64") if "unit" in v.attrib]
                if stripped == text or left:
                    raise ValueError(f"{fmu}: no Float64 unit to remove, or some left: {left}")
                data = stripped.encode("utf-8")
            zout.writestr(item, data)
    return out
