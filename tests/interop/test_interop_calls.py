"""How each master calls the FMUs: time, step size, stop time, resource location, instance name.

The plant FMU is wrapped in a probe (``probe.py``, ``c/fmi2_probe.c``) that records the arguments
of the calls it receives, then the closed loop runs 1000 steps of 1e-5 s in every master.  What
the probe saw (libcosimpy 0.0.6, ecospy 0.7.2, fmpy 0.3.32):

=================  ===============  ======================  ==============  ====================
master             stop time        t_k passed to doStep    step size       resource location
=================  ===============  ======================  ==============  ====================
project master     t_stop           t0 + k h                h               file:///tmp/cosim_*
libcosim           none             (k h_ns) / 1e9          t_{k+1} - t_k   file:///tmp/libcosim_*
Ecos               none             accumulated, t += h     h               file:////tmp/ecos_*
fmpy.ssp           none             accumulated, t += h     h               file:///tmp/tmp*
=================  ===============  ======================  ==============  ====================

Also: libcosim instantiates with ``loggingOn = true`` and never calls ``fmi2SetDebugLogging``,
which in this runtime switches on warnings and errors only (call and step traces need
fmi2SetDebugLogging), so nothing is formatted per step; Ecos passes the FMU's *path* as the instance
name (``instanceName="/…/ManipulatorPlant.fmu"``), the others the instance name given; Ecos's
resource URI has four slashes (``file:////tmp/...``), which a strict URI parser reads as an
authority-less path starting with ``//`` (these FMUs have no resources, so it does not matter
here).  No master calls ``fmi2SetDebugLogging``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cosim.master.ssp import write_ssp
from interop_setup import LOOP, master_jacobi_run
from probe import probe_fmu, read_calls
from tool_drivers import run_ecos, run_libcosim, run_libcosim_ssp

H = 1e-5
STEPS = 1000


@pytest.fixture(scope="module")
def probed_loop(fmu_paths, tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("probe")
    plant = probe_fmu(fmu_paths["ManipulatorPlant"], tmp / "ManipulatorPlant.fmu", tmp / "work")
    return {"plant": plant, "controller": fmu_paths["ARNNController"]}


@pytest.fixture
def calls_of(tmp_path, monkeypatch):
    """Run a callable with the probe's log switched on; return the plant's recorded calls."""

    count = iter(range(1000))

    def run(fn):
        log = tmp_path / f"calls{next(count)}.log"
        monkeypatch.setenv("FMI2_PROBE_LOG", str(log))
        fn()
        monkeypatch.delenv("FMI2_PROBE_LOG")
        assert log.exists(), "the probe recorded nothing: was the probed FMU loaded?"
        return read_calls(log)

    return run


def only(calls, name):
    found = [args for fn, args in calls if fn == name]
    assert len(found) == 1, f"{name} called {len(found)} times"
    return found[0]


def steps(calls) -> tuple[np.ndarray, np.ndarray]:
    ds = [args for fn, args in calls if fn == "fmi2DoStep"]
    assert len(ds) == STEPS
    t = np.array([float(a["currentCommunicationPoint"]) for a in ds])
    h = np.array([float(a["communicationStepSize"]) for a in ds])
    return t, h


def accumulated(n: int, h: float) -> np.ndarray:
    out, t = [], 0.0
    for _ in range(n):
        out.append(t)
        t += h
    return np.array(out)


def test_the_call_sequence_is_the_standard_one(probed_loop, calls_of):
    calls = calls_of(lambda: master_jacobi_run(probed_loop, {}, h=H, n_steps=STEPS))
    names = [fn for fn, _ in calls]
    assert names[:4] == ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
                         "fmi2ExitInitializationMode"]
    assert names[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]


def test_project_master(probed_loop, calls_of):
    calls = calls_of(lambda: master_jacobi_run(probed_loop, {}, h=H, n_steps=STEPS))
    setup = only(calls, "fmi2SetupExperiment")
    assert setup["stopTimeDefined"] == "1" and float(setup["stopTime"]) == STEPS * H
    t, h = steps(calls)
    np.testing.assert_array_equal(t, 0.0 + H * np.arange(STEPS))
    assert np.all(h == H)
    inst = only(calls, "fmi2Instantiate")
    assert inst["instanceName"] == "plant" and inst["resourceLocation"].startswith("file:///")


def test_libcosim(libcosim, probed_loop, calls_of, tmp_path):
    for label, fn in (
        ("connections", lambda: run_libcosim(probed_loop, LOOP, H, STEPS, ["plant.q[1]"])),
        ("ssp", lambda: run_libcosim_ssp(write_ssp(tmp_path / "loop.ssp", probed_loop, LOOP, h=H,
                                                   t_stop=STEPS * H), STEPS, ["plant.q[1]"])),
    ):
        calls = calls_of(fn)
        setup = only(calls, "fmi2SetupExperiment")
        assert setup["stopTimeDefined"] == "0", f"{label}: libcosim passed a stop time"
        t, h = steps(calls)
        ns = round(H * 1e9) * np.arange(STEPS + 1, dtype=np.int64)
        np.testing.assert_array_equal(t, ns[:-1] / 1e9)
        np.testing.assert_array_equal(h, np.diff(ns / 1e9))
        assert np.any(h != H), f"{label}: every step size equals h: update the notes"
        inst = only(calls, "fmi2Instantiate")
        assert inst["instanceName"] == "plant" and inst["loggingOn"] == "1"
        assert inst["resourceLocation"].startswith("file:///") and inst["resourceLocation"].endswith("/resources")
        assert not [c for c in calls if c[0] == "fmi2SetDebugLogging"]


def test_ecos(ecospy, probed_loop, calls_of):
    calls = calls_of(lambda: run_ecos(probed_loop, LOOP, H, STEPS, ["plant.q[1]"]))
    assert only(calls, "fmi2SetupExperiment")["stopTimeDefined"] == "0"
    t, h = steps(calls)
    np.testing.assert_array_equal(t, accumulated(STEPS, H))
    assert np.any(t != H * np.arange(STEPS)), "Ecos's times equal k h: update the notes"
    assert np.all(h == H)
    inst = only(calls, "fmi2Instantiate")
    assert inst["instanceName"] == os.fspath(probed_loop["plant"])
    assert inst["resourceLocation"].startswith("file:////")


def test_fmpy_ssp(probed_loop, calls_of, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = write_ssp(tmp_path / "loop.ssp", probed_loop, LOOP, h=H, t_stop=STEPS * H)
    # stop_time a little short of N h: fmpy.ssp's accumulated clock would otherwise take one
    # more step (time < stop_time after N additions of h)
    calls = calls_of(lambda: simulate_ssp(str(ssp), stop_time=(STEPS - 0.5) * H, step_size=H))
    assert only(calls, "fmi2SetupExperiment")["stopTimeDefined"] == "0"
    t, h = steps(calls)
    np.testing.assert_array_equal(t, accumulated(STEPS, H))
    assert np.all(h == H)
    assert only(calls, "fmi2Instantiate")["instanceName"] == "plant"
