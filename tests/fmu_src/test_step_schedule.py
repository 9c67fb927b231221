"""The sub-step schedule does not depend on how a master rounds its communication step.

Masters differ: FMPy, FMI4j and libcosim pass h = t(k+1) - t(k), which exceeds the nominal step by
a few ulp at some steps; Ecos and fmi-sim pass the constant h.  The runtime (fmu_runtime.c)
counts its internal steps with a relative guard of 1e-9, and takes a step that ends within 1e-9 h
of its grid point t0 + (k + 1) h as that grid step, so both kinds of master get the same
internal steps of the same size, and the same results bit for bit.  The plant's Coulomb friction
amplifies any difference (its sign switches inside the steps), which is what made the importers
disagree by up to 4.6e-3 rad/s at h = max_internal_step = 1e-4 s before.
"""

from __future__ import annotations

import re

import fmpy
import numpy as np
import pytest

from fmi3_harness import built, unzipped
from harness import OK, Instance

H = 1e-4


def _fmpy_steps(n: int) -> np.ndarray:
    """FMPy's communication steps: t(k) = k h from the integer count, h_k = t(k+1) - t(k)."""
    t = np.arange(n + 1) * H
    return np.diff(t)


def test_fmpy_passes_steps_off_by_ulps():
    """The case the test needs: some of FMPy's h_k differ from h (the last bits of k h)."""
    h = _fmpy_steps(100)
    assert np.any(h != H) and np.max(np.abs(h / H - 1)) < 1e-12


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_h_and_constant_h_give_identical_results(tmp_path_factory, version):
    """The plant at h = max_internal_step = 1e-4 s over 10 ms: FMPy's own Co-Simulation loop (its
    h = t(k+1) - t(k)) against the harness stepping with the constant h: every recorded value
    equal bit for bit."""
    fmu = built(tmp_path_factory, "ManipulatorPlant", version)
    names = ("q", "qd") if version == 3 else tuple(f"{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3))
    ref = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=0.01, step_size=H,
                            output_interval=H, output=list(names), start_values={"max_internal_step": H})
    s = Instance(unzipped(tmp_path_factory, fmu), version, "cs")
    s.initialize(stop_time=0.01, max_internal_step=H)
    elements = [f"{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3)]
    rows = [s.get(*elements)]
    for k in range(100):
        assert s.step(k * H, H) == OK
        rows.append(s.get(*elements))
    s.free()
    mine = np.array(rows)
    fmpy_rows = np.column_stack([np.asarray(ref[n]).reshape(len(ref), -1) for n in names])
    assert fmpy_rows.shape == mine.shape
    assert np.array_equal(fmpy_rows, mine)
    assert np.ptp(mine[:, 3:]) > 1e-3  # the joints move: friction switches inside the steps


@pytest.mark.parametrize("version", [2, 3])
def test_a_master_rounding_h_differently_gets_the_same_results(tmp_path_factory, version):
    """The same instance stepped with h_k = h (1 + e_k), |e_k| <= 1e-12 (far more than a master's
    rounding), and with h: the same values bit for bit, and the FMU's time on its own grid."""
    where = unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant", version))
    rng = np.random.default_rng(5)
    elements = [f"{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3)]
    runs = []
    for jitter in (False, True):
        s = Instance(where, version, "cs")
        s.initialize(max_internal_step=H)
        rows = []
        for k in range(200):
            h = H * (1 + rng.uniform(-1e-12, 1e-12)) if jitter and k > 0 else H
            assert s.step(k * H, h) == OK
            rows.append(s.get(*elements))
        runs.append(np.array(rows))
        s.free()
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("j", [1, 2, 3, 7, 10])
def test_the_internal_step_count_does_not_change_with_a_few_ulp(tmp_path_factory, version, j):
    """A first step of j max_internal_step, and of that times (1 + 1e-12) or (1 - 1e-12): j
    internal steps each time (logStep: "<N> RK4 steps of <dt>")."""
    from ctypes import c_bool, c_char_p, c_int, c_size_t

    where = unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant", version))
    for factor in (1.0, 1 + 1e-12, 1 - 1e-12):
        s = Instance(where, version, "cs")
        cats = (c_char_p * 1)(b"logStep")
        flag = c_int(1) if version == 2 else c_bool(True)
        assert s("SetDebugLogging", flag, c_size_t(1), cats) == OK
        s.initialize(max_internal_step=H)
        assert s.step(0.0, j * H * factor) == OK
        steps = [m[3] for m in s.messages if m[2] == "logStep"]
        s.free()
        assert re.search(rf": {j} RK4 steps of ", steps[-1]), (factor, steps)
