"""The FMI 3.0 FMUs: valid (fmpy validate), simulated alone by FMPy, the same values as the FMI
2.0 FMUs, array variables with the structural parameter n, only fmi3* symbols exported, and the
binary rebuilt from sources/ by the compilation units of buildDescription.xml."""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmi3_harness import IDENTIFIERS, built, unzipped
from fmu_src.errors import BuildError
from fmu_src.package import builds_win64


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_fmpy_validate_passes(tmp_path_factory, identifier):
    fmu = built(tmp_path_factory, identifier)
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    has_states = identifier in ("ManipulatorPlant", "ARNNController", "RBFNNController")
    assert (md.modelExchange is not None) == has_states  # Model Exchange: a model with states


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_simulates_alone_and_equals_fmi2(tmp_path_factory, identifier):
    """fmpy.simulate_fmu on the FMI 3.0 FMU gives, bit for bit, the FMI 2.0 FMU's values."""
    fmu3 = built(tmp_path_factory, identifier, 3)
    fmu2 = built(tmp_path_factory, identifier, 2)
    kw = dict(stop_time=0.02, step_size=1e-4, output_interval=1e-3)
    r3 = fmpy.simulate_fmu(str(fmu3), **kw)
    names = [n for n in r3.dtype.names if n != "time"]
    assert names, "an FMU without outputs"
    r2 = fmpy.simulate_fmu(str(fmu2), output=[f"{n}[{i}]" for n in names for i in (1, 2, 3)], **kw)
    assert np.array_equal(r3["time"], r2["time"]) and len(r3) == 21
    for n in names:
        a3 = np.asarray(r3[n])
        assert a3.shape == (21, 3)
        assert np.all(np.isfinite(a3))
        for i in range(3):
            assert np.array_equal(a3[:, i], r2[f"{n}[{i + 1}]"]), (n, i)


def _variables(fmu):
    with zipfile.ZipFile(fmu) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    return root, {v.get("name"): v for v in root.find("ModelVariables")}


def test_arrays_and_structural_parameter(tmp_path_factory):
    root, plant = _variables(built(tmp_path_factory, "ManipulatorPlant"))
    n = plant["n"]
    assert (n.tag, n.get("causality"), n.get("variability"), n.get("start")) == \
        ("UInt64", "structuralParameter", "fixed", "3")
    for name, causality, unit in (("q", "output", "rad"), ("qd", "output", "rad/s"), ("tau", "input", "N.m")):
        v = plant[name]
        assert (v.tag, v.get("causality"), v.get("unit")) == ("Float64", causality, unit)
        assert [d.attrib for d in v.findall("Dimension")] == [{"valueReference": n.get("valueReference")}]
    assert plant["m"].get("start") == "4.5 3.2 1.6" and plant["m"].get("min") == "0.0"
    assert plant["g"].findall("Dimension") == [] and plant["payload"].get("variability") == "tunable"
    assert plant["x"].get("unit") is None and "(rad/s)" in plant["x"].get("description")
    assert plant["der(x)"].get("derivative") == plant["x"].get("valueReference")
    assert plant["time"].get("causality") == "independent"
    cs = root.find("CoSimulation").attrib
    assert cs["hasEventMode"] == "false" and cs["mightReturnEarlyFromDoStep"] == "false"
    assert cs["providesIntermediateUpdate"] == "false"
    assert cs["providesDirectionalDerivatives"] == "true" and cs["providesAdjointDerivatives"] == "true"
    assert root.find("UnitDefinitions") is not None
    _, arnn = _variables(built(tmp_path_factory, "ARNNController"))
    w = arnn["W_M"]
    assert [d.attrib for d in w.findall("Dimension")] == [{"valueReference": "0"}, {"valueReference": "0"},
                                                          {"start": "5"}]
    assert arnn["q"].get("causality") == "input" and arnn["tau"].get("causality") == "output"


def test_only_fmi3_symbols_exported_and_rebuild_from_sources(tmp_path_factory, tmp_path):
    fmu = built(tmp_path_factory, "PDController")
    where = unzipped(tmp_path_factory, fmu)
    so = where / "binaries" / "x86_64-linux" / "PDController.so"
    dll = where / "binaries" / "x86_64-windows" / "PDController.dll"

    def exported(path):
        out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True,
                             check=True).stdout
        return {line.split()[-1] for line in out.splitlines() if line.strip()}

    names = exported(so)
    assert names and all(n.startswith("fmi3") for n in names), sorted(n for n in names if not n.startswith("fmi3"))
    assert len(names) == 75  # every function of fmi3Functions.h, none missing
    assert dll.is_file() or not builds_win64()
    bd = ET.parse(where / "sources" / "buildDescription.xml").getroot()
    units = [f.get("name") for f in bd.iter("SourceFile")]
    # the version-neutral core, the FMI 3.0 entry points, the model and its FMI 3.0 tables
    assert units == ["fmu_runtime.c", "fmu_state.c", "fmu_operations.c", "fmi3_functions.c", "PDController_model.c",
                     "PDController_fmi3.c"]
    out = tmp_path / "rebuilt.so"
    subprocess.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-I",
                    str(where / "sources"), *[str(where / "sources" / u) for u in units], "-o", str(out),
                    "-lm"], check=True)
    assert exported(out) == names


def test_a_model_without_joints_has_fixed_sizes_and_versions_are_checked(tmp_path):
    """A model without ``q[1] .. q[n]`` (the toy) builds for FMI 3.0 without the structural
    parameter: its vectors keep fixed sizes."""
    from runtime_toy import toy_spec
    from fmu_src import build_fmu

    root, variables = _variables(build_fmu(toy_spec(), tmp_path, fmi_version=3))
    assert "n" not in variables
    assert all(d.get("valueReference") is None for v in variables.values() for d in v.findall("Dimension"))
    with pytest.raises(BuildError, match="fmi_version must be 2 or 3"):
        build_fmu(toy_spec(), tmp_path, fmi_version=4)


def test_build_command_fmi_version_option(tmp_path, monkeypatch):
    import argparse

    from cosim import registry
    from cosim.commands import build as build_cli
    from cosim.registry import Model

    parser = argparse.ArgumentParser()
    build_cli.configure(parser)
    assert parser.parse_args([]).fmi_version == 2
    with pytest.raises(SystemExit):
        parser.parse_args(["--fmi-version", "1"])
    monkeypatch.setattr(registry, "MODELS", {
        "PDController": Model("PDController", "pd", "PD", "controller", "controller.fmu_spec:pd_spec")})
    assert build_cli.main(parser.parse_args(["--out", str(tmp_path), "--fmi-version", "3"])) == 0
    assert fmpy.read_model_description(str(tmp_path / "PDController.fmu")).fmiVersion == "3.0"
    monkeypatch.chdir(tmp_path)
    assert build_cli.main(parser.parse_args(["--fmi-version", "3"])) == 0
    assert (tmp_path / "build" / "fmus3" / "PDController.fmu").is_file()
