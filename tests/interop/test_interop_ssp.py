"""The coupled system as an SSP 1.0 file (``cosim.master.ssp``, ``arnn-cosim export-ssp``).

The SSP is checked against the SSP 1.0 schema fmpy ships, then simulated by two importers:

* ``fmpy.ssp.simulate_ssp``.  Its loop is Jacobi too, but it starts differently and labels rows
  differently from the project's master (read from ``fmpy/ssp/simulation.py`` and confirmed
  here bit for bit against the reference loop):

  - every connector starts at 0, so over the first step the plant gets ``tau = 0`` and the
    controller sees ``q = qd = 0`` instead of ``q(0) = q0`` (the master exchanges values after
    initialisation, so the plant gets the torque computed from ``q0`` at once);
  - each step sets the inputs, steps every FMU, reads the outputs, transfers them, and records
    the row with the time at the *start* of the step: row ``k`` (time ``t_k``) holds the values
    at ``t_{k+1}`` (outputs, and inputs as just transferred); the run has ``N`` rows labelled
    ``t_0 .. t_{N-1}`` and no row with the initial values;
  - time is accumulated (``time += step_size``);
  - the SSD's parameter bindings are ignored (parameters go only through ``parameter_set``).

  So fmpy.ssp equals the reference loop started with zero inputs (``start="zero"``), and it
  differs from the master only by that start-up: a transient of up to 2e-4 rad in ``q`` within
  the first 2 ms, which the loop's high gains damp out (below 1/20 of that after 0.1 s).

* libcosim, which loads the ``.ssp`` zip itself, reads the step from the SSD's OSP annotation
  and applies the inline parameter bindings; it equals the project's Jacobi master.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from cosim.errors import ConnectionConfigError, CosimError, ParameterError
from cosim.master.ssp import SSD_NAME, system_structure_xml, validate_ssd, write_ssp
from interop_setup import H_LOOP, LOOP, N, N_LOOP, PARAMETERS, PLANT_SIGNALS, assert_same
from jacobi_reference import run_jacobi
from tool_drivers import run_libcosim_ssp

T_STOP = N_LOOP * H_LOOP


@pytest.fixture(scope="session")
def loop_ssp(loop_fmus, tmp_path_factory):
    """The closed loop with default parameters."""
    return write_ssp(tmp_path_factory.mktemp("ssp") / "loop.ssp", loop_fmus, LOOP,
                     h=H_LOOP, t_stop=T_STOP)


@pytest.fixture(scope="session")
def loop_ssp_with_parameters(loop_fmus, tmp_path_factory):
    """The closed loop with :data:`interop_setup.PARAMETERS` bound in the SSD."""
    return write_ssp(tmp_path_factory.mktemp("ssp") / "loop_parameters.ssp", loop_fmus,
                     LOOP, h=H_LOOP, t_stop=T_STOP, parameters=PARAMETERS)


# --------------------------------------------------------------------------- the file itself

def test_archive_holds_the_ssd_and_the_fmus_unchanged(loop_ssp, loop_fmus):
    with zipfile.ZipFile(loop_ssp) as zf:
        names = set(zf.namelist())
        assert names == {SSD_NAME, "resources/ManipulatorPlant.fmu", "resources/ARNNController.fmu"}
        for inst, path in loop_fmus.items():
            assert zf.read(f"resources/{path.name}") == path.read_bytes()
        ssd = zf.read(SSD_NAME)
    validate_ssd(ssd)  # raises on any schema violation


def test_ssd_content(loop_ssp_with_parameters):
    from lxml import etree

    with zipfile.ZipFile(loop_ssp_with_parameters) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    comps = {c.get("name"): c for c in root.iterfind(".//ssd:Component", ns)}
    assert {k: c.get("source") for k, c in comps.items()} == {
        "plant": "resources/ManipulatorPlant.fmu", "controller": "resources/ARNNController.fmu"}
    kinds = {(k, x.get("name")): x.get("kind") for k, c in comps.items() for x in c.iterfind(".//ssd:Connector", ns)}
    for i in range(1, N + 1):
        assert kinds["plant", f"tau[{i}]"] == "input" and kinds["controller", f"tau[{i}]"] == "output"
        assert kinds["plant", f"q[{i}]"] == "output" and kinds["controller", f"qd[{i}]"] == "input"
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind(".//ssd:Connection", ns)}
    expected = set()
    for text in LOOP:
        a, b = (s.strip() for s in text.split("->"))
        expected.add((*a.split(".", 1), *b.split(".", 1)))
    assert conns == expected
    units = {u.get("name"): dict(u[0].attrib) for u in root.iterfind("ssd:Units/ssc:Unit", ns)}
    assert units["N.m"] == {"kg": "1", "m": "2", "s": "-2"}
    assert units["rad/s"] == {"rad": "1", "s": "-1"}
    bound = {(c, p.get("name")): float(p[0].get("value"))
             for c, comp in comps.items() for p in comp.iterfind(".//ssv:Parameter", ns)}
    assert bound == {(i, k): v for i, vals in PARAMETERS.items() for k, v in vals.items()}
    exp = root.find("ssd:DefaultExperiment", ns)
    assert float(exp.get("stopTime")) == T_STOP
    assert float(exp.find(".//osp:FixedStepAlgorithm", ns).get("baseStepSize")) == H_LOOP


def test_schema_check_catches_a_broken_ssd(loop_ssp):
    with zipfile.ZipFile(loop_ssp) as zf:
        text = zf.read(SSD_NAME).decode()
    broken = text.replace('kind="input"', 'kind="sideways"', 1)
    with pytest.raises(CosimError, match="SSP 1.0 schema"):
        validate_ssd(broken)
    with pytest.raises(CosimError, match="not well-formed"):
        validate_ssd(text[:-40])


def test_export_refuses_bad_connections_and_parameters(loop_fmus):
    with pytest.raises(ConnectionConfigError, match="not connected"):
        system_structure_xml(loop_fmus, LOOP[:-1], h=H_LOOP, t_stop=T_STOP)
    with pytest.raises(ParameterError, match="not a parameter"):
        system_structure_xml(loop_fmus, LOOP, h=H_LOOP, t_stop=T_STOP,
                             parameters={"plant": {"q[1]": 1.0}})
    with pytest.raises(ParameterError, match="unknown FMU instance"):
        system_structure_xml(loop_fmus, LOOP, h=H_LOOP, t_stop=T_STOP,
                             parameters={"arm": {"g": 9.81}})
    with pytest.raises(CosimError, match="communication step"):
        system_structure_xml(loop_fmus, LOOP, h=0.0, t_stop=T_STOP)


def test_cli_writes_the_ssp(fmu_paths, tmp_path, capsys):
    from cosim.commands.cli import main

    out = tmp_path / "cli.ssp"
    fmu_dir = fmu_paths["ManipulatorPlant"].parent
    rc = main(["export-ssp", "--out", str(out), "--fmu-dir", str(fmu_dir), "--controller", "PDController",
               "--h", "1e-4", "--t-stop", "1", "--param", "plant.d_amp[1]=0"])
    assert rc == 0 and capsys.readouterr().out.strip() == str(out)
    with zipfile.ZipFile(out) as zf:
        assert "resources/PDController.fmu" in zf.namelist()
        text = zf.read(SSD_NAME).decode()
    validate_ssd(text)
    assert 'name="d_amp[1]"' in text and 'baseStepSize="0.0001"' in text
    rc = main(["export-ssp", "--out", str(tmp_path / "bad.ssp"), "--fmu-dir", str(fmu_dir),
               "--param", "plant.no_such=1"])
    assert rc == 2 and "ManipulatorPlant has no parameter 'no_such'" in capsys.readouterr().err
    assert not (tmp_path / "bad.ssp").exists()


# --------------------------------------------------------------------------- fmpy.ssp

@pytest.fixture(scope="session")
def fmpy_ssp_run(loop_ssp):
    from fmpy.ssp.simulation import simulate_ssp

    return simulate_ssp(str(loop_ssp), stop_time=T_STOP, step_size=H_LOOP)


@pytest.fixture(scope="session")
def zero_start_reference(loop_fmus):
    record = PLANT_SIGNALS + [f"controller.tau[{i}]" for i in range(1, N + 1)]
    return run_jacobi(loop_fmus, LOOP, H_LOOP, N_LOOP, record, start="zero")


def test_fmpy_ssp_equals_the_zero_start_jacobi_loop(fmpy_ssp_run, zero_start_reference):
    rows = fmpy_ssp_run
    t_ref, ref = zero_start_reference
    # N rows, labelled t_0 .. t_{N-1} (accumulated time), holding the values at t_1 .. t_N
    assert len(rows) == N_LOOP
    np.testing.assert_allclose(rows["time"], t_ref[:-1], rtol=0, atol=1e-12)
    # row k: the outputs at t_{k+1} and the inputs as transferred at t_{k+1} (the torque the
    # plant integrates over [t_{k+1}, t_{k+2}]), the master's sample k+1
    assert_same({s: rows[s] for s in PLANT_SIGNALS}, {s: ref[s][1:] for s in PLANT_SIGNALS},
                PLANT_SIGNALS, rtol=0.0, what="fmpy.ssp row k vs reference sample k+1:")
    assert np.all(ref["plant.tau[1]"][0] == 0.0), "the zero start gives the plant no torque at first"


def test_fmpy_ssp_differs_from_the_master_only_by_its_start(fmpy_ssp_run, master_jacobi_default):
    rows = fmpy_ssp_run
    t_m, master = master_jacobi_default
    late = t_m[1:] >= 0.1
    for i in range(1, N + 1):
        d = np.abs(rows[f"plant.q[{i}]"] - master[f"plant.q[{i}]"][1:])
        assert 1e-6 < d.max() < 1e-3, f"q[{i}]: start-up difference {d.max():.3g} rad"
        assert d[late].max() < d.max() / 20, f"q[{i}]: the start-up difference does not decay"


def test_fmpy_ssp_ignores_parameter_bindings(loop_ssp_with_parameters):
    from fmpy.ssp.simulation import simulate_ssp

    rows = simulate_ssp(str(loop_ssp_with_parameters), stop_time=10 * H_LOOP, step_size=H_LOOP)
    assert abs(rows["plant.q[2]"][0]) < 1e-3, "fmpy.ssp applied q0[2] = 0.05: update the notes"


# --------------------------------------------------------------------------- libcosim

def test_libcosim_runs_the_ssp_like_the_master(libcosim, loop_ssp_with_parameters, master_jacobi):
    record = PLANT_SIGNALS[:2 * N] + [f"controller.tau[{i}]" for i in range(1, N + 1)]
    t, got = run_libcosim_ssp(loop_ssp_with_parameters, N_LOOP, record)
    t_m, master = master_jacobi
    # the step came from the SSD's OSP annotation, the parameters from its bindings
    np.testing.assert_allclose(t, t_m, rtol=0, atol=1e-12)
    assert got["plant.q[2]"][0] == 0.05
    assert_same(got, master, PLANT_SIGNALS[:2 * N], what="libcosim (SSP) vs master:")
    # libcosim samples the controller's tau before the transfer: the torque applied at t_k
    applied = {f"plant.tau[{i}]": got[f"controller.tau[{i}]"] for i in range(1, N + 1)}
    assert_same(applied, master, applied, what="libcosim (SSP) applied torque vs master:")
