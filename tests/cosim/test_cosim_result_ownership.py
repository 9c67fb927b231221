"""The proof of which files arnn-cosim wrote (cosim.results.ownership), the lock, and where results may go.

Unit tests of the pieces :class:`cosim.results.output.OutputFolder` is made of; the commands'
behaviour on real folders is in ``test_cosim_result_folders.py``.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.errors import OutputError
from cosim.results import ownership
from cosim.results.atomic import atomic_write_text
from cosim.results.lock import LOCK_NAME, FolderLock, parse, process_start
from cosim.results.output import OutputFolder, survey
from cosim.results.placement import SOURCE_FOLDERS, check_placement, source_root


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_file_written_in_an_open_folder_is_proven_and_nothing_else_is(tmp_path):
    with OutputFolder(tmp_path, "run", log=lambda *a, **k: None) as folder:
        atomic_write_text(tmp_path / "runs" / "a.json", "{}\n")
        folder.commit({"runs/a.json": tmp_path / "runs" / "a.json"})
    (tmp_path / "notes.txt").write_text("mine")
    journal = ownership.read(tmp_path)
    assert journal.valid and journal.command == "run"
    assert set(journal.files) == {"runs/a.json", "manifest.json"}
    assert journal.files["runs/a.json"] == (3, _sha(tmp_path / "runs" / "a.json"))
    ours, foreign = survey(tmp_path, journal)
    assert ours == ["manifest.json", "runs/a.json"] and foreign == ["notes.txt"]


def test_a_file_changed_after_it_was_written_is_no_longer_proven(tmp_path):
    with OutputFolder(tmp_path, "run", log=lambda *a, **k: None):
        atomic_write_text(tmp_path / "metrics.txt", "figures\n")
    (tmp_path / "metrics.txt").write_text("figures\nmy remark\n")
    assert survey(tmp_path, ownership.read(tmp_path)) == ([], ["metrics.txt"])


def test_a_forged_journal_proves_nothing(tmp_path):
    """Lines with the right sizes and checksums but no valid HMAC: the journal is not this user's."""
    (tmp_path / "notes.txt").write_text("mine")
    size, digest = 4, _sha(tmp_path / "notes.txt")
    (tmp_path / ownership.JOURNAL_NAME).write_text(
        f"arnn-cosim-journal-1 {'0' * 64} run\nF {'1' * 64} {size} {digest} notes.txt\n")
    journal = ownership.read(tmp_path)
    assert not journal.valid and not journal.owns(tmp_path, "notes.txt")


def test_a_journal_signed_with_another_key_proves_nothing(tmp_path, monkeypatch):
    with OutputFolder(tmp_path, "run", log=lambda *a, **k: None):
        atomic_write_text(tmp_path / "a.txt", "x\n")
    assert ownership.read(tmp_path).owns(tmp_path, "a.txt")
    monkeypatch.setenv("ARNN_COSIM_STATE_DIR", str(tmp_path.parent / "another-user"))
    assert not ownership.read(tmp_path).valid


def test_a_torn_last_line_is_ignored_and_the_rest_still_proves(tmp_path):
    with OutputFolder(tmp_path, "run", log=lambda *a, **k: None):
        atomic_write_text(tmp_path / "a.txt", "x\n")
    with open(tmp_path / ownership.JOURNAL_NAME, "a") as f:
        f.write("F abc 12")  # a crash in the middle of a line
    journal = ownership.read(tmp_path)
    assert journal.valid and journal.owns(tmp_path, "a.txt")


def test_the_key_is_private_and_stable(tmp_path, monkeypatch):
    monkeypatch.setenv("ARNN_COSIM_STATE_DIR", str(tmp_path / "state"))
    k = ownership.key()
    assert ownership.key() == k and len(k) == 32
    assert (tmp_path / "state" / ownership.KEY_NAME).stat().st_mode & 0o777 == 0o600
    (tmp_path / "state" / ownership.KEY_NAME).write_text("not a key")
    with pytest.raises(OutputError, match="is not an arnn-cosim key"):
        ownership.key()


def test_an_unwritable_state_folder_is_an_output_error_that_says_what_to_do(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("ARNN_COSIM_STATE_DIR", str(blocker / "state"))
    with pytest.raises(OutputError, match="set ARNN_COSIM_STATE_DIR to a writable folder"):
        ownership.key()


def test_a_single_file_claim(tmp_path):
    ssp = tmp_path / "a.ssp"
    assert ownership.may_replace(ssp)
    ssp.write_bytes(b"user's file")
    assert not ownership.may_replace(ssp)
    ownership.claim_file(ssp, "export-ssp")
    assert ownership.may_replace(ssp)
    ssp.write_bytes(b"changed since")
    assert not ownership.may_replace(ssp)


# --- the lock -----------------------------------------------------------------------------------

def test_a_lock_names_its_command_process_and_start_time(tmp_path):
    lock = FolderLock(tmp_path, "sweep")
    lock.acquire()
    try:
        doc = json.loads((tmp_path / LOCK_NAME).read_text())
        assert doc["tool"] == "arnn-cosim" and doc["command"] == "sweep" and doc["pid"] == os.getpid()
        assert doc["started"] == process_start(os.getpid()) is not None
    finally:
        lock.release()
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_live_process_that_is_not_arnn_cosim_does_not_hold_a_lock(tmp_path):
    notes = []
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / LOCK_NAME).write_text(f"{other.pid} run\n")  # an older arnn-cosim's form
        lock = FolderLock(tmp_path, "run", notes.append)
        lock.acquire()
        lock.release()
    finally:
        other.kill()
        other.wait()
    assert "which no longer runs; taking it over" in notes[0]


def test_a_reused_process_id_does_not_hold_a_lock(tmp_path):
    """pid 1 is alive, but it is not the process that took the lock (its start time differs)."""
    notes = []
    (tmp_path / LOCK_NAME).write_text(json.dumps({"tool": "arnn-cosim", "command": "run", "pid": 1,
                                                  "started": "-1", "host": os.uname().nodename}))
    lock = FolderLock(tmp_path, "run", notes.append)
    lock.acquire()
    lock.release()
    assert "arnn-cosim run (process 1), which no longer runs" in notes[0]


def test_a_running_arnn_cosim_holds_its_lock_and_is_named(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom cosim.results.output import OutputFolder\n"
         f"with OutputFolder({str(tmp_path)!r}, 'sweep', log=lambda *a, **k: None):\n"
         "    print('ready', flush=True)\n    time.sleep(60)\n"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(OutputError, match=rf"in use by arnn-cosim sweep \(process {holder.pid}\)"):
            FolderLock(tmp_path, "run").acquire()
    finally:
        holder.kill()
        holder.wait()


def test_a_file_in_the_locks_place_that_is_no_lock_is_kept(tmp_path):
    (tmp_path / LOCK_NAME).write_text("my shopping list")
    with pytest.raises(OutputError, match="is not an arnn-cosim lock"):
        FolderLock(tmp_path, "run").acquire()
    assert (tmp_path / LOCK_NAME).read_text() == "my shopping list"


def test_lock_texts():
    assert parse("12 run").pid == 12 and parse("12 run").started is None
    assert parse("hello") is None and parse('{"tool": "other", "pid": 3}') is None


# --- where results may go -------------------------------------------------------------------------

def test_results_are_refused_inside_a_python_package_or_git(tmp_path):
    pkg = tmp_path / "mypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    with pytest.raises(OutputError, match="inside the Python package"):
        check_placement(pkg / "results")
    with pytest.raises(OutputError, match="inside the git folder"):
        check_placement(tmp_path / "repo" / ".git" / "results")
    assert check_placement(tmp_path / "results") == (tmp_path / "results").resolve()


def test_results_are_refused_in_the_fmu_folder_or_around_it(tmp_path):
    with pytest.raises(OutputError, match="is the FMU folder"):
        check_placement(tmp_path / "fmus", tmp_path / "fmus")
    with pytest.raises(OutputError, match="inside the FMU folder"):
        check_placement(tmp_path / "fmus" / "r", tmp_path / "fmus")
    with pytest.raises(OutputError, match="holds the FMU folder"):
        check_placement(tmp_path, tmp_path / "fmus")


@pytest.mark.skipif(source_root() is None, reason="runs from an installed package, not a source tree")
def test_results_are_refused_among_the_projects_sources():
    root = source_root()
    for bad, why in ((root, "is the project's source tree"), (root.parent, "a folder holding the project's"),
                     (root / "plant", "inside the Python package"), (root / "docs" / "r", "source folder"),
                     (root / "tests" / "r", "source folder")):
        with pytest.raises(OutputError, match=why):
            check_placement(bad)
    for good in (root / "results", root / "results" / "sweep", root / "build" / "mine", root / "my-results"):
        check_placement(good)


@pytest.mark.skipif(source_root() is None or not (Path(__file__).parents[2] / ".git").exists(),
                    reason="needs the git checkout")
def test_the_source_folders_are_every_tracked_top_level_folder():
    root = source_root()
    tracked = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True, check=True).stdout
    tops = {line.split("/")[0] for line in tracked.splitlines() if "/" in line}
    assert tops <= set(SOURCE_FOLDERS), sorted(tops - set(SOURCE_FOLDERS))


def test_results_inside_the_files_of_another_results_folder_are_refused(tmp_path):
    with OutputFolder(tmp_path / "results", "run", log=lambda *a, **k: None):
        atomic_write_text(tmp_path / "results" / "runs" / "a.json", "{}\n")
    with pytest.raises(OutputError, match=r"inside the results of 'arnn-cosim run'.*runs/a\.json"):
        check_placement(tmp_path / "results" / "runs")
    check_placement(tmp_path / "results" / "sweep")  # a results folder of its own inside: fine
