"""The documentation builds offline with warnings as errors, and every internal link resolves.

The build is the command the README gives, run in a temporary folder that links to this
checkout's ``docs/`` and virtual environment, so the HTML lands in that folder.  The examples
gallery runs during the build; its FMUs are taken from (and cached in) ``build/test-fmus/``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMU_CACHE = ROOT / "build" / "test-fmus"
#: The documentation command of README.md, run as written (tests/test_readme.py checks that the
#: README gives exactly this command).
DOCS_COMMAND = ".venv/bin/python -m sphinx -W --keep-going -b html docs build/docs"
BUILD_TIMEOUT = 900

pytestmark = pytest.mark.slow


class _Links(HTMLParser):
    """Every href/src of a page, and every id/name it defines."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.anchors: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if value is None:
                continue
            if key in ("href", "src"):
                self.links.append(value)
            elif key in ("id", "name"):
                self.anchors.add(value)


def _parse(path: Path) -> _Links:
    parser = _Links()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    return parser


def broken_links(html_root: Path) -> list[str]:
    """``page: link (why)`` for every internal href/src whose file or #anchor is missing."""
    pages: dict[Path, _Links] = {}

    def page(p: Path) -> _Links:
        if p not in pages:
            pages[p] = _parse(p)
        return pages[p]

    bad = []
    for html in sorted(html_root.rglob("*.html")):
        for link in page(html).links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith("//"):
                continue  # external (http, https, mailto, data, javascript)
            target = html if not parts.path else (html.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            where = f"{html.relative_to(html_root)}: {link}"
            if not target.exists():
                bad.append(f"{where} (no file {target})")
            elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in page(target).anchors:
                bad.append(f"{where} (no anchor #{parts.fragment} in {target.relative_to(html_root)})")
    return bad


@pytest.fixture(scope="module")
def html(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("docs")
    (work / "docs").symlink_to(ROOT / "docs")
    (work / ".venv").symlink_to(Path(sys.prefix))
    env = dict(os.environ, ARNN_COSIM_FMU_DIR=str(FMU_CACHE), MPLBACKEND="Agg")
    proc = subprocess.run(DOCS_COMMAND.split(), cwd=work, env=env, capture_output=True, text=True,
                          timeout=BUILD_TIMEOUT)
    assert proc.returncode == 0, f"documentation build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return work / "build" / "docs"


def test_every_internal_link_resolves(html):
    pages = list(html.rglob("*.html"))
    assert len(pages) > 50, "the build wrote suspiciously few pages"
    bad = broken_links(html)
    assert not bad, "\n".join(bad)


def test_the_front_page_leads_to_changing_a_gain_and_to_other_tools(html):
    links = {urlsplit(link).path for link in _parse(html / "index.html").links}
    assert "guide/change-parameters.html" in links
    assert "guide/other-tools.html" in links


def test_every_example_ran_and_the_guide_shows_its_code(html):
    examples = sorted(p.stem for p in (ROOT / "examples").glob("plot_*.py"))
    assert len(examples) >= 5
    for name in examples:
        page = (html / "auto_examples" / f"{name}.html").read_text(encoding="utf-8")
        assert "sphx-glr-script-out" in page or "sphx-glr-single-img" in page, f"{name} shows no output"
    guide = (html / "guide" / "change-parameters.html").read_text(encoding="utf-8")
    assert "controller.L2=40" in guide and "run_scenarios" in guide


def test_the_link_check_finds_a_broken_link_and_anchor(tmp_path):
    (tmp_path / "a.html").write_text('<a id="here" href="b.html#nowhere"></a><a href="#here"></a>'
                                     '<img src="missing.png"><a href="https://example.org/x"></a>')
    (tmp_path / "b.html").write_text('<p id="somewhere"></p>')
    bad = broken_links(tmp_path)
    assert len(bad) == 2
    assert any("#nowhere" in b for b in bad) and any("missing.png" in b for b in bad)


# --- every command and code block of the documentation runs ----------------------------------------

from test_readme import Block, blocks  # noqa: E402  (the README's block extraction, one parser for both)

DOCS = ROOT / "docs"
#: Documentation sources whose blocks are checked: every Markdown page of the project's own
#: (not the gallery Sphinx generates, not the data and the extension).
PAGES = sorted(p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0].startswith(("_", "auto_")))
#: Languages that are code; ``text`` blocks are output or layouts, ``{directive}`` blocks MyST's.
CODE = ("console", "python", "toml")


def _page_blocks(page: Path) -> list[Block]:
    return [b for b in blocks(page.read_text(encoding="utf-8")) if b.language in CODE]


def _cases():
    out = []
    for page in PAGES:
        for b in _page_blocks(page):
            out.append(pytest.param(page, b, id=f"{page.relative_to(DOCS)}:{b.line}"))
    return out


CASES = _cases()


@pytest.fixture(scope="module")
def docs_workdir(tmp_path_factory) -> Path:
    """A working folder as a user's checkout: the environment, the FMU cache as build/fmus, the
    packages, the docs (a block reads the guide's example URDF file), and the tests and
    pyproject.toml (a block runs part of the suite)."""
    work = tmp_path_factory.mktemp("docs-blocks")
    (work / ".venv").symlink_to(Path(sys.prefix))
    (work / "build").mkdir()
    FMU_CACHE.mkdir(parents=True, exist_ok=True)
    (work / "build" / "fmus").symlink_to(FMU_CACHE)
    for name in ("tests", "pyproject.toml", "plant", "controller", "cosim", "fmu_src", "docs"):
        (work / name).symlink_to(ROOT / name)
    return work


def _parse_only(command: str) -> None:
    """A command that is not run still has to parse: ``arnn-cosim`` options as its parser reads them."""
    import shlex

    from cosim.commands import cli

    words = shlex.split(command, comments=True)
    if words and words[0].endswith("arnn-cosim"):
        cli._parser(words[1] if len(words) > 1 else None).parse_args(words[1:])


@pytest.mark.parametrize("page, block", CASES)
def test_every_docs_block_runs(page, block, docs_workdir):
    where = f"{page.relative_to(ROOT)} line {block.line}"
    if block.not_run:
        for command in block.commands():
            _parse_only(command)
        pytest.skip(f"{where}: not run: {block.not_run}")
    env = dict(os.environ, MPLBACKEND="Agg")
    if block.language == "console":
        assert block.commands(), f"{where}: a console block without '$ ' lines"
        for command in block.commands():
            if command == DOCS_COMMAND:
                continue  # built by the html fixture above
            proc = subprocess.run(["bash", "-c", command], cwd=docs_workdir, env=env, capture_output=True,
                                  text=True, timeout=BUILD_TIMEOUT)
            assert proc.returncode == 0, (f"{where}: {command} failed ({proc.returncode}):\n"
                                          f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    elif block.language == "python":
        # the page's python blocks run in one interpreter, in order, up to this one (a block uses
        # what the ones before it defined)
        earlier = [b for b in _page_blocks(page) if b.language == "python" and b.line <= block.line]
        script = "ns = {}\n" + "".join(
            f"exec(compile({b.text!r}, {f'{page.name}:{b.line}'!r}, 'exec'), ns)\n" for b in earlier)
        proc = subprocess.run([sys.executable, "-c", script], cwd=docs_workdir, env=env, capture_output=True,
                              text=True, timeout=BUILD_TIMEOUT)
        assert proc.returncode == 0, f"{where} (python) failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    else:  # toml: the experiment file a page shows is one arnn-cosim reads, under the name its
        # first line gives ("# experiment.toml"), for the commands after it
        from cosim.experiments.experiment_file import load

        first = block.text.splitlines()[0] if block.text else ""
        name = first[1:].strip() if first.startswith("#") and first.strip().endswith(".toml") else \
            f"block-{block.line}.toml"
        path = docs_workdir / name
        path.write_text(block.text)
        load(path)


def test_the_blocks_are_found_and_the_not_run_ones_say_why():
    assert len(CASES) > 20
    reasons = [b.not_run for page in PAGES for b in _page_blocks(page) if b.not_run]
    assert all(len(r) > 20 for r in reasons), reasons
