"""A saved result set is complete and unaltered, or it is refused: manifests, umask, killed saves."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from cosim.errors import ResultFileError
from cosim.results.result import SimulationResult


def result(seed: int, rows: int = 11) -> SimulationResult:
    rng = np.random.default_rng(seed)
    t = np.arange(rows) * 0.1
    sig = {"plant.q[1]": rng.standard_normal(rows), "controller.tau[1]": rng.standard_normal(rows)}
    return SimulationResult(t, sig, {"plant.q[1]": "rad", "controller.tau[1]": "N.m"},
                            metadata={"h": 0.1, "seed": seed})


def same(a: SimulationResult, b: SimulationResult) -> bool:
    return (np.array_equal(a.time, b.time) and a.names == b.names
            and all(np.array_equal(a.signals[k], b.signals[k]) for k in a.names))


def test_a_save_interrupted_over_an_older_set_is_refused(tmp_path):
    """The new CSV beside the old npz and JSON (what a save stopped after its first file leaves)."""
    result(1).save(tmp_path, "run")
    old_npz, old_json = (tmp_path / "run.npz").read_bytes(), (tmp_path / "run.json").read_bytes()
    result(2).save(tmp_path, "run")
    (tmp_path / "run.npz").write_bytes(old_npz)
    (tmp_path / "run.json").write_bytes(old_json)
    with pytest.raises(ResultFileError, match="mixed or damaged"):
        SimulationResult.load(tmp_path, "run")


def test_no_manifest_is_an_incomplete_set(tmp_path):
    result(1).save(tmp_path, "run")
    (tmp_path / "run.manifest.json").unlink()
    with pytest.raises(ResultFileError, match="incomplete"):
        SimulationResult.load(tmp_path, "run")


@pytest.mark.parametrize("damage", ["truncate", "flip", "delete-csv"])
def test_damaged_files_are_refused(tmp_path, damage):
    result(1).save(tmp_path, "run")
    csv = tmp_path / "run.plant.csv"
    if damage == "truncate":
        csv.write_bytes(csv.read_bytes()[:-20])
    elif damage == "flip":
        b = bytearray((tmp_path / "run.npz").read_bytes())
        b[len(b) // 2] ^= 0x01
        (tmp_path / "run.npz").write_bytes(bytes(b))
    else:
        csv.unlink()
    with pytest.raises(ResultFileError, match="run it again"):
        SimulationResult.load(tmp_path, "run")


def test_round_trip_verifies(tmp_path):
    a = result(3)
    a.save(tmp_path, "run")
    assert same(SimulationResult.load(tmp_path, "run"), a)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_files_get_the_users_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        paths = result(1).save(tmp_path, "run")
    finally:
        os.umask(old)
    for p in paths.values():
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p.name


def test_strict_json(tmp_path):
    """No NaN or Infinity in the metadata: Python's json would write them, strict parsers refuse."""
    import json

    res = result(1)
    res.metadata["not_a_number"] = float("nan")
    with pytest.raises(ValueError):
        res.save(tmp_path, "run")


_WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from test_cosim_result_integrity import result
    a, b = result(1, {rows}), result(2, {rows})
    print("ready", flush=True)
    k = 0
    while True:
        (a if k % 2 == 0 else b).save({folder!r}, "run")
        k += 1
""")


@pytest.mark.slow
def test_sigkill_at_random_points_of_a_save_never_leaves_a_loadable_mixed_set(tmp_path):
    """50 seeded trials: a process saving two different results in turn is killed at a random
    moment; the folder then loads one of the two results exactly (checksums verified) or is refused."""
    rows = 4000
    a, b = result(1, rows), result(2, rows)
    rng = np.random.default_rng(20261218)
    outcomes = {"a": 0, "b": 0, "refused": 0}
    tests_dir = os.path.dirname(__file__)
    for trial in range(50):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        code = _WRITER.format(tests=tests_dir, rows=rows, folder=str(folder))
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "ready"
            time.sleep(rng.uniform(0.0, 0.5))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
        try:
            back = SimulationResult.load(folder, "run")
        except ResultFileError:
            outcomes["refused"] += 1
            continue
        assert same(back, a) or same(back, b), f"trial {trial}: a loadable set that is neither save"
        outcomes["a" if same(back, a) else "b"] += 1
    print(outcomes)
    # the kills landed both between saves (a set loads) and inside them (refused)
    assert outcomes["a"] + outcomes["b"] > 0 and outcomes["refused"] > 0, outcomes
