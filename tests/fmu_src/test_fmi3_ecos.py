"""An independent FMI 3.0 importer runs every FMI 3.0 FMU: Ecos (PyPI ``ecospy``, FMI 3.0 through
its own loader, no FMPy).  Ecos 0.7.2 reads and writes scalar variables only: it calls
``fmi3GetFloat64`` on an array with ``nValues = 1``, which the FMUs refuse (the array has 3
elements).  So this test drives each FMU through Ecos's instantiate, initialise and step and
compares the scalar variables Ecos can read with the values of the same run through the raw
entry points (:class:`fmi3_harness.Slave3`), bit for bit."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from fmi3_harness import IDENTIFIERS, OK, Slave3, built, unzipped

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "interop"))

#: per model: a tunable or fixed scalar parameter Ecos sets, and a scalar it reads after the steps
SCALARS = {
    "ManipulatorPlant": ({"payload": 1.0, "g": 9.81}, "energy"),
    "ARNNController": ({"xi": 0.02}, "W_norm_M"),
    "RBFNNController": ({"eta_W": 2.0}, "W_norm"),
    "BacksteppingController": ({"xi": 0.02}, "xi"),
    "PDController": ({"tau_limit": 123.0}, "tau_limit"),
}
H, STEPS = 1e-4, 50


@pytest.fixture(scope="module")
def ecospy():
    from interop_tools import ToolUnavailable, import_ecospy

    try:
        module = import_ecospy()
    except ToolUnavailable as exc:
        pytest.skip(str(exc))
    module.EcosLib.set_log_level("off")
    return module


@pytest.mark.parametrize("mid", IDENTIFIERS)
def test_ecos_runs_the_fmi3_fmu(tmp_path_factory, ecospy, mid):
    fmu = built(tmp_path_factory, mid)
    params, read = SCALARS[mid]
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("m", str(fmu))
    structure.add_parameter_set("p", {f"m::{k}": v for k, v in params.items()})
    sim = ecospy.EcosSimulation(structure=structure, step_size=H)
    try:
        assert sim.init(parameter_set="p"), ecospy.EcosLib.get_last_error()
        got = [sim.get_real(f"m::{read}")]
        for _ in range(STEPS):
            sim.step(1)
        got.append(sim.get_real(f"m::{read}"))
        t_end = sim.get_time()
        with pytest.raises(Exception, match="No real property"):
            sim.get_real("m::tau[1]")  # the FMU has the array tau, not scalars tau[1] ..
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    assert abs(t_end - STEPS * H) < 1e-12
    s = Slave3(unzipped(tmp_path_factory, fmu))
    s.initialize(**params)
    expected = [s.get(read)[0]]
    for k in range(STEPS):
        assert s.step(k * H, H)[0] == OK
    expected.append(s.get(read)[0])
    s.free()
    assert got == expected
    if mid in ("ManipulatorPlant", "ARNNController"):
        assert got[0] != got[1]  # the state moved: the steps were taken
