"""The result type: saving (FMPy-compatible CSV, npz, metadata), loading, atomic writes."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from fmpy.util import read_csv

from cosim.results.atomic import atomic_open, atomic_write_text
from cosim.results.result import Divergence, SimulationResult


def make_result(rng, diverged: bool = False) -> SimulationResult:
    t = np.arange(11) * 0.1
    sig = {
        "plant.q[1]": rng.standard_normal(11),
        "plant.q[2]": rng.standard_normal(11),
        "controller.tau[1]": rng.standard_normal(11),
    }
    div = Divergence(1.1, 11, "plant", "q[1]", float("nan"), "non-finite", "state became non-finite") if diverged else None
    return SimulationResult(t, sig, {"plant.q[1]": "rad", "plant.q[2]": "rad", "controller.tau[1]": "N.m"},
                            divergence=div, metadata={"h": 0.1, "scheme": "gauss-seidel"})


def test_save_writes_fmpy_readable_csv_per_instance_and_round_trips(tmp_path, rng):
    res = make_result(rng)
    paths = res.save(tmp_path, "run")
    assert set(paths) == {"npz", "json", "csv:plant", "csv:controller", "manifest"}
    table = read_csv(paths["csv:plant"])
    assert table.dtype.names == ("time", "q[1]", "q[2]")
    header = paths["csv:plant"].read_text().splitlines()[0]
    assert header == '"time","q[1]","q[2]"'
    np.testing.assert_array_equal(table["q[1]"], res["plant.q[1]"])  # %.17g round-trips doubles
    np.testing.assert_array_equal(table["time"], res.time)
    back = SimulationResult.load(tmp_path, "run")
    assert back.names == res.names
    for k in res.names:
        np.testing.assert_array_equal(back[k], res[k])
    assert back.units["controller.tau[1]"] == "N.m"
    assert back.metadata["h"] == 0.1 and not back.diverged


def test_diverged_result_keeps_its_divergence_in_the_metadata(tmp_path, rng):
    res = make_result(rng, diverged=True)
    paths = res.save(tmp_path, "bad")
    meta = json.loads(paths["json"].read_text())
    assert meta["status"] == "diverged"
    assert meta["divergence"]["variable"] == "q[1]" and meta["divergence"]["value"] == "nan"
    assert "diverged at t = 1.1 s (step 11): plant.q[1] became nan" in meta["divergence"]["description"]
    back = SimulationResult.load(tmp_path, "bad")
    assert back.diverged and back.divergence.instance == "plant" and np.isnan(back.divergence.value)


def test_a_result_holding_nan_is_never_written(tmp_path, rng):
    res = make_result(rng)
    res.signals["plant.q[2]"][3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        res.save(tmp_path, "nan")
    assert list(tmp_path.iterdir()) == []


def test_signal_shapes_are_checked_and_unknown_names_listed(rng):
    with pytest.raises(ValueError, match="shape"):
        SimulationResult(np.arange(3.0), {"plant.q[1]": np.arange(4.0)})
    with pytest.raises(KeyError, match="qualified"):
        SimulationResult(np.arange(3.0), {"q[1]": np.arange(3.0)})
    res = make_result(rng)
    with pytest.raises(KeyError, match="recorded: plant.q"):
        res["plant.q[3]"]


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom):
        with atomic_open(target, "w") as f:
            f.write("half of the new cont")
            raise Boom
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["out.txt"]  # no temporary file left behind


def test_atomic_write_keeps_the_old_file_on_keyboard_interrupt(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(target, "w") as f:
            f.write("partial")
            raise KeyboardInterrupt
    assert target.read_text() == "old\n" and os.listdir(tmp_path) == ["out.txt"]
