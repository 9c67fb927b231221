"""A new user's mistakes: every one is a usage error (2) or an environment error (3), in one line,
before any work, and never an internal error (70).

The cases of the issue that prompted this probe, then cases of its own: bounds on work (memory,
internal steps, samples, workers), options that contradict each other or repeat a value, numbers
written in forms the command line does not take, and ill-formed experiment files.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.commands import cli

HUGE = "9" * 401


def _toml(tmp_path: Path, text: str) -> str:
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return str(path)


# (id, argv builder(tmp_path) -> argv, exit status, text the one line must hold)
CASES = [
    # --- the cases
    ("401-digit TOML number", lambda t: ["run", "--experiment", _toml(t, f'[parameters]\n"plant.m[3]" = {HUGE}\n')],
     2, "is too large for a double"),
    ("TOML 1_5 is not 15", lambda t: ["run", "--experiment", _toml(t, '[parameters]\n"plant.m[3]" = 1_5\n')],
     2, "'1_5' is not a number as arnn-cosim reads them"),
    ("TOML hex", lambda t: ["run", "--experiment", _toml(t, "h = 0x10\n")], 2, "'0x10' is not a number"),
    ("verify --seed -1", lambda t: ["verify", "--seed", "-1"], 2, "must be at least 0"),
    ("verify --samples 1e9", lambda t: ["verify", "--samples", "1000000000"], 2, "at most 1000000"),
    ("sweep --scheduler garbage", lambda t: ["sweep", "--scheduler", "garbage", "--out", str(t / "s")], 2,
     "is not a Dask scheduler address"),
    ("run --t-stop 1e6: memory", lambda t: ["run", "--t-stop", "1e6", "--out", str(t / "r")], 2,
     "of memory available; shorten --t-stop"),
    ("max_internal_step 1e-12", lambda t: ["run", "--scenarios", "fig5", "-p", "plant.max_internal_step=1e-12",
                                           "--out", str(t / "r")], 2, "internal steps per communication step"),
    ("sweep --h with --h-range", lambda t: ["sweep", "--h", "1e-3", "--h-range", "4e-3", "1e-3"], 2,
     "not allowed with argument --h"),
    ("sweep --t-stop below --t-settle", lambda t: ["sweep", "--t-stop", "0.5", "--t-settle", "1", "--out",
                                                   str(t / "s")], 2, "is not before --t-stop 0.5 s"),
    ("sweep one step", lambda t: ["sweep", "--t-stop", "1e-3", "--h", "4e-3", "--t-settle", "0", "--out",
                                  str(t / "s")], 2, "less than 4 steps of the largest h"),
    ("sweep --schemes jacobi jacobi", lambda t: ["sweep", "--schemes", "jacobi", "jacobi", "--out", str(t / "s")],
     2, "gives 'jacobi' twice"),
    ("export-ssp stop below one step", lambda t: ["export-ssp", "--h", "1e-5", "--t-stop", "1e-6", "--out",
                                                  str(t / "a.ssp")], 2, "not a whole number of steps"),
    ("export-ssp step not whole ns", lambda t: ["export-ssp", "--h", "1.5e-10", "--out", str(t / "a.ssp")], 2,
     "not a whole number of nanoseconds"),
    # --- beyond the list
    ("run in all too long", lambda t: ["run", "--scenarios", "fig5", "-p", "plant.max_internal_step=1e-9",
                                       "--out", str(t / "r")], 2, "internal RK4 steps in all"),
    ("run a tiny step", lambda t: ["run", "--scenarios", "fig5", "--h", "1e-12", "--t-stop", "1e-2", "--out",
                                   str(t / "r")], 2, "internal RK4 steps in all"),
    ("run --max-internal-steps 0", lambda t: ["run", "--max-internal-steps", "0"], 2, "must be a finite number >= 1"),
    ("run a scenario twice", lambda t: ["run", "--scenarios", "fig5", "fig5", "--out", str(t / "r")], 2,
     "is given twice"),
    ("experiment h as text", lambda t: ["run", "--experiment", _toml(t, 'h = "1e-5"\n')], 2,
     "must be a number of seconds"),
    ("experiment nested parameters", lambda t: ["run", "--experiment", _toml(t, '[parameters.plant]\nm = 1\n')], 2,
     "must be a number or a list of numbers"),
    ("experiment inf", lambda t: ["run", "--experiment", _toml(t, "t_stop = inf\n")], 2, "'inf' is not a number"),
    ("experiment is a folder", lambda t: ["run", "--experiment", str(t)], 2, "cannot be read"),
    ("experiment with a byte-order mark", lambda t: ["run", "--experiment", _toml(t, "\ufeffh = 1e-5\n")], 2,
     "is not valid TOML"),
    ("experiment out in a package", lambda t: ["run", "--experiment", _toml(t, 'out = "plant"\nscenarios = ["fig5"]\n'
                                                                        't_stop = 0.002\n')], 3,
     "inside the Python package"),
    ("sweep too many workers", lambda t: ["sweep", "--workers", "100000", "--out", str(t / "s")], 2,
     "more than 4 per core"),
    ("sweep a repeated controller", lambda t: ["sweep", "--controllers", "pd", "pd", "--out", str(t / "s")], 2,
     "gives 'pd' twice"),
    ("sweep a repeated variation value", lambda t: ["sweep", "--controllers", "pd", "--vary", "controller.L2",
                                                    "40", "40", "--out", str(t / "s")], 2, "gives '40' twice"),
    ("sweep boundary run shorter than t_settle", lambda t: ["sweep", "--boundary-t-stop", "0.5", "--t-settle",
                                                             "0.6", "--out", str(t / "s")], 2,
     "before --boundary-t-stop 0.5 s"),
    ("sweep reversed range", lambda t: ["sweep", "--h-range", "1e-3", "4e-3", "--out", str(t / "s")], 2, "h_min"),
    ("sweep scheduler port 0", lambda t: ["sweep", "--scheduler", "tcp://localhost:0"], 2,
     "is not a Dask scheduler address"),
    ("verify --qd-max nan", lambda t: ["verify", "--qd-max", "nan"], 2, "finite number > 0"),
    ("verify -K 0", lambda t: ["verify", "-K", "0"], 2, "must be at least 1"),
    ("export-ssp out an FMU", lambda t: ["export-ssp", "--out", str(t / "ManipulatorPlant.fmu")], 3, "ends in .ssp"),
    ("build into a package", lambda t: ["build", "--out", "plant"], 3, "inside the Python package"),
    ("state folder is a file", lambda t: ["run", "--scenarios", "fig5", "--t-stop", "0.002", "--out", str(t / "r")],
     3, "ARNN_COSIM_STATE_DIR"),
]


@pytest.mark.parametrize("name, argv, status, message", CASES, ids=[c[0] for c in CASES])
def test_every_misuse_is_one_line_of_usage_or_environment(name, argv, status, message, capsys, tmp_path,
                                                          monkeypatch):
    from cosim.results.placement import source_root

    if "plant" in " ".join(argv(tmp_path)) and source_root() is not None:
        monkeypatch.chdir(source_root())  # 'plant' is the package of the source tree
    if name == "state folder is a file":
        (tmp_path / "blocker").write_text("x")
        monkeypatch.setenv("ARNN_COSIM_STATE_DIR", str(tmp_path / "blocker" / "state"))
    try:
        code = cli.main(argv(tmp_path))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == status, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("usage:") and not ln.startswith(" ")]
    assert len(lines) == 1 and message in lines[0], err
    assert "internal error" not in err and "Traceback" not in err
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


def test_the_command_line_wins_over_an_experiment_file(paper_fmus_for_cli, capsys, tmp_path):
    """As the documentation says: the file sets L2 = 40, the command line 50 for every joint and
    joint 1 only after that; the run uses the command line's values."""
    exp = _toml(tmp_path, 'scenarios = ["fig5"]\nt_stop = 0.002\n[parameters]\n"controller.L2" = 40\n'
                          '"plant.m[3]" = 3.0\n')
    out = tmp_path / "r"
    code = cli.main(["run", "--experiment", exp, "-p", "controller.L2=50", "-p", "controller.L2[1]=55",
                     "--fmu-dir", str(paper_fmus_for_cli), "--out", str(out), "--no-figures", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0, err
    import json

    applied = json.loads((out / "runs" / "arnn_dist.json").read_text())["parameters_in_effect"]
    assert [applied["controller"][f"L2[{i}]"] for i in (1, 2, 3)] == [55.0, 50.0, 50.0]
    assert applied["plant"]["m[3]"] == 3.0  # what the command line does not set stays the file's
    saved = (out / "experiment.toml").read_text()
    assignments = [line for line in saved.splitlines() if line.startswith('"controller.L2')]
    # Only the parameter lines: the saved file also names its paths, which may contain any digits.
    assert assignments == ['"controller.L2" = 50.0', '"controller.L2[1]" = 55.0'], saved


@pytest.fixture
def paper_fmus_for_cli():
    """The test FMU cache of tests/cosim (the paper's plant, ARNN and PD, with their build records)."""
    from cosim.experiments.experiment import build_fmus

    cache = Path(__file__).resolve().parents[1] / "build" / "test-fmus"
    build_fmus(["ManipulatorPlant", "ARNNController"], cache)
    return cache


def _exe() -> str:
    return str(Path(sys.executable).with_name("arnn-cosim"))


def test_output_piped_into_head_ends_quietly(paper_fmus_for_cli, tmp_path):
    """``arnn-cosim ... | head -1``: when the reader goes away, the command ends quietly (status
    141, as a SIGPIPE would), not with a message blaming the path and the free space.  The reader
    here closes its end at once, so the first line the command writes meets the closed pipe
    (with ``head`` the output may fit the pipe's buffer before it exits, and then nothing breaks)."""
    for argv in (["verify", "--model", "tip", "--no-proof"],
                 ["run", "--scenarios", "fig5", "--t-stop", "0.002", "--no-figures", "--no-progress",
                  "--fmu-dir", str(paper_fmus_for_cli), "--out", str(tmp_path / "r")]):
        proc = subprocess.Popen([_exe(), *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
        proc.stdout.close()
        err = proc.stderr.read()
        assert proc.wait(timeout=300) == 141, err
        assert err == "", err


def test_a_pipe_into_head_shows_the_first_line_and_no_error(paper_fmus_for_cli, tmp_path):
    proc = subprocess.run(f"{_exe()} verify --model tip --no-proof | head -1", shell=True, executable="/bin/bash",
                          capture_output=True, text=True, timeout=300)
    assert proc.stdout.startswith("Properties 1-3") and len(proc.stdout.splitlines()) == 1
    assert proc.stderr == ""


def test_a_short_study_keeps_its_torque_criterion(paper_fmus_for_cli, capsys, tmp_path):
    """0.5 s runs end before the default --t-settle of 1 s: the criterion moves to 0.25 s (with a
    note) instead of lapsing, so the PD loop at 1 ms, which commands tens of kN m, is not 'stable'."""
    from cosim.experiments.experiment import build_fmus

    build_fmus(["PDController"], paper_fmus_for_cli)
    out = tmp_path / "s"
    code = cli.main(["sweep", "--controllers", "pd", "--schemes", "gauss-seidel", "--h", "1e-3", "5e-4",
                     "--t-stop", "0.5", "--no-bisect", "--workers", "1", "--no-figures", "--no-progress",
                     "--fmu-dir", str(paper_fmus_for_cli), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "the verdict judges from 0.25 s on" in captured.out
    import csv

    with open(out / "table.csv", newline="") as f:
        verdicts = {float(r["h"]): r["verdict"] for r in csv.DictReader(f)}
    assert verdicts == {1e-3: "excessive-torque", 5e-4: "stable"}
