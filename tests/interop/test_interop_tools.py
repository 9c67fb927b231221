"""The FMUs in FMI masters this project did not write: libcosim and Ecos.

Each tool runs (a) every FMU alone, inputs held at their start values, and (b) the plant coupled
with the ARNN controller.  Both tools couple in Jacobi order, so (b) is compared with this
project's master (:class:`cosim.master.cosimulation.CoSimulation`, ``scheme="jacobi"``), which is itself held
against the hand-written test reference loop in :mod:`jacobi_reference`.  (a) is compared with
that reference loop run without connections, over every output and local variable (the
controllers' adaptive weights included).

What (b) compares: the plant's ``q``, ``qd`` and its input ``tau`` (the torque it integrates over
the next step) at every communication point.  The tools' quirks are in
:mod:`tool_drivers`' module notes; the ones that shape a comparison are repeated where they do.

The step and horizon are in :mod:`interop_setup`.
"""

from __future__ import annotations

import numpy as np
import pytest

from interop_setup import (
    H_ALONE, H_LOOP, LOOP, N, N_ALONE, N_LOOP, PARAMETERS, PLANT_SIGNALS, SPECS, master_jacobi_run,
    assert_same,
)
from jacobi_reference import run_jacobi
from tool_drivers import run_ecos, run_libcosim

TOOLS = {"libcosim": run_libcosim, "ecos": run_ecos}


def observables_of(fmu) -> list[str]:
    """Every output and local variable (the controllers' weights and monitored signals too)."""
    from fmpy import read_model_description

    return [v.name for v in read_model_description(str(fmu)).modelVariables
            if v.causality in ("output", "local")]


def tool_fixture(request, name):
    return request.getfixturevalue({"libcosim": "libcosim", "ecos": "ecospy"}[name])


# --------------------------------------------------------------------------- (a) each FMU alone

@pytest.fixture(scope="session")
def alone_reference(fmu_paths):
    cache = {}

    def get(ident, clock):
        if (ident, clock) not in cache:
            fmus = {"fmu": fmu_paths[ident]}
            record = [f"fmu.{v}" for v in observables_of(fmu_paths[ident])]
            cache[ident, clock] = (record, run_jacobi(fmus, [], H_ALONE, N_ALONE, record, clock=clock))
        return cache[ident, clock]

    return get


#: Which clock each tool's fmi2DoStep arguments follow (see tool_drivers): libcosim converts
#: integer nanoseconds, Ecos passes h itself (and accumulates its own time, which the FMUs only
#: check against theirs with a tolerance).  The FMUs' results do not depend on the last bits of
#: the step (test below); the reference still follows each tool's clock, as a tool does.
CLOCK = {"libcosim": "libcosim", "ecos": "kh"}


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("ident", SPECS)
def test_fmu_alone_matches_reference(tool, ident, fmu_paths, alone_reference, request):
    tool_fixture(request, tool)
    record, (t_ref, ref) = alone_reference(ident, CLOCK[tool])
    t, got = TOOLS[tool]({"fmu": fmu_paths[ident]}, [], H_ALONE, N_ALONE, record)
    # Ecos accumulates time (t += h), libcosim counts nanoseconds: both within 1e-12 s of k h.
    np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-12)
    assert_same(got, ref, record, rtol=1e-12, what=f"{tool}, {ident} alone:")
    # not a trivial match: the FMU's observables move over the run
    assert any(np.ptp(ref[r]) > 1e-6 for r in record), f"{ident}: observables constant, the test shows nothing"


def test_the_plant_alone_does_not_see_the_last_bits_of_libcosims_step(libcosim, fmu_paths, alone_reference):
    # libcosim's steps t_{k+1} - t_k differ from h in the last bits.  The plant's sub-step
    # schedule does not depend on them (the runtime's sub-step count has a relative guard of
    # 1e-9 and a step that ends within 1e-9 h of the grid point k h is the grid step): the
    # reference with libcosim's clock and the one with t_k = k h agree bit for bit, friction
    # chattering near qd = 0 included.
    record, (_, kh) = alone_reference("ManipulatorPlant", "kh")
    _, (_, ns) = alone_reference("ManipulatorPlant", "libcosim")
    assert all(np.array_equal(kh[r], ns[r]) for r in record)


# --------------------------------------------------------------------------- (b) the closed loop

def test_master_jacobi_equals_the_reference_loop(loop_fmus, master_jacobi):
    t_ref, ref = run_jacobi(loop_fmus, LOOP, H_LOOP, N_LOOP, PLANT_SIGNALS, parameters=PARAMETERS)
    t, got = master_jacobi
    np.testing.assert_array_equal(t, t_ref)
    assert_same(got, ref, PLANT_SIGNALS, rtol=0.0, what="master vs reference loop:")


def test_parameters_reach_the_fmus(master_jacobi):
    _, got = master_jacobi
    assert got["plant.q[2]"][0] == 0.05


@pytest.fixture(scope="session")
def libcosim_loop(libcosim, loop_fmus):
    # libcosim's observer samples after each step, before the new inputs are transferred: the
    # plant's input tau sampled at t_k is what it held over [t_{k-1}, t_k].  The torque the plant
    # integrates over [t_k, t_{k+1}] is the controller's output sampled at t_k (direct
    # feedthrough of the q it held during the step).  Record both and map them in the test.
    record = PLANT_SIGNALS + [f"controller.tau[{i}]" for i in range(1, N + 1)]
    return run_libcosim(loop_fmus, LOOP, H_LOOP, N_LOOP, record, parameters=PARAMETERS)


def test_libcosim_closed_loop_matches_master(libcosim_loop, master_jacobi):
    t, got = libcosim_loop
    t_m, master = master_jacobi
    np.testing.assert_allclose(t, t_m, rtol=0, atol=1e-12)
    assert got["plant.q[2]"][0] == 0.05
    states = [s for s in PLANT_SIGNALS if ".tau" not in s]
    assert_same(got, master, states, what="libcosim vs master:")
    applied = {f"plant.tau[{i}]": got[f"controller.tau[{i}]"] for i in range(1, N + 1)}
    assert_same(applied, master, applied, what="libcosim (controller tau at t_k) vs master:")
    held = {f"plant.tau[{i}]": got[f"plant.tau[{i}]"][1:] for i in range(1, N + 1)}
    previous = {k: master[k][:-1] for k in held}
    assert_same(held, previous, held, what="libcosim (plant tau, one sample behind) vs master:")


def test_ecos_closed_loop_matches_master(ecospy, loop_fmus, master_jacobi):
    # Ecos's get_real reads the plant's input tau after the transfer at t_k: the torque it
    # integrates next, the same sample the master records.
    t, got = run_ecos(loop_fmus, LOOP, H_LOOP, N_LOOP, PLANT_SIGNALS, parameters=PARAMETERS)
    t_m, master = master_jacobi
    np.testing.assert_allclose(t, t_m, rtol=0, atol=1e-12)
    assert got["plant.q[2]"][0] == 0.05
    assert_same(got, master, PLANT_SIGNALS, what="Ecos vs master:")


def test_ecos_does_not_stop_on_a_failed_fmu_step(ecospy, loop_fmus):
    # At h = 1e-4 s the Jacobi loop diverges within a millisecond.  The project's master stops
    # with a Divergence (its bound check trips on the controller's torque at t = 0.7 ms).  Ecos
    # goes on stepping and returns numbers: the plant's q reaches about 1e113 rad and then stays
    # there, because the plant FMU refuses every further step (fmi2Discard: the state would
    # become non-finite) and keeps its last state.  Only the numbers tell.
    h, n = 1e-4, 100
    res = master_jacobi_run(loop_fmus, {}, h=h, n_steps=n)
    assert res.divergence is not None, "expected the h = 1e-4 s Jacobi loop to diverge"
    t, got = run_ecos(loop_fmus, LOOP, h, n, PLANT_SIGNALS)
    assert t[-1] == pytest.approx(n * h, abs=1e-12), "Ecos should step on to the end regardless"
    k_fail = res.divergence.step
    q = np.column_stack([got[f"plant.q[{i}]"] for i in range(1, N + 1)])
    tail = q[k_fail + 2:]
    frozen = np.all(tail == tail[0])
    wild = not np.all(np.isfinite(tail)) or np.max(np.abs(tail)) > 1e3
    assert frozen or wild, "Ecos's numbers after the failed step look like a valid run"


def test_ecos_step_until_can_stop_one_step_short(ecospy, fmu_paths):
    # Why run_ecos counts steps: Ecos's clock is accumulated (t += h), and step_until(t) stops
    # when t + h would pass t, which the rounding error makes happen one step early here.
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("plant", str(fmu_paths["ManipulatorPlant"]))
    sim = ecospy.EcosSimulation(structure=structure, step_size=1e-5)
    try:
        assert sim.init()
        sim.step_until(0.05)
        assert round(sim.get_time() / 1e-5) == 4999
    finally:
        sim.free()
        structure.free()
