"""What ``arnn-cosim run`` prints fits the terminal it prints to; ``--wide`` keeps the one-line-per-row tables."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.commands import cli
from cosim.experiments.claims import Claim, format_claims
from cosim.experiments.metrics import JointMetrics, format_table
from cosim.experiments.text import terminal_width, wrap

#: The ARNN at ten times its stable step: the run diverges (a DIVERGED line with the FMU's
#: message, a table row flagged, a line on stderr); fig5's claims that need fig4 say so.
DIVERGING = ["--scenarios", "fig5", "--h", "1e-4", "--t-stop", "0.05", "--no-figures", "--no-progress"]


def _run(argv, capsys, monkeypatch, columns: str | None):
    if columns is None:
        monkeypatch.delenv("COLUMNS", raising=False)
    else:
        monkeypatch.setenv("COLUMNS", columns)
    status = cli.main(["run", *argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _long_label_rows() -> list[JointMetrics]:
    label = "backstepping (exact model), masses, friction +30 %"
    return [JointMetrics(label, j, 0.01, 0.002, 0.0101, float("nan"), 4.971e4, 35.2, 12.3, 4567.0, 2.0, 0.02,
                         "every step", True, 10.0, 5e-4) for j in (1, 2, 3)]


def test_every_line_of_a_run_fits_in_100_columns(paper_fmus, capsys, monkeypatch, tmp_path):
    fmu_dir = Path(paper_fmus["ManipulatorPlant"]).parent
    out = tmp_path / "a_results_folder_with_a_long_name_so_that_the_file_list_needs_wrapping"
    status, stdout, stderr = _run([*DIVERGING, "--fmu-dir", str(fmu_dir), "--out", str(out)], capsys,
                                  monkeypatch, "100")
    assert status == 1, stderr
    lines = [*stdout.splitlines(), *stderr.splitlines()]
    too_long = [line for line in lines if len(line) > 100]
    assert not too_long, "\n".join(too_long)
    assert "DIVERGED" in stdout and "joint 3" in stdout and "not evaluated".upper() in stdout
    assert any(line.startswith("diverged: arnn_dist") for line in stderr.splitlines())
    # the file keeps one line per run and joint, whatever the terminal
    assert max(len(line) for line in (out / "metrics.txt").read_text().splitlines()) > 100


def test_wide_prints_the_tables_of_the_files(paper_fmus, capsys, monkeypatch, tmp_path):
    fmu_dir = Path(paper_fmus["ManipulatorPlant"]).parent
    status, stdout, _ = _run([*DIVERGING, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "r"), "--wide"],
                             capsys, monkeypatch, "100")
    assert status == 1
    metrics = (tmp_path / "r" / "metrics.txt").read_text().strip()
    claims = (tmp_path / "r" / "claims.txt").read_text().strip()
    assert metrics in stdout and claims in stdout


def test_the_metric_table_fits_any_width_by_putting_the_joints_in_columns():
    rows = _long_label_rows()
    wide = format_table(rows)
    assert format_table(rows, width=len(wide.splitlines()[0])) == wide  # it fits: unchanged
    for width in (100, 80, 40):
        text = format_table(rows, width)
        assert max(len(line) for line in text.splitlines()) <= width, width
        assert text.count("4.971e+04") == 3  # every value once
    narrow = format_table(rows, 100).splitlines()
    assert narrow[0].startswith("backstepping (exact model), masses, friction +30 % (DIVERGED at t=0.0005 s)")
    assert narrow[1].split() == ["joint", "1", "joint", "2", "joint", "3"]
    assert narrow[2].split()[-3:] == ["0.01", "0.01", "0.01"] and "RMS e [rad]" in narrow[2]


def test_claims_wrap_their_prose_and_keep_their_values():
    claim = Claim("the ARNN's control force is smoother, with smaller oscillation",
                  "TV(tau)/s and peak |tau| after the transient (every step), ARNN <= RBFNN",
                  {"RBFNN [3], a label longer than the column of labels": [1.5e4, 2.0, float("nan")]},
                  [True, False, False], "partly", "holds on joints 1 of 3")
    text = format_claims([claim], width=60)
    assert max(len(line) for line in text.splitlines()) <= 60
    assert " ".join(text.split()).count("1.5e+04") == 1 and "PARTLY" in text
    assert format_claims([claim]) == format_claims([claim], width=None)
    assert max(len(line) for line in format_claims([claim]).splitlines()) > 60


def test_the_width_is_columns_else_the_terminal_else_none(monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    assert terminal_width() == 100
    monkeypatch.setenv("COLUMNS", "12")
    assert terminal_width() == 40  # the narrowest layout
    monkeypatch.delenv("COLUMNS")
    assert terminal_width() is None  # pytest's stdout is not a terminal: whole lines
    assert wrap("a b " * 40, None) == "a b " * 40


@pytest.mark.parametrize("width", [20, 45, 100])
def test_wrap_breaks_long_lines_only_and_indents_the_rest(width):
    text = "short\n  " + " ".join(f"word{i}" for i in range(40))
    lines = wrap(text, width).splitlines()
    assert lines[0] == "short" and all(len(line) <= width for line in lines)
    assert all(line.startswith("      ") for line in lines[2:])  # the line's indent plus four
    assert " ".join(" ".join(lines[1:]).split()) == " ".join(f"word{i}" for i in range(40))
