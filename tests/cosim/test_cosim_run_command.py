"""``arnn-cosim run`` as a new user meets it: parameters, experiment files, errors, output folders.

Every user error is one line on stderr and exit status 2 (usage, configuration, input) or 3
(output, environment), found before any simulation runs; a divergence is 1 and Ctrl-C 130.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.commands import cli

SHORT = ["--scenarios", "fig5", "--t-stop", "0.002", "--no-figures", "--no-progress"]


def run(argv, capsys):
    status = cli.main(["run", *argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def strict_json(path: Path):
    def refuse(name):
        raise ValueError(f"{path} holds {name}, which is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.mark.parametrize("option", ["--h", "--t-stop"])
@pytest.mark.parametrize("value", ["0", "-1e-5", "nan", "inf", "ten"])
def test_bad_step_or_stop_time_is_a_usage_error(option, value, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", f"{option}={value}", "--out", str(tmp_path / "r")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "seconds" in err
    assert not (tmp_path / "r").exists()


def test_step_not_dividing_the_stop_time(capsys, tmp_path):
    status, _, err = run(["--scenarios", "fig5", "--h", "3e-5", "--t-stop", "0.001", "--out", str(tmp_path)], capsys)
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "not an integer multiple of h" in err and "Traceback" not in err


@pytest.mark.parametrize("assignment, message", [
    ("controller.L_2=40", "has no parameter 'L_2'; did you mean 'L2'"),
    ("plant.m=1,2", "'m' of ManipulatorPlant has 3 entries (m[1]..m[3]); give 1 value (every entry) or 3"),
    ("plant.m[1]=-1", "ManipulatorPlant parameter 'm[1]' = -1.0 is out of range: it must be > 0"),
    ("contrller.L2=40", "unknown instance 'contrller'; did you mean 'controller'"),
    ("plant.q[1]=0", "'q[1]' is an output of ManipulatorPlant, not a parameter"),
    ("controller.L2", "must read instance.name=value"),
    ("controller.L2=nan", "is not a finite number"),
    ("pd.L2=40", "no selected run uses 'pd'"),
])
def test_bad_parameter_is_one_line_before_any_run(assignment, message, capsys, tmp_path):
    status, out, err = run([*SHORT, "--out", str(tmp_path / "r"), "-p", assignment], capsys)
    assert status == 2, err
    assert message in err and len(err.strip().splitlines()) == 1
    assert "run arnn_dist" not in out and not (tmp_path / "r").exists()


def test_output_that_is_a_file_is_refused_before_any_work(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    status, out, err = run([*SHORT, "--out", str(blocker / "results")], capsys)
    assert status == 3 and "is a file" in err and "building the FMUs" not in out


def test_parameters_are_applied_recorded_and_reproduced(paper_fmus, fmu_cache, capsys, tmp_path):
    """The values reach the FMUs (read back from them), the experiment file is saved, and running
    it again gives the same numbers; the default FMUs are not rebuilt with the new values."""
    out1 = tmp_path / "one"
    before = {p.name: p.stat().st_mtime_ns for p in fmu_cache.glob("*.fmu")}
    status, _, err = run([*SHORT, "--fmu-dir", str(fmu_cache), "--out", str(out1),
                          "-p", "plant.m[3]=3.2", "-p", "controller.L2=40,50,60", "-p", "arnn.k_M=10"], capsys)
    assert status == 0, err
    meta = strict_json(out1 / "runs" / "arnn_dist.json")
    applied = meta["parameters_in_effect"]
    assert applied["plant"]["m[3]"] == 3.2 and applied["plant"]["m[2]"] == 3.2  # the paper's m[2] is 3.2 too
    assert [applied["controller"][f"L2[{i}]"] for i in (1, 2, 3)] == [40.0, 50.0, 60.0]
    assert applied["controller"]["k_M"] == 10.0
    assert {p.name: p.stat().st_mtime_ns for p in fmu_cache.glob("*.fmu")} == before
    exp = (out1 / "experiment.toml").read_text()
    assert '"plant.m[3]" = 3.2' in exp and '"controller.L2" = [40.0, 50.0, 60.0]' in exp
    out2 = tmp_path / "two"
    status, _, err = run(["--experiment", str(out1 / "experiment.toml"), "--out", str(out2)], capsys)
    assert status == 0, err
    from cosim.results.result import SimulationResult

    a, b = (SimulationResult.load(o / "runs", "arnn_dist") for o in (out1, out2))
    assert all(np.array_equal(a[k], b[k]) for k in a.names)
    strict_json(out1 / "metrics.json")
    strict_json(out1 / "manifest.json")


def test_experiment_file_errors(capsys, tmp_path):
    f = tmp_path / "exp.toml"
    f.write_text('scenario = ["fig5"]\n')
    status, _, err = run(["--experiment", str(f)], capsys)
    assert status == 2 and "unknown key 'scenario' (did you mean 'scenarios'?)" in err
    f.write_text("h = 0\n")
    status, _, err = run(["--experiment", str(f)], capsys)
    assert status == 2 and "h = 0 must be a finite number of seconds > 0" in err
    f.write_text("h = [\n")
    status, _, err = run(["--experiment", str(f)], capsys)
    assert status == 2 and "is not valid TOML" in err
    status, _, err = run(["--experiment", str(tmp_path / "none.toml")], capsys)
    assert status == 2 and "does not exist" in err


def test_a_folder_in_use_is_refused(capsys, tmp_path):
    """A running arnn-cosim holds the folder; the message names its command and process."""
    holder = subprocess.Popen(
        [sys.executable, "-c", "import time\nfrom cosim.results.output import OutputFolder\n"
         f"with OutputFolder({str(tmp_path)!r}, 'run', log=lambda *a, **k: None):\n"
         "    print('ready', flush=True)\n    time.sleep(60)\n"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        status, _, err = run([*SHORT, "--out", str(tmp_path)], capsys)
    finally:
        holder.kill()
        holder.wait()
    assert status == 3 and f"in use by arnn-cosim run (process {holder.pid})" in err


def test_a_second_invocation_replaces_the_first_ones_files(paper_fmus, fmu_cache, capsys, tmp_path):
    status, _, _ = run([*SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0 and (tmp_path / "runs" / "arnn_nodist.npz").is_file()
    status, out, _ = run(["--scenarios", "baselines", "--t-stop", "0.002", "--no-figures", "--no-progress",
                          "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0 and "were removed so the two never mix" in out
    assert not (tmp_path / "runs" / "arnn_nodist.npz").exists()
    assert (tmp_path / "runs" / "pd_dist.npz").is_file()
    assert not (tmp_path / ".arnn-cosim.lock").exists()


def test_internal_error_and_debug(monkeypatch, capsys):
    from cosim.experiments import experiment

    def broken(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(experiment, "run_scenarios", broken)
    assert cli.main(["run"]) == 70
    err = capsys.readouterr().err
    assert "internal error RuntimeError: boom (this is a bug" in err and "Traceback" not in err
    assert cli.main(["--debug", "run"]) == 70
    assert "Traceback" in capsys.readouterr().err
    assert cli.main(["run", "--debug"]) == 70
    assert "Traceback" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_exits_130_without_traceback(paper_fmus, fmu_cache, tmp_path):
    exe = Path(sys.executable).with_name("arnn-cosim")
    proc = subprocess.Popen([str(exe), "run", "--scenarios", "fig5", "--no-figures", "--no-progress",
                             "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    line = ""
    while "run arnn_dist" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err
    assert "\r" not in err and "\r" not in out  # piped: no progress bar, no carriage-return trail
    assert not (tmp_path / ".arnn-cosim.lock").exists()


@pytest.mark.slow
def test_ctrl_c_is_answered_within_a_second_even_when_each_step_is_long(paper_fmus, fmu_cache, tmp_path):
    """With max_internal_step = 1e-10 s the plant takes 1e5 internal steps per communication step
    (the most the budget allows), 40 ms each: the master returns to Python after every chunk
    sized to take about 0.1 s, so Ctrl-C ends the run at once instead of after the whole chunk
    of steps (35 s here when the chunk was 20000 steps)."""
    exe = Path(sys.executable).with_name("arnn-cosim")
    proc = subprocess.Popen([str(exe), "run", "--scenarios", "fig5", "--t-stop", "0.01", "-p",
                             "plant.max_internal_step=1e-10", "--no-figures", "--no-progress",
                             "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = ""
    deadline = time.monotonic() + 120
    while "run arnn_dist" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
    time.sleep(1.5)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    took = time.monotonic() - sent
    assert proc.returncode == 130, (out, err)
    assert "interrupted at t =" in out
    assert took < 3.0, f"{took:.1f} s from Ctrl-C to the end (saving the partial result included)"


@pytest.mark.parametrize("where", ["building", "saving"])
def test_ctrl_c_while_building_or_saving(where, paper_fmus, fmu_cache, monkeypatch, capsys, tmp_path):
    """Wherever Ctrl-C lands: exit 130, one line, no traceback, the lock released, and no result
    set that loads (the run being saved has no manifest)."""
    from cosim.errors import ResultFileError
    from cosim.experiments import experiment
    from cosim.results.result import SimulationResult

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    if where == "building":
        monkeypatch.setattr(experiment, "build_fmus", interrupt)
    else:
        real_csv = __import__("cosim.results.result", fromlist=["_write_csv"])._write_csv
        calls = []

        def csv_then_interrupt(path, table):
            real_csv(path, table)
            calls.append(path)
            raise KeyboardInterrupt

        monkeypatch.setattr("cosim.results.result._write_csv", csv_then_interrupt)
    status, _, err = run([*SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 130 and err.strip() == "arnn-cosim run: interrupted"
    assert not (tmp_path / ".arnn-cosim.lock").exists() and not (tmp_path / "manifest.json").exists()
    if where == "saving":
        assert calls  # the interrupt came after a file of the set was written
        with pytest.raises(ResultFileError, match="missing|incomplete"):
            SimulationResult.load(tmp_path / "runs", "arnn_dist")


def test_a_damaged_fmu_in_the_fmu_folder_is_rebuilt(paper_fmus, capsys, tmp_path):
    """A CRC-damaged, a Model-Exchange-only or a library-less FMU in --fmu-dir is not loaded: the
    cache's checksum sees it changed, and it is built again."""
    import shutil
    import zipfile

    fmu_dir = tmp_path / "fmus"
    fmu_dir.mkdir()
    for ident, path in paper_fmus.items():
        shutil.copy(path, fmu_dir / path.name)
        shutil.copy(path.with_name(f".{path.name}.sha256"), fmu_dir / f".{path.name}.sha256")
    arnn = fmu_dir / "ARNNController.fmu"
    damaged = bytearray(arnn.read_bytes())
    damaged[len(damaged) // 3] ^= 0xFF  # CRC damage
    arnn.write_bytes(bytes(damaged))
    plant = fmu_dir / "ManipulatorPlant.fmu"
    with zipfile.ZipFile(paper_fmus["ManipulatorPlant"]) as src, zipfile.ZipFile(plant, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):  # no library
                dst.writestr(item, src.read(item))
    status, out, err = run([*SHORT, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "r")], capsys)
    assert status == 0, err
    for f in (arnn, plant):
        with zipfile.ZipFile(f) as zf:
            assert zf.testzip() is None and any(n.endswith(".so") for n in zf.namelist())
