"""What ``arnn-cosim sweep`` prints fits the terminal it prints to; ``--wide`` prints the summary file's table."""

from __future__ import annotations

from pathlib import Path

from cosim.commands import cli

ARGS = ["--controllers", "pd", "arnn", "--h", "2e-3", "1e-3", "5e-4", "--t-stop", "0.2", "--boundary-t-stop", "0.2",
        "--rtol", "0.2", "--workers", "1", "--no-figures", "--no-cache", "--no-progress"]


def _sweep(paper_fmus, out: Path, capsys, monkeypatch, *extra):
    monkeypatch.setenv("COLUMNS", "100")
    fmu_dir = Path(paper_fmus["ManipulatorPlant"]).parent
    status = cli.main(["sweep", *ARGS, "--fmu-dir", str(fmu_dir), "--out", str(out), *extra])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_every_line_of_a_sweep_fits_in_100_columns(paper_fmus, capsys, monkeypatch, tmp_path):
    out = tmp_path / "a_study_folder_with_a_long_name_so_that_the_list_of_written_files_wraps"
    status, stdout, stderr = _sweep(paper_fmus, out, capsys, monkeypatch)
    assert status == 0, stderr
    too_long = [line for line in [*stdout.splitlines(), *stderr.splitlines()] if len(line) > 100]
    assert not too_long, "\n".join(too_long)
    assert "PD / nominal / gauss-seidel" in stdout and "guaranteed stable h [s]: 0.000917 .. 0.001" in stdout
    # the file keeps one line per group, whatever the terminal
    assert max(len(line) for line in (out / "summary.txt").read_text().splitlines()) > 100


def test_wide_prints_the_summary_file(paper_fmus, capsys, monkeypatch, tmp_path):
    status, stdout, _ = _sweep(paper_fmus, tmp_path / "s", capsys, monkeypatch, "--wide")
    assert status == 0
    assert (tmp_path / "s" / "summary.txt").read_text().strip() in stdout
