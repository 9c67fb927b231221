"""The commands never destroy what arnn-cosim did not write: results folders, FMU folders, SSP files.

Every case runs the real command (``cli.main``) on short runs, and checks the bytes of every
file that is not arnn-cosim's before and after.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.commands import cli
from cosim.results import ownership

SHORT = ["--scenarios", "fig5", "--t-stop", "0.002", "--no-figures", "--no-progress"]
SHORT_SWEEP = ["--controllers", "pd", "--h", "4e-3", "--t-stop", "0.04", "--no-bisect", "--workers", "1",
               "--no-figures", "--no-progress"]


def command(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def snapshot(folder: Path) -> dict[str, tuple[str, int]]:
    """Every file under ``folder``: its SHA-256 and mtime (so a rewrite with the same bytes shows too)."""
    return {p.relative_to(folder).as_posix(): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def seed_foreign(folder: Path) -> None:
    """A user's files, including a forged manifest and a forged journal that list them with their
    true sizes and checksums."""
    (folder / "runs").mkdir(parents=True)
    (folder / "notes.txt").write_text("my notes on the runs\n")
    (folder / "runs" / "arnn_dist.csv").write_text("my own table\n")  # a name arnn-cosim does not write
    (folder / "analysis.py").write_text("print('mine')\n")
    files = {rel: {"path": rel, "bytes": (folder / rel).stat().st_size,
                   "sha256": hashlib.sha256((folder / rel).read_bytes()).hexdigest()}
             for rel in ("notes.txt", "runs/arnn_dist.csv", "analysis.py")}
    (folder / "manifest.json").write_text(json.dumps({"format": "arnn-cosim manifest", "version": 1,
                                                      "files": files, "command": "run"}))
    lines = [f"arnn-cosim-journal-1 {'ab' * 32} run"]
    lines += [f"F {'cd' * 32} {e['bytes']} {e['sha256']} {rel}" for rel, e in files.items()]
    (folder / ownership.JOURNAL_NAME).write_text("\n".join(lines) + "\n")


def test_a_folder_of_foreign_files_and_a_forged_manifest_keeps_every_byte(paper_fmus, fmu_cache, capsys, tmp_path):
    out = tmp_path / "results"
    seed_foreign(out)
    before = snapshot(out)
    status, stdout, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(out)], capsys)
    assert status == 3, err
    assert "holds 5 files arnn-cosim did not write" in err and "--force" in err
    assert "building the FMUs" not in stdout
    assert snapshot(out) == before


def test_with_force_the_foreign_files_are_kept_and_only_the_commands_own_paths_replaced(
        paper_fmus, fmu_cache, capsys, tmp_path):
    out = tmp_path / "results"
    seed_foreign(out)
    before = snapshot(out)
    status, stdout, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(out), "--force"],
                                  capsys)
    assert status == 0, err
    assert "also holds 5 files arnn-cosim did not write; they are kept" in stdout
    after = snapshot(out)
    replaced = {"manifest.json", ownership.JOURNAL_NAME}  # the paths the command writes
    assert {k: v for k, v in before.items() if k not in replaced} == {k: after[k] for k in before if k not in replaced}
    # and a rerun without --force still refuses: the user's files are still not arnn-cosim's
    status, _, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(out)], capsys)
    assert status == 3 and "notes.txt" in err


def test_a_rerun_removes_exactly_the_files_the_previous_run_wrote(paper_fmus, fmu_cache, capsys, tmp_path):
    status, _, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0, err
    first = set(snapshot(tmp_path))
    assert "runs/arnn_nodist.npz" in first and "manifest.json" in first
    status, out, err = command(["run", "--scenarios", "baselines", "--t-stop", "0.002", "--no-figures",
                                "--no-progress", "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0, err
    assert "were removed so the two never mix" in out
    second = set(snapshot(tmp_path))
    assert "runs/arnn_nodist.npz" not in second and "runs/pd_dist.npz" in second
    assert ownership.read(tmp_path).files.keys() == second - {ownership.JOURNAL_NAME}


def test_a_result_edited_after_the_run_is_not_removed(paper_fmus, fmu_cache, capsys, tmp_path):
    status, _, _ = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0
    with open(tmp_path / "metrics.txt", "a") as f:
        f.write("my remark\n")
    before = (tmp_path / "metrics.txt").read_bytes()
    status, _, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 3 and "metrics.txt" in err and "changed since" in err
    assert (tmp_path / "metrics.txt").read_bytes() == before


def test_files_of_a_killed_run_are_proven_and_removed_by_the_next(tmp_path, capsys):
    """A process killed while it writes leaves no manifest, but every completed file is in the journal."""
    code = ("import os\nfrom cosim.results.output import OutputFolder\nfrom cosim.results.atomic import atomic_write_text\n"
            f"with OutputFolder({str(tmp_path)!r}, 'run', log=lambda *a, **k: None):\n"
            f"    atomic_write_text({str(tmp_path / 'runs' / 'a.json')!r}, '{{}}')\n"
            f"    atomic_write_text({str(tmp_path / 'metrics.txt')!r}, 'x')\n"
            "    os._exit(9)\n")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 9
    assert (tmp_path / ".arnn-cosim.lock").exists() and not (tmp_path / "manifest.json").exists()
    from cosim.results.output import OutputFolder

    notes = []
    with OutputFolder(tmp_path, "run", log=notes.append):
        pass
    assert "its 2 files were removed" in " ".join(notes) and "no longer runs" in " ".join(notes)
    assert not (tmp_path / "metrics.txt").exists() and not (tmp_path / "runs").exists()


def test_a_sweep_into_a_runs_results_is_refused_and_the_run_keeps_every_byte(paper_fmus, fmu_cache, capsys,
                                                                               tmp_path):
    status, _, _ = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 0
    before = snapshot(tmp_path)
    status, _, err = command(["sweep", *SHORT_SWEEP, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
    assert status == 3 and "holds the results of 'arnn-cosim run'" in err
    status, _, err = command(["sweep", *SHORT_SWEEP, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path / "runs"),
                              "--force"], capsys)
    assert status == 3 and "inside the results of 'arnn-cosim run'" in err
    assert snapshot(tmp_path) == before


def test_a_sweep_nested_in_a_runs_folder_and_the_run_leave_each_other_alone(paper_fmus, fmu_cache, capsys,
                                                                             tmp_path):
    """The default layout: results/ (run) holds results/sweep/ (sweep); each keeps to its own files."""
    status, _, err = command(["sweep", *SHORT_SWEEP, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path / "sweep")],
                             capsys)
    assert status == 0, err
    sweep = snapshot(tmp_path / "sweep")
    assert any(k.startswith("cache/") for k in sweep)
    for _ in range(2):
        status, _, err = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path)], capsys)
        assert status == 0, err
    assert snapshot(tmp_path / "sweep") == sweep
    status, out, err = command(["sweep", *SHORT_SWEEP, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path / "sweep")],
                               capsys)
    assert status == 0, err
    assert all(k in snapshot(tmp_path / "sweep") for k in sweep if k.startswith("cache/"))  # the cache is kept


@pytest.mark.parametrize("where, message", [
    (".", "is the project's source tree"),
    ("plant", "inside the Python package"),
    ("cosim/results", "inside the Python package"),
    ("docs/my-results", "source folder"),
])
def test_out_among_the_sources_is_refused_before_any_work(where, message, capsys, monkeypatch):
    from cosim.results.placement import source_root

    root = source_root()
    if root is None:
        pytest.skip("runs from an installed package, not a source tree")
    monkeypatch.chdir(root)
    before = set(os.listdir(root / where)) if (root / where).is_dir() else None
    status, out, err = command(["run", *SHORT, "--out", where], capsys)
    assert status == 3 and message in err, err
    assert "building the FMUs" not in out
    assert (set(os.listdir(root / where)) if (root / where).is_dir() else None) == before


def test_out_in_the_fmu_folder_is_refused(fmu_cache, capsys, tmp_path):
    status, _, err = command(["run", *SHORT, "--fmu-dir", str(tmp_path / "fmus"), "--out", str(tmp_path / "fmus")],
                             capsys)
    assert status == 3 and "is the FMU folder" in err
    status, _, err = command(["sweep", *SHORT_SWEEP, "--fmu-dir", str(tmp_path / "r" / "fmus"),
                              "--out", str(tmp_path / "r")], capsys)
    assert status == 3 and "holds the FMU folder" in err


def _users_fmu(folder: Path, name: str = "ManipulatorPlant.fmu") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_bytes(b"PK\x05\x06" + b"\0" * 18)  # an empty zip: the user's own file
    return path


def test_a_users_fmu_in_the_fmu_folder_is_never_overwritten(capsys, tmp_path):
    mine = _users_fmu(tmp_path / "fmus")
    before = mine.read_bytes()
    for argv in (["run", *SHORT, "--out", str(tmp_path / "r")], ["sweep", *SHORT_SWEEP, "--out", str(tmp_path / "s")],
                 ["export-ssp", "--out", str(tmp_path / "a.ssp")], ["build", "--out", str(tmp_path / "fmus")]):
        if argv[0] != "build":
            argv = [*argv, "--fmu-dir", str(tmp_path / "fmus")]
        status, out, err = command(argv, capsys)
        assert status == 3, (argv, err)
        assert "was not built by arnn-cosim" in err and "ManipulatorPlant.fmu" in err
        assert mine.read_bytes() == before
        assert "building the FMUs" not in out


def test_an_fmu_that_changed_since_it_was_built_is_kept_aside_and_rebuilt(paper_fmus, capsys, tmp_path):
    fmu_dir = tmp_path / "fmus"
    fmu_dir.mkdir()
    for path in paper_fmus.values():
        shutil.copy(path, fmu_dir / path.name)
        shutil.copy(path.with_name(f".{path.name}.sha256"), fmu_dir / f".{path.name}.sha256")
    arnn = fmu_dir / "ARNNController.fmu"
    changed = arnn.read_bytes() + b"appended by someone"
    arnn.write_bytes(changed)
    status, out, err = command(["run", *SHORT, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "r")], capsys)
    assert status == 0, err
    (aside,) = fmu_dir.glob("ARNNController.fmu.changed-*")
    assert aside.read_bytes() == changed and "it is kept as" in out
    from cosim.commands.fmu_folder import built_here

    assert built_here(arnn) is True  # built again, with its record


def test_the_build_record_is_where_the_fmu_folder_check_reads_it(paper_fmus):
    from cosim.commands.fmu_folder import build_record, built_here

    for path in paper_fmus.values():
        assert build_record(path).is_file() and built_here(path) is True


def test_export_ssp_never_overwrites_the_fmu_it_packages_nor_a_foreign_file(paper_fmus, fmu_cache, capsys, tmp_path):
    plant = fmu_cache / "ManipulatorPlant.fmu"
    before = plant.read_bytes()
    status, _, err = command(["export-ssp", "--fmu-dir", str(fmu_cache), "--out", str(plant)], capsys)
    assert status == 3 and "ends in .ssp" in err and plant.read_bytes() == before
    status, _, err = command(["export-ssp", "--fmu-dir", str(fmu_cache), "--out", str(fmu_cache / "a.ssp")], capsys)
    assert status == 3 and "FMU folder" in err
    foreign = tmp_path / "system.ssp"
    foreign.write_bytes(b"someone else's SSP")
    status, _, err = command(["export-ssp", "--fmu-dir", str(fmu_cache), "--out", str(foreign)], capsys)
    assert status == 3 and "did not write it" in err and foreign.read_bytes() == b"someone else's SSP"
    ours = tmp_path / "ours.ssp"
    for _ in range(2):  # its own file it replaces
        status, out, err = command(["export-ssp", "--fmu-dir", str(fmu_cache), "--out", str(ours)], capsys)
        assert status == 0, err
    status, _, err = command(["export-ssp", "--fmu-dir", str(fmu_cache), "--out", str(foreign), "--force"], capsys)
    assert status == 0 and foreign.read_bytes() != b"someone else's SSP"


def test_the_fmu_folder_cannot_be_a_results_folder(paper_fmus, fmu_cache, capsys, tmp_path):
    status, _, _ = command(["run", *SHORT, "--fmu-dir", str(fmu_cache), "--out", str(tmp_path / "r")], capsys)
    assert status == 0
    before = snapshot(tmp_path / "r")
    status, _, err = command(["export-ssp", "--fmu-dir", str(tmp_path / "r"), "--out", str(tmp_path / "a.ssp")],
                             capsys)
    assert status == 3 and "holds the results of 'arnn-cosim run'" in err
    assert snapshot(tmp_path / "r") == before
