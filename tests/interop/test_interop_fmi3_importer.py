"""An independent FMI 3.0 importer runs every FMI 3.0 FMU: fmi-sim 0.7.0 (crates.io, rust-fmi).

fmi-sim has two limitations that the FMUs meet (:mod:`fmi_sim_tool`; both are tested below
with the messages they give):

* its model-description reader refuses the ``unit`` attribute of ``<Float64>`` (valid FMI 3.0),
  so it runs a copy of each FMU without those attributes (:func:`fmi_sim_tool.without_float64_units`:
  the binary and every other file are the same bytes);
* it reads and writes every variable with ``nValues = 1``, so it runs the FMUs built for a
  1-link arm (``n = 1``: ``q``, ``qd``, ``tau`` have one element), from the same spec builders
  as the paper's 3-link ones; a 3-link FMU refuses its first ``fmi3SetFloat64`` with a message.

Each FMU runs in fmi-sim as Co-Simulation with an input file (a torque for the plant, a joint
angle and velocity for the controllers) over 2 s at a communication step of 2^-10 s (2048
steps), and every output fmi-sim writes is compared with ``fmpy.simulate_fmu`` of the unmodified
FMU and the same inputs.  The input file has a sample at every communication point, so both
tools set the samples themselves (their linear interpolations round differently between
samples), and the step is a power of two, so both compute the same communication points: the
results agree bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmi_sim_tool import read_output_csv, run_fmi_sim, version, without_float64_units, write_input_csv

pytestmark = pytest.mark.slow

H = 2.0 ** -10  # communication step (s): a power of two, so t_k = k * H is exact in both tools
T_STOP = 2.0
T = np.arange(round(T_STOP / H) + 1) * H
IDENTIFIERS = ("ManipulatorPlant", "ARNNController", "RBFNNController", "BacksteppingController",
               "PDController", "ARNNServoController", "BacksteppingServoController", "PDServoController")


def one_link_specs():
    """Model identifier -> ModelSpec for a 1-link arm (``plant.examples.example_arm(1)``)."""
    from controller.fmu_spec import arnn_spec, backstepping_spec, pd_spec, rbfnn_spec
    from plant.examples import example_arm
    from plant.fmu_spec import manipulator_spec
    from plant.lagrangian import derive_model

    arm = derive_model(example_arm(1))
    return {
        "ManipulatorPlant": manipulator_spec(arm),
        "ARNNController": arnn_spec(1),
        "RBFNNController": rbfnn_spec(1),
        "BacksteppingController": backstepping_spec(arm),
        "PDController": pd_spec(1),
        "ARNNServoController": arnn_spec(1, servo=True),
        "BacksteppingServoController": backstepping_spec(arm, servo=True),
        "PDServoController": pd_spec(1, servo=True),
    }


def inputs(identifier: str) -> dict[str, np.ndarray]:
    """The input signals at the communication points ``T``.

    Plant: a biased sinusoidal torque that swings the link through about 0.9 rad.
    Controllers: a joint motion that is not the controller's desired trajectory, with ``qd``
    the derivative of ``q``, so the tracking errors, and the adaptive weights, move.
    """
    if identifier == "ManipulatorPlant":
        return {"tau": 1.5 + 3.0 * np.sin(2 * np.pi * 0.7 * T)}
    return {"q": 0.1 + 0.4 * np.sin(1.3 * T), "qd": 0.4 * 1.3 * np.cos(1.3 * T)}


@pytest.fixture(scope="module")
def one_link_fmus(tmp_path_factory, fmi_sim):
    from fmu_src import build_fmu

    out = tmp_path_factory.mktemp("fmi3_one_link")
    return {ident: build_fmu(spec, out, fmi_version=3) for ident, spec in one_link_specs().items()}


def test_every_model_of_the_registry_is_covered():
    from cosim.registry import MODELS

    assert set(one_link_specs()) == set(IDENTIFIERS) == set(MODELS)


def test_fmi_sim_is_the_version_described(fmi_sim):
    assert version(fmi_sim) == "0.7.0"


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_fmi_sim_runs_the_fmu_as_fmpy_does(tmp_path, fmi_sim, one_link_fmus, identifier):
    import fmpy

    fmu = one_link_fmus[identifier]
    signals = inputs(identifier)
    input_csv = write_input_csv(tmp_path / "input.csv", T, signals)
    out = tmp_path / "fmi_sim.csv"
    proc = run_fmi_sim(fmi_sim, without_float64_units(fmu, tmp_path / fmu.name), out, T_STOP, H, input_csv)
    assert proc.returncode == 0, proc.stderr
    got = read_output_csv(out)

    md = fmpy.read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert sorted(got) == sorted([*outputs, "time"])
    table = np.zeros(len(T), dtype=[("time", float), *((name, float) for name in signals)])
    table["time"] = T
    for name, values in signals.items():
        table[name] = values
    ref = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", start_time=0.0, stop_time=T_STOP,
                            output_interval=H, input=table, output=outputs)

    assert np.array_equal(got["time"], T) and np.array_equal(ref["time"], T)
    for name in outputs:
        a, e = got[name], np.asarray(ref[name]).reshape(len(T))
        assert np.all(np.isfinite(a)), name
        assert np.ptp(a) > 0.1, f"{name} hardly moves: the inputs did not reach the FMU"
        diff = np.flatnonzero(a != e)
        assert diff.size == 0, (f"{identifier}.{name}: {diff.size} of {len(T)} samples differ, first at "
                                f"t = {T[diff[0]]}: fmi-sim {a[diff[0]]!r}, FMPy {e[diff[0]]!r}")


def test_fmi_sim_refuses_a_float64_unit(tmp_path, fmi_sim, one_link_fmus):
    """The unmodified FMU: fmi-sim's reader stops at the first ``<Float64 ... unit="...">``."""
    input_csv = write_input_csv(tmp_path / "input.csv", T[:3], {"tau": np.zeros(3)})
    proc = run_fmi_sim(fmi_sim, one_link_fmus["ManipulatorPlant"], tmp_path / "out.csv", 2 * H, H, input_csv)
    assert proc.returncode != 0
    assert 'unknown field "unit" in element "FmiFloat64"' in proc.stderr, proc.stderr


def test_a_three_link_fmu_refuses_fmi_sims_scalar_call(tmp_path_factory, tmp_path, fmi_sim):
    """The paper's 3-link plant: fmi-sim sets the 3-element ``tau`` with ``nValues = 1``; the FMU
    answers fmi3Error with its message and fmi-sim stops (no crash, no output file)."""
    from cosim.registry import MODELS
    from fmu_src import build_fmu

    fmu = build_fmu(MODELS["ManipulatorPlant"].spec(), tmp_path_factory.getbasetemp() / "fmus3", fmi_version=3)
    input_csv = write_input_csv(tmp_path / "input.csv", T[:3], {"tau": np.zeros(3)})
    out = tmp_path / "out.csv"
    proc = run_fmi_sim(fmi_sim, without_float64_units(fmu, tmp_path / fmu.name), out, 2 * H, H, input_csv)
    assert proc.returncode == 1 and not out.exists()
    assert "fmi3SetFloat64: nValues = 1, but the value references name 3 elements" in proc.stderr, proc.stderr
