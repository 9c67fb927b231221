"""The closed-loop FMU (the plant and the ARNN in one, ``fmu_src.closed_loop``) alone in libcosim
and Ecos, against this project's master running it alone.

Alone it has no connections, so the tools' Jacobi order does not matter: each runs the loop
inside the FMU, and the tools differ from the master only in the step they pass (libcosim
converts integer nanoseconds, Ecos passes h), which the runtime takes as the same grid step.
"""

from __future__ import annotations

import numpy as np
import pytest

from interop_setup import H_LOOP, N, assert_same, model_spec
from tool_drivers import run_ecos, run_libcosim

N_STEPS = 2000
RECORD = ([f"robot.{b}[{i}]" for b in ("q", "qd", "tau") for i in range(1, N + 1)]
          + [f"robot.controller.z1[{i}]" for i in range(1, N + 1)])
#: The loop's own values, set on the FMU in each tool (the disturbance off, a start off the path).
PARAMETERS = {"robot": {"h_control": H_LOOP, "plant.d_amp[1]": 0.0, "plant.q0[2]": 0.05}}


@pytest.fixture(scope="module")
def loop_fmu(tmp_path_factory):
    from fmu_src import build_fmu
    from fmu_src.closed_loop import closed_loop_spec

    out = tmp_path_factory.mktemp("loop_fmu")
    return build_fmu(closed_loop_spec(model_spec("ManipulatorPlant"), model_spec("ARNNController")), out)


@pytest.fixture(scope="module")
def master_alone(loop_fmu):
    from cosim import CoSimulation

    with CoSimulation({"robot": loop_fmu}, [], PARAMETERS) as sim:
        r = sim.run(h=H_LOOP, t_stop=N_STEPS * H_LOOP, record=RECORD)
    assert r.divergence is None
    return {name: r[name] for name in RECORD}


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_loop_fmu_alone_in_the_tool_matches_the_master(tool, loop_fmu, master_alone, request):
    request.getfixturevalue({"libcosim": "libcosim", "ecos": "ecospy"}[tool])
    run = {"libcosim": run_libcosim, "ecos": run_ecos}[tool]
    t, got = run({"robot": loop_fmu}, [], H_LOOP, N_STEPS, RECORD, parameters=PARAMETERS)
    np.testing.assert_allclose(t, np.arange(N_STEPS + 1) * H_LOOP, rtol=0, atol=1e-12)
    assert got["robot.q[2]"][0] == 0.05
    # the same grid steps: agreement to rounding (1e-12 of each signal's largest magnitude)
    assert_same(got, master_alone, RECORD, rtol=1e-12, what=f"{tool} vs master, the loop FMU alone:")


@pytest.fixture(scope="module")
def fmi4j(tmp_path_factory):
    from fmi4j_tool import driver_classes
    from interop_tools import ToolUnavailable

    try:
        return driver_classes(tmp_path_factory.mktemp("fmi4j"))
    except ToolUnavailable as exc:
        pytest.skip(f"FMI4j is not available here: {exc}")


def test_loop_fmu_alone_in_fmi4j_equals_the_reference_and_replays_its_state(fmi4j, loop_fmu):
    """As every FMU in tests/interop/test_interop_fmi4j.py: FMI4j passes k h and h, so every output
    and local Real equals the reference loop on FMPy bit for bit (steps of 1e-4 s: ten control
    periods each), and the FMU state taken halfway, and its serialised bytes, replay the second
    half bit for bit."""
    from fmpy import read_model_description

    from fmi4j_tool import run_fmi4j
    from interop_setup import H_ALONE, N_ALONE
    from jacobi_reference import run_jacobi

    chosen = [v for v in read_model_description(str(loop_fmu)).modelVariables
              if v.causality in ("output", "local") and v.type == "Real"]
    got = run_fmi4j(fmi4j, loop_fmu, H_ALONE, N_ALONE, [v.valueReference for v in chosen])
    record = [f"fmu.{v.name}" for v in chosen]
    _, ref = run_jacobi({"fmu": loop_fmu}, [], H_ALONE, N_ALONE, record)
    run = got["RUN"]
    for j, r in enumerate(record):
        assert np.array_equal(run[:, j], ref[r]), f"{chosen[j].name}: FMI4j differs from the reference loop"
    assert np.ptp(ref["fmu.q[1]"]) > 1e-3
    for replay in ("STATE", "BLOB"):
        assert np.array_equal(got[replay], run[N_ALONE // 2 + 1:]), f"the {replay} replay differs"


@pytest.mark.slow
def test_loop_fmu_for_one_link_runs_in_fmi_sim_as_in_fmpy(tmp_path, fmi_sim):
    """FMI 3.0, the 1-link arm under PD with trajectory inputs (fmi-sim reads and writes one value
    per variable, tests/interop/test_interop_fmi3_importer.py), h_control = 2^-13 s so the 2^-10 s
    communication step is eight periods: every output fmi-sim writes equals FMPy's bit for bit."""
    import dataclasses

    import fmpy

    from controller.fmu_spec import pd_spec
    from fmi_sim_tool import read_output_csv, run_fmi_sim, without_float64_units, write_input_csv
    from fmu_src import build_fmu
    from fmu_src.closed_loop import closed_loop_spec
    from plant.examples import example_arm
    from plant.fmu_spec import manipulator_spec
    from plant.lagrangian import derive_model

    h, t_stop = 2.0 ** -10, 2.0
    t = np.arange(round(t_stop / h) + 1) * h
    spec = closed_loop_spec(manipulator_spec(derive_model(example_arm(1))), pd_spec(1, trajectory="inputs"))
    spec = dataclasses.replace(spec, default_max_internal_step=h / 8)
    fmu = build_fmu(spec, tmp_path / "fmu", fmi_version=3)
    signals = {"q_d": 0.4 * np.sin(1.3 * t), "qd_d": 0.4 * 1.3 * np.cos(1.3 * t),
               "qdd_d": -0.4 * 1.3 ** 2 * np.sin(1.3 * t)}
    input_csv = write_input_csv(tmp_path / "input.csv", t, signals)
    out = tmp_path / "fmi_sim.csv"
    proc = run_fmi_sim(fmi_sim, without_float64_units(fmu, tmp_path / fmu.name), out, t_stop, h, input_csv)
    assert proc.returncode == 0, proc.stderr
    got = read_output_csv(out)
    outputs = ["q", "qd", "tau"]
    table = np.zeros(len(t), dtype=[("time", float), *((name, float) for name in signals)])
    table["time"] = t
    for name, values in signals.items():
        table[name] = values
    ref = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", start_time=0.0, stop_time=t_stop,
                            output_interval=h, input=table, output=outputs)
    for name in outputs:
        a, e = got[name], np.asarray(ref[name]).reshape(len(t))
        assert np.ptp(a) > 0.1, f"{name} hardly moves"
        assert np.array_equal(a, e), f"{name}: fmi-sim differs from FMPy"
