"""The robot scenario through the command line: ``build``, ``run``, ``sweep`` and ``export-ssp``
with ``--urdf FILE`` (a two-link arm written here) and ``--robot NAME``, and their errors.

The runs are short (0.5-1 s at 1 ms) on a two-joint arm, so its FMUs build in about 40 s once
(the servo ARNN's RK4 step most of it) into ``build/test-fmus/robot-cli`` and are reused by spec
hash afterwards.  The 6- and 7-joint arms' FMUs take minutes to build; they are exercised by
``benchmarks/robot_controllers.py`` and ``tests/controller/test_robot_controller_fmu.py``; here a
named robot is only asked for where the command refuses it before building anything.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.commands import cli
from tests.plant.urdf_samples import inertial, joint, link, robot, two_link, write

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "build" / "test-fmus" / "robot-cli"
#: The two-link sample's effort limit on both joints (N m): ``urdf_samples.joint``'s ``<limit effort="50">``.
EFFORT = 50.0


@pytest.fixture(scope="module")
def arm(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("arm"), two_link())


def _run(argv, capsys) -> tuple[int, str, str]:
    status = cli.main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as f:
        return {str(n): f["data"][:, i] for i, n in enumerate(f["names"])} | {"time": f["time"]}


@pytest.mark.slow
def test_run_urdf_tracks_within_the_effort_limits(arm, tmp_path, capsys, monkeypatch):
    """``run --urdf``: both designs run on the arm of the file, every torque sample within the
    file's effort limit, the error after 0.25 s under the verdict's 0.05 rad, each run judged;
    at ``COLUMNS=100`` no line it prints is wider."""
    monkeypatch.setenv("COLUMNS", "100")
    out = tmp_path / "res"
    status, text, err = _run(["run", "--urdf", str(arm), "--controllers", "arnn-servo", "pd-servo",
                              "--t-stop", "0.5", "--out", str(out), "--fmu-dir", str(FMUS), "--no-progress"], capsys)
    assert status == 0, err
    verdicts = json.loads((out / "verdicts.json").read_text())
    assert set(verdicts) == {"arnn_servo", "pd_servo"}
    assert all(v["verdict"] == "stable" for v in verdicts.values()), verdicts
    for key in ("arnn_servo", "pd_servo"):
        sig = _npz(out / "runs" / f"{key}.npz")
        t = sig["time"]
        assert len(t) == 501 and abs(t[-1] - 0.5) < 1e-12  # every 1 ms sample recorded
        for i in (1, 2):
            assert np.max(np.abs(sig[f"plant.tau[{i}]"])) <= EFFORT
            late = t >= 0.25
            assert np.max(np.abs(sig[f"controller.z1[{i}]"][late])) < 0.05
    rows = json.loads((out / "metrics.json").read_text())[0]["rows"]
    assert sorted({r["joint"] for r in rows}) == [1, 2]
    assert "stable" in text and "verdicts" in text
    assert max(len(line) for line in (text + err).splitlines()) <= 100


@pytest.mark.slow
def test_sweep_urdf_studies_the_arm(arm, tmp_path, capsys, monkeypatch):
    """``sweep --urdf``: the arm's PD design on a two-step grid, one row per step, both finite;
    at ``COLUMNS=100`` no line it prints is wider."""
    monkeypatch.setenv("COLUMNS", "100")
    out = tmp_path / "sweep"
    status, text, err = _run(["sweep", "--urdf", str(arm), "--controllers", "pd-servo", "--h", "2e-3", "1e-3",
                              "--t-stop", "0.5", "--no-bisect", "--schemes", "gauss-seidel", "--workers", "1",
                              "--out", str(out), "--fmu-dir", str(FMUS), "--no-progress", "--no-figures"], capsys)
    assert status == 0, err
    rows = json.loads((out / "table.json").read_text())["rows"]
    assert sorted(r["h"] for r in rows) == [1e-3, 2e-3]
    assert all(r["verdict"] != "diverged" for r in rows)
    assert max(len(line) for line in (text + err).splitlines()) <= 100


@pytest.mark.slow
def test_export_ssp_urdf_couples_every_joint(arm, tmp_path, capsys):
    """``export-ssp --urdf``: the arm's plant and PD design, 3 n = 6 connections, the 1 ms step."""
    ssp = tmp_path / "arm.ssp"
    status, text, err = _run(["export-ssp", "--urdf", str(arm), "--controller", "PDServoController",
                              "--t-stop", "1", "--out", str(ssp), "--fmu-dir", str(FMUS)], capsys)
    assert status == 0, err
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"resources/ManipulatorPlant_sample.fmu", "resources/PDServoController.fmu"} <= names
    assert ssd.count("<ssd:Connection ") == 6
    assert "0.001" in ssd or "1e-3" in ssd or "1000000" in ssd


@pytest.mark.slow
def test_build_urdf_builds_the_fmus_run_reuses(arm, tmp_path, capsys):
    """``build --urdf``: the arm's plant and its three controller designs into ``<out>/<arm>/``,
    one line each; ``run --urdf`` on the same folder then rebuilds none of them (same files,
    untouched), and a second ``build`` reuses them too."""
    status, text, err = _run(["build", "--urdf", str(arm), "--out", str(FMUS)], capsys)
    assert status == 0, err
    folder = FMUS / "sample"
    names = {"ManipulatorPlant_sample", "ARNNServoController", "PDServoController", "BacksteppingServoController"}
    printed = dict(line.split()[:2] for line in text.splitlines() if line.split()[:1] and line.split()[0] in names)
    assert printed == {n: str(folder / f"{n}.fmu") for n in names}
    stamps = {n: (folder / f"{n}.fmu").stat().st_mtime_ns for n in names}
    status, _, err = _run(["run", "--urdf", str(arm), "--t-stop", "0.05", "--out", str(tmp_path / "res"),
                           "--fmu-dir", str(FMUS), "--no-progress", "--no-figures"], capsys)
    assert status == 0, err
    assert set(json.loads((tmp_path / "res" / "verdicts.json").read_text())) == {
        "arnn_servo", "pd_servo", "backstepping_servo"}
    status, _, err = _run(["build", "--urdf", str(arm), "--out", str(FMUS)], capsys)
    assert status == 0, err
    assert {n: (folder / f"{n}.fmu").stat().st_mtime_ns for n in names} == stamps


def _negative_mass(t: Path) -> str:
    text = robot(link("base", inertial(5.0, "0 0 0", 0.1, 0.1, 0.1)), link("upper", inertial(-1.0)),
                 joint("shoulder", "base", "upper"))
    return str(write(t, text, "negative.urdf"))


#: The commands that take an arm, with the --out each writes (a folder, or the .ssp file).
ARM_COMMANDS = {"build": "o", "run": "o", "sweep": "o", "export-ssp": "o.ssp"}
#: (id, the arm's options (tmp_path) -> argv, text the one line must hold): refused by every
#: command of ARM_COMMANDS, status 2, before anything is built or written
ARM_ERRORS = [
    ("unknown robot", lambda t: ["--robot", "ur6"], "ur5, ur10, panda"),
    ("missing URDF", lambda t: ["--urdf", str(t / "none.urdf")], "no such file"),
    ("URDF not XML", lambda t: ["--urdf", str(write(t, "<robot name='x'><link", "bad.urdf"))], "not well-formed XML"),
    ("URDF not a robot", lambda t: ["--urdf", str(write(t, "<sdf/>", "x.urdf"))], "not <robot>"),
    ("negative mass", lambda t: ["--urdf", _negative_mass(t)], "upper"),
    ("both arms", lambda t: ["--robot", "ur5", "--urdf", "a.urdf"], "not allowed with argument"),
]
# (id, argv builder(tmp_path) -> argv, exit status, text the one line must hold); nothing is built
CASES = [(f"{command} {name}", lambda t, c=command, o=out, arm=arm: [c, *arm(t), "--out", str(t / o)], 2, text)
         for command, out in ARM_COMMANDS.items() for name, arm, text in ARM_ERRORS] + [
    ("unknown robot names --urdf", lambda t: ["sweep", "--robot", "ur6", "--out", str(t / "o")], 2, "--urdf FILE"),
    ("robot with paper scenarios", lambda t: ["run", "--robot", "ur5", "--scenarios", "fig4", "--out", str(t / "o")],
     2, "only for the paper's 3-link arm"),
    ("robot controllers without a robot", lambda t: ["run", "--controllers", "pd-servo", "--out", str(t / "o")],
     2, "give --robot NAME or --urdf FILE"),
    ("paper controller on a robot", lambda t: ["run", "--robot", "ur5", "--controllers", "pd", "--out", str(t / "o")],
     2, "arnn-servo, pd-servo, backstepping-servo"),
    ("sweep robot design on the paper arm", lambda t: ["sweep", "--controllers", "pd-servo", "--out", str(t / "o")],
     2, "designed for a robot arm"),
    ("build into a package", lambda t: ["build", "--urdf", str(write(t, two_link())), "--out", str(ROOT / "plant")],
     3, f"--out {ROOT / 'plant' / 'sample'} is inside the Python package"),
    ("build robot as FMI 3.0", lambda t: ["build", "--robot", "ur5", "--fmi-version", "3", "--out", str(t / "o")],
     2, "leave out --fmi-version 3"),
    ("SSP paper controller on a robot", lambda t: ["export-ssp", "--robot", "ur5", "--controller", "PDController",
                                                   "--out", str(t / "o.ssp")], 2, "PDServoController"),
]


@pytest.mark.parametrize("argv, status, text", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_robot_misuse_is_one_line_before_any_work(argv, status, text, tmp_path, capsys):
    with pytest.raises(SystemExit) if text == "not allowed with argument" else _nothing() as exc:
        got = cli.main(argv(tmp_path))
    err = capsys.readouterr().err
    got = exc.value.code if text == "not allowed with argument" else got
    assert got == status
    assert text in err, err
    assert len([line for line in err.splitlines() if line.startswith("arnn-cosim")]) == 1
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.ssp").exists()


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize("command", ["build", "run", "sweep", "export-ssp", "verify"])
def test_the_help_names_every_robot_the_plant_knows(command):
    """``--robot``'s help lists its names by hand (the help imports nothing heavy): each of
    :func:`plant.robot_names`."""
    import argparse
    import importlib

    import plant

    parser = argparse.ArgumentParser(prog=f"arnn-cosim {command}")
    importlib.import_module(cli.SUBCOMMANDS[command][0]).configure(parser)
    text = " ".join(parser.format_help().split())
    assert "--robot NAME" in text and "--urdf FILE" in text
    assert all(name in text for name in plant.robot_names())


@pytest.mark.slow
def test_run_urdf_takes_parameters_by_the_arms_fmu_names(arm, tmp_path, capsys):
    """``-p`` resolves against the arm's FMUs: a controller gain and a plant friction are the
    values the run's record holds; a body the arm does not have is refused by name."""
    out = tmp_path / "res"
    argv = ["run", "--urdf", str(arm), "--controllers", "pd-servo", "--t-stop", "0.2", "--out", str(out),
            "--fmu-dir", str(FMUS), "--no-progress", "--no-figures"]
    status, _, err = _run(argv + ["-p", "pd-servo.L2=30", "-p", "plant.F_v=0.2"], capsys)
    assert status == 0, err
    meta = json.dumps(json.loads((out / "runs" / "pd_servo.json").read_text()))
    assert '"L2[2]": 30.0' in meta and '"F_v[2]": 0.2' in meta
    status, _, err = _run(argv[:-4] + ["--out", str(tmp_path / "o"), "--fmu-dir", str(FMUS), "-p", "plant.m[3]=2"],
                          capsys)
    assert status == 2 and "has no parameter 'm[3]'" in err


def test_export_fmu_urdf_loop_refuses_desired_positions_beyond_the_files_limits(arm):
    """``export-fmu --urdf``: the loop's identifier names the arm, and with trajectory inputs each
    ``q_d[i]`` is bounded by joint ``i``'s ``<limit lower upper>`` of the file (read back from the
    sample's text, not from the plant's data)."""
    import xml.etree.ElementTree as ET

    from cosim.commands.export_fmu import loop_spec

    spec = loop_spec("pd-servo", urdf=arm, trajectory="inputs")
    assert spec.model_identifier.lower().endswith(arm.stem.lower() + "loop"), spec.model_identifier
    limits = [(float(e.get("lower")), float(e.get("upper")))
              for e in ET.parse(arm).getroot().iter("limit")]
    ranges = {v.name: (v.lower, v.upper) for v in spec.inputs if v.name.startswith("q_d[")}
    assert ranges == {f"q_d[{i}]": lim for i, lim in enumerate(limits, start=1)}
