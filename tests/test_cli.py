"""The ``arnn-cosim`` dispatcher: every registered subcommand resolves and configures."""

from __future__ import annotations

import argparse
import importlib

import pytest

from cosim.commands import cli


@pytest.mark.parametrize("name", sorted(cli.SUBCOMMANDS))
def test_subcommand_module_exposes_configure_and_main(name):
    module = importlib.import_module(cli.SUBCOMMANDS[name][0])
    parser = argparse.ArgumentParser(prog=f"arnn-cosim {name}")
    module.configure(parser)
    assert callable(module.main)
    assert parser.format_help().startswith(f"usage: arnn-cosim {name}")


def test_no_subcommand_is_an_error_with_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([])
    assert exc.value.code == 2
    assert "COMMAND" in capsys.readouterr().err


def test_unknown_subcommand_names_the_choices(capsys):
    with pytest.raises(SystemExit):
        cli.main(["frobnicate"])
    err = capsys.readouterr().err
    assert "frobnicate" in err and "verify" in err


def test_version_is_the_one_in_pyproject(capsys):
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    declared = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"arnn-cosim {declared}"


def test_license_and_citation_files():
    """An SPDX license string with its LICENSE file; CITATION.cff names the software and the paper,
    and carries no second version number (the one version is pyproject's)."""
    import tomllib
    from pathlib import Path

    import yaml

    root = Path(__file__).resolve().parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (root / "LICENSE").read_text().startswith("MIT License")
    cff = yaml.safe_load((root / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and "version" not in cff
    (paper,) = cff["references"]
    assert paper["year"] == 2022 and paper["authors"][0]["family-names"] == "Yen"
