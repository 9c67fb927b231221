"""Every command and Python snippet of README.md is the executed one.

Each ```console block's ``$ `` lines and each ```python block run, in order, in one temporary
working folder that links to this checkout's virtual environment (``.venv``) and whose
``build/fmus`` is the test session's FMU cache, so the commands run exactly as written.  A block
preceded by ``<!-- not run: REASON -->`` is skipped; only the quick start may be, and the test
says so.  The documentation command is run by tests/test_docs.py.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FMU_CACHE = ROOT / "build" / "test-fmus"
QUICK_START = ["bash setup.sh", ".venv/bin/python -m pytest"]
#: Built and link-checked by tests/test_docs.py, which runs this very command.
DOCS_COMMAND = ".venv/bin/python -m sphinx -W --keep-going -b html docs build/docs"
TIMEOUT = 600

_FENCE = re.compile(r"^```(\w*)\s*$")
_NOT_RUN = re.compile(r"^<!--\s*not run:\s*(.+?)\s*-->\s*$")


@dataclass
class Block:
    language: str
    text: str
    line: int
    not_run: str | None

    def commands(self) -> list[str]:
        return [ln[2:].strip() for ln in self.text.splitlines() if ln.startswith("$ ")]


def blocks(text: str) -> list[Block]:
    """The fenced code blocks of a Markdown text, with the ``not run`` marker right before each."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if m and m.group(1):
            j = i + 1
            while not lines[j].startswith("```"):
                j += 1
            before = lines[i - 1] if i else ""
            marker = _NOT_RUN.match(before)
            out.append(Block(m.group(1), "\n".join(lines[i + 1:j]), i + 1, marker.group(1) if marker else None))
            i = j + 1
        else:
            i += 1
    return out


README_BLOCKS = [b for b in blocks(README.read_text(encoding="utf-8")) if b.language in ("console", "python")]


def test_only_the_quick_start_is_marked_not_run():
    marked = [b for b in README_BLOCKS if b.not_run]
    assert [c for b in marked for c in b.commands()] == QUICK_START
    assert all(b.language == "console" for b in marked)
    for b in README_BLOCKS:
        if b.language == "console":
            assert b.commands(), f"README.md line {b.line}: a console block without '$ ' lines"


def test_the_documentation_command_is_the_one_tests_build():
    commands = [c for b in README_BLOCKS for c in b.commands()]
    assert DOCS_COMMAND in commands
    assert f'DOCS_COMMAND = "{DOCS_COMMAND}"' in (ROOT / "tests" / "test_docs.py").read_text()


def test_the_marker_and_the_extraction_work():
    text = "x\n<!-- not run: because -->\n```console\n$ a b\nout\n```\n```python\nprint(1)\n```\n"
    found = blocks(text)
    assert [(b.language, b.not_run, b.commands()) for b in found] == [
        ("console", "because", ["a b"]), ("python", None, [])]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("readme")
    (work / ".venv").symlink_to(Path(sys.prefix))
    (work / "build").mkdir()
    FMU_CACHE.mkdir(parents=True, exist_ok=True)
    (work / "build" / "fmus").symlink_to(FMU_CACHE)
    return work


def _run(args, workdir: Path, what: str) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(args, cwd=workdir, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"{what} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"


RUN = [b for b in README_BLOCKS if not b.not_run]


@pytest.mark.slow
@pytest.mark.parametrize("block", RUN, ids=[f"line{b.line}" for b in RUN])
def test_readme_block_runs(block, workdir):
    # The blocks run in README order (parametrize keeps it): a later command may read what an
    # earlier one wrote (the experiment file of a run).
    if block.language == "python":
        _run([sys.executable, "-c", block.text], workdir, f"README.md line {block.line} (python)")
        return
    for command in block.commands():
        if command == DOCS_COMMAND:
            continue  # built and link-checked by tests/test_docs.py
        _run(shlex.split(command), workdir, f"README.md line {block.line}: {command}")
