"""Tests that need an optional system tool skip without it, and the skip says how to install it.

The tools: cmake (``fmpy compile``), valgrind (leak checks), mingw-w64 (the FMUs' win64 DLLs),
Wine (runs them) and fmi-sim (an FMI 3.0 importer).  ``.ci/run`` installs them; on a machine
without them the README's test command must pass with skips only.  That was checked by running
the suite with every one of them taken off ``PATH`` (a folder of links to everything else on
``PATH``, see the documentation's getting-started page); this test keeps the other half true
for every test file: a skip that names a missing tool carries the command that installs it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
#: Words that name an optional tool in a skip message.
TOOLS = ("cmake", "valgrind", "mingw", "wine", "fmi-sim")
#: An install command ("not installed" is not one).
INSTALL = re.compile(r"\b(apt-get|apt|cargo|pip|dnf|brew) install\b")


def _skips(tree: ast.AST):
    """``(line, message text, names used)`` of every ``pytest.skip(...)`` and ``skipif(..., reason=...)``."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        if name == "skip":
            parts = node.args[:1]
        elif name == "skipif":
            parts = [kw.value for kw in node.keywords if kw.arg == "reason"]
        else:
            continue
        texts, names = [], []
        for part in parts:
            for sub in ast.walk(part):
                if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
                    texts.append(sub.value)
                elif isinstance(sub, ast.Name):
                    names.append(sub.id)
        yield node.lineno, " ".join(texts), names


def test_an_install_command_is_told_from_a_mere_not_installed():
    assert INSTALL.search("valgrind not installed (apt-get install valgrind)")
    assert INSTALL.search("cargo install fmi-sim --version 0.7.0")
    assert not INSTALL.search("valgrind not installed: the leak test needs memcheck")


def test_the_scan_finds_the_skips_it_should_judge():
    code = ("import pytest\npytest.skip('valgrind not installed')\n"
            "pytest.mark.skipif(True, reason=f'no cmake: {HINT}')\n")
    found = list(_skips(ast.parse(code)))
    assert [(line, text) for line, text, _ in found] == [(2, "valgrind not installed"), (3, "no cmake: ")]
    assert found[1][2] == ["HINT"]


def test_every_skip_for_a_missing_tool_says_how_to_install_it():
    bad = []
    for path in sorted(TESTS.rglob("*.py")):
        if path == Path(__file__).resolve():
            continue
        for line, text, names in _skips(ast.parse(path.read_text(encoding="utf-8"))):
            lowered = text.lower()
            if not any(tool in lowered for tool in TOOLS):
                continue
            if INSTALL.search(lowered) or any("INSTALL" in n for n in names):
                continue  # an install command, or a constant holding one
            bad.append(f"{path.relative_to(TESTS.parent)}:{line}: {text!r}")
    assert not bad, "skips that name a tool but not how to install it:\n" + "\n".join(bad)
