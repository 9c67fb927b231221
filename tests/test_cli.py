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
