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
