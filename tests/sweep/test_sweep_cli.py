"""``arnn-cosim sweep`` end to end on a small study, and its usage errors."""

from __future__ import annotations

import csv
import json

from cosim.commands.cli import main

from tests.sweep.conftest import PAPER_CACHE


def test_cli_small_study_writes_table_summary_and_figures(paper_fmus, tmp_path, capsys):
    out = tmp_path / "sweep"
    status = main(["sweep", "--controllers", "pd", "--h", "2e-3", "1e-3", "5e-4", "2.5e-4", "--t-stop", "0.4",
                   "--rtol", "0.2", "--density", "2", "--workers", "1", "--out", str(out), "--fmu-dir",
                   str(PAPER_CACHE), "--no-progress"])
    text = capsys.readouterr().out
    assert status == 0, text
    rows = list(csv.DictReader((out / "table.csv").open()))
    grid = [r for r in rows if r["phase"] == "grid"]
    assert len(grid) == 8 and {r["scheme"] for r in grid} == {"gauss-seidel", "jacobi"}
    assert any(r["phase"] == "bisection" for r in rows) and any(r["phase"] == "dense" for r in rows)
    assert {"failed", "error_after", "torque_ratio", "time_at_limit", "envelope_growth"} <= set(rows[0])
    table = json.loads((out / "table.json").read_text())
    assert len(table["rows"]) == len(rows) and len(table["groups"]) == 2
    summary = (out / "summary.txt").read_text()
    assert "guaranteed stable h" in summary and "stable set" in summary and summary.strip() in text
    for name in ("sweep_error_vs_h.png", "sweep_stability_map.png"):
        assert (out / "figures" / name).read_bytes()[:4] == b"\x89PNG"
    # the same command again reads every run from the cache
    assert main(["sweep", "--controllers", "pd", "--h", "2e-3", "1e-3", "5e-4", "2.5e-4", "--t-stop", "0.4",
                 "--rtol", "0.2", "--density", "2", "--workers", "1", "--out", str(out), "--fmu-dir",
                 str(PAPER_CACHE), "--no-progress", "--no-figures"]) == 0
    assert f"({0} run, {len(rows)} from the cache)" in capsys.readouterr().out


def test_cli_usage_errors_say_what_to_write(tmp_path, capsys):
    assert main(["sweep", "--vary", "controller.L2", "--out", str(tmp_path)]) == 2
    assert "give the values after the name" in capsys.readouterr().err
    assert main(["sweep", "--vary", "controller.L2=40", "60", "--out", str(tmp_path)]) == 2
    assert "write the name and its values apart" in capsys.readouterr().err
    assert main(["sweep", "--h-range", "1e-6", "1e-3", "--out", str(tmp_path)]) == 2
    assert "h_min <= h_max" in capsys.readouterr().err
