"""Every FMI 2.0 FMU in FMI4j, a JVM importer this project did not write (:mod:`fmi4j_tool`).

Each FMU runs alone, its inputs held at their start values, 2000 steps of 1e-4 s; FMI4j passes
``fmi2DoStep`` the times ``k h`` and the step ``h`` (the project master's clock), so every output
and local Real is compared bit for bit with the hand-written reference loop on FMPy
(:func:`jacobi_reference.run_jacobi`, the same binary and the same arguments: nothing may
differ).  The FMU-state round trip: the state taken halfway (``fmi2GetFMUstate``), set back
after the run, replays the second half bit for bit, and so does the state deserialized from its
``fmi2SerializeFMUstate`` bytes.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmi4j_tool import driver_classes, run_fmi4j
from interop_setup import H_ALONE, N_ALONE, SPECS
from interop_tools import ToolUnavailable
from jacobi_reference import run_jacobi


@pytest.fixture(scope="session")
def fmi4j(tmp_path_factory):
    try:
        return driver_classes(tmp_path_factory.mktemp("fmi4j"))
    except ToolUnavailable as exc:
        pytest.skip(f"FMI4j is not available here: {exc}")


def _observables(fmu) -> tuple[list[str], list[int]]:
    from fmpy import read_model_description

    chosen = [v for v in read_model_description(str(fmu)).modelVariables
              if v.causality in ("output", "local") and v.type == "Real"]
    return [v.name for v in chosen], [v.valueReference for v in chosen]


@pytest.mark.parametrize("ident", SPECS)
def test_fmu_alone_in_fmi4j_equals_the_reference_and_replays_its_state(fmi4j, fmu_paths, ident):
    names, vrs = _observables(fmu_paths[ident])
    got = run_fmi4j(fmi4j, fmu_paths[ident], H_ALONE, N_ALONE, vrs)
    record = [f"fmu.{n}" for n in names]
    _, ref = run_jacobi({"fmu": fmu_paths[ident]}, [], H_ALONE, N_ALONE, record)
    run = got["RUN"]
    assert run.shape == (N_ALONE + 1, len(names))
    for j, r in enumerate(record):
        assert np.array_equal(run[:, j], ref[r]), f"{ident} {names[j]}: FMI4j differs from the reference loop"
    assert any(np.ptp(ref[r]) > 1e-6 for r in record), f"{ident}: observables constant, the test shows nothing"
    second_half = run[N_ALONE // 2 + 1:]
    for replay in ("STATE", "BLOB"):
        assert np.array_equal(got[replay], second_half), f"{ident}: the {replay} replay differs"
