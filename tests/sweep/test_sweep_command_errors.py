"""``arnn-cosim sweep`` misused as a new user would: one line, exit 2 or 3, nothing run; intact caches."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cosim.commands.cli import main
from cosim.studies.plan import Recording
from cosim.studies.sweep import run_sweep

from tests.sweep.conftest import PAPER_CACHE

SMALL = ["--controllers", "pd", "--h", "1e-3", "--t-stop", "0.1", "--no-bisect", "--workers", "1",
         "--no-progress", "--no-figures", "--fmu-dir", str(PAPER_CACHE)]


@pytest.mark.parametrize("argv, message", [
    (["--t-stop=0"], "argument --t-stop"),
    (["--t-stop", "nan"], "argument --t-stop"),
    (["--rtol", "0"], "the relative bracket width must be a finite number > 0 and < 1"),
    (["--rtol", "1"], "and < 1"),
    (["--e-tol", "nan"], "the tracking-error tolerance (rad) must be a finite number > 0"),
    (["--workers", "0"], "must be >= 1"),
    (["--payload=-1"], "a payload mass (kg) must be a finite number >= 0"),
    (["--h", "1e-3", "0"], "argument --h"),
    (["--log-range", "1e-3", "1e-4", "1"], "COUNT '1' must be >= 2"),
])
def test_bad_values_are_refused_where_parsed(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", *argv, "--out", str(tmp_path / "s")])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("vary, message", [
    (["controller.L_2", "40"], "PDController has no parameter 'L_2'; did you mean 'L2'"),
    (["controller.k_M", "10"], "PDController has no parameter 'k_M'"),
    (["controller.L2", "40,60"], "has 3 entries (L2[1]..L2[3]); give 1 value (every entry) or 3, not 2"),
    (["controller.L1", "0"], "'L1[1]' = 0.0 is out of range: it must be > 0"),
    (["arnn.k_M", "10"], "no selected run uses 'arnn'"),
])
def test_bad_variation_is_one_line_before_any_run(vary, message, capsys, tmp_path):
    status = main(["sweep", *SMALL, "--vary", *vary, "--out", str(tmp_path / "s")])
    captured = capsys.readouterr()
    assert status == 2 and message in captured.err and len(captured.err.strip().splitlines()) == 1
    assert "building the FMUs" not in captured.out and not (tmp_path / "s").exists()


def test_variation_names_are_the_fmus_own():
    """``eta_P`` is per joint and ``k_M`` a scalar in the FMUs: the axes say so, from the specs."""
    from cosim.commands.sweep import variation_axes
    from cosim.studies.sweep import default_loops

    loops = default_loops()
    axes, notes = variation_axes([["controller.eta_P", "0.1"], ["arnn.k_M", "10"]], loops)
    (_, eta), = axes["controller.eta_P"]
    assert eta["controller"] == {"eta_P[1]": 0.1, "eta_P[2]": 0.1, "eta_P[3]": 0.1}
    (_, km), = axes["arnn.k_M"]
    assert km["controller"] == {"k_M": 10.0}
    assert any("eta_P" in n and "PDController" in n for n in notes)  # announced, not silent


def test_unwritable_output_is_refused_before_any_run(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    status = main(["sweep", *SMALL, "--out", str(blocker / "sweep")])
    captured = capsys.readouterr()
    assert status == 3 and "is a file" in captured.err and "building the FMUs" not in captured.out


def test_unreachable_scheduler_is_an_environment_error(monkeypatch, paper_fmus, capsys, tmp_path):
    from cosim.studies import runner

    monkeypatch.setattr(runner, "SCHEDULER_TIMEOUT", 2.0)
    status = main(["sweep", *SMALL, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert status == 3 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
    assert "Traceback" not in err


def test_tables_hold_no_nan(paper_fmus, capsys, tmp_path):
    out = tmp_path / "s"
    assert main(["sweep", *SMALL, "--e-tol", "0.05", "--out", str(out)]) == 0
    text = (out / "table.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    assert rows and not any(v.lower() in ("nan", "inf", "-inf") for r in rows for v in r.values())

    def refuse(name):
        raise ValueError(name)

    json.loads((out / "table.json").read_text(), parse_constant=refuse)
    for entry in (out / "cache").glob("*.json"):
        json.loads(entry.read_text(), parse_constant=refuse)


def _pd_loop():
    from cosim.studies.sweep import default_loops

    return next(lp for lp in default_loops() if lp.controller == "PDController")


@pytest.mark.parametrize("damage", ["truncate-npz", "alter-json", "swap-npz"])
def test_damaged_cache_entries_are_run_again(paper_fmus, tmp_path, damage):
    cache = tmp_path / "cache"
    kw = dict(steps=[1e-3, 5e-4], t_stop=0.1, bisect=False, predict=False, workers=1, cache_dir=cache,
              recording=Recording(sample=1e-3), schemes=("gauss-seidel",))
    first = run_sweep([_pd_loop()], paper_fmus, **kw)
    k0, k1 = (r.key for r in first.rows)
    if damage == "truncate-npz":
        z = cache / f"{k0}.npz"
        z.write_bytes(z.read_bytes()[:40])
    elif damage == "alter-json":
        j = cache / f"{k0}.json"
        entry = json.loads(j.read_text())
        entry["row"]["e_successive"] = 123.0  # still valid JSON, but not what was computed
        j.write_text(json.dumps(entry))
    else:
        (cache / f"{k0}.npz").write_bytes((cache / f"{k1}.npz").read_bytes())
    again = run_sweep([_pd_loop()], paper_fmus, **kw)
    assert (again.n_run, again.n_cached) == (1, 1)
    strip = lambda s: [{k: v for k, v in r.items() if k not in ("wall_s", "cached")} for r in s.to_json()["rows"]]
    assert strip(again) == strip(first)
