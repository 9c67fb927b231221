"""``arnn-cosim build``: builds what is available, names what is missing, exit status says so."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from cosim import registry
from cosim.commands import build as build_cli
from cosim.registry import Model


def parse(argv):
    parser = argparse.ArgumentParser()
    build_cli.configure(parser)
    return parser.parse_args(argv)


def test_defaults():
    args = parse([])
    assert str(args.out) == "build/fmus" and not args.force


def test_builds_available_and_reports_missing(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(registry, "MODELS", {
        "ToyDuffing": Model("ToyDuffing", "toy", "toy", "plant", "runtime_toy:toy_spec"),
        "Ghost": Model("Ghost", "ghost", "ghost", "controller", "no_such_module_for_the_test:ghost_spec"),
    })
    status = build_cli.main(parse(["--out", str(tmp_path)]))
    out = capsys.readouterr().out
    assert status == 1
    assert (tmp_path / "ToyDuffing.fmu").exists()
    assert "not built" in out and "ghost" in out and "no_such_module_for_the_test" in out


def test_all_available_exit_zero(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "MODELS", {
        "ToyDuffing": Model("ToyDuffing", "toy", "toy", "plant", "runtime_toy:toy_spec")})
    assert build_cli.main(parse(["--out", str(tmp_path), "--keep-sources", str(tmp_path / "src")])) == 0
    assert (tmp_path / "src" / "ToyDuffing" / "sources" / "ToyDuffing_model.c").exists()


def test_project_models_are_the_eight_fmus():
    assert [m.builder.split(":")[1] for m in registry.MODELS.values()] == [
        "manipulator_spec", "arnn_spec", "rbfnn_spec", "backstepping_spec", "pd_spec",
        "arnn_servo_spec", "backstepping_servo_spec", "pd_servo_spec"]
    assert list(registry.CONTROLLERS) == [
        "ARNNController", "RBFNNController", "BacksteppingController", "PDController",
        "ARNNServoController", "BacksteppingServoController", "PDServoController"]


def test_registry_lookup_by_cli_name_and_did_you_mean():
    from cosim.errors import ScenarioError

    assert registry.model("arnn") is registry.ARNN
    assert registry.controller("PDController") is registry.PD
    with pytest.raises(ScenarioError, match="did you mean 'arnn'"):
        registry.model("arn")
    with pytest.raises(ScenarioError, match="is the plant, not a controller"):
        registry.controller("plant")


@pytest.mark.slow
def test_project_build_validates_every_fmu(tmp_path):
    """The real ``arnn-cosim build``: all eight FMUs build, and fmpy validate finds no problem."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    assert build_cli.main(parse(["--out", str(tmp_path)])) == 0
    fmus = sorted(tmp_path.glob("*.fmu"))
    assert [f.stem for f in fmus] == ["ARNNController", "ARNNServoController", "BacksteppingController",
                                      "BacksteppingServoController", "ManipulatorPlant", "PDController",
                                      "PDServoController", "RBFNNController"]
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == [], fmu.name
        result = simulate_fmu(str(fmu), stop_time=0.05, output_interval=1e-3)
        assert all(np.all(np.isfinite(result[n])) for n in result.dtype.names), fmu.name


def _toy_fmu(tmp_path):
    import runtime_toy
    from fmu_src import build_fmu

    spec = runtime_toy.toy_spec()
    return spec, build_fmu(spec, tmp_path)


def test_cache_reuses_only_an_unaltered_fmu(tmp_path):
    """The cache checks the file's SHA-256, not just its GUID: a binary changed after the build
    (the zip still valid, the GUID the same) is rebuilt, never loaded."""
    import zipfile

    from fmu_src import build_fmu

    spec, fmu = _toy_fmu(tmp_path)
    original = fmu.read_bytes()
    stamp = fmu.stat().st_mtime_ns
    assert build_fmu(spec, tmp_path) == fmu and fmu.stat().st_mtime_ns == stamp  # reused
    tampered = tmp_path / "tampered.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tampered, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename.endswith(".so"):
                data = data[:-64] + bytes(64)
            dst.writestr(item, data)
    tampered.replace(fmu)
    assert build_fmu(spec, tmp_path) == fmu
    assert fmu.read_bytes() != tampered.name and zipfile.ZipFile(fmu).testzip() is None
    so = [n for n in zipfile.ZipFile(fmu).namelist() if n.endswith(".so")][0]
    assert zipfile.ZipFile(fmu).read(so) == zipfile.ZipFile(__import__("io").BytesIO(original)).read(so)
    fmu.write_bytes(original[: len(original) // 2])  # truncated
    build_fmu(spec, tmp_path)
    assert zipfile.ZipFile(fmu).testzip() is None


def test_keep_sources_works_with_a_cached_fmu(tmp_path):
    from fmu_src import build_fmu

    spec, fmu = _toy_fmu(tmp_path)
    keep = tmp_path / "keep"
    assert build_fmu(spec, tmp_path, build_dir=keep) == fmu  # cached: unpacked, not rebuilt
    assert (keep / "sources" / "ToyDuffing_model.c").is_file()
    assert (keep / "modelDescription.xml").is_file()
