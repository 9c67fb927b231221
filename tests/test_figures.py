"""Every figure the README and the documentation quote is the one a command or benchmark wrote.

The records (``docs/_data/*.json``, written by ``docs/_ext/figures.py``: the command, its
commit, machine and whole output) are the only source: the documentation takes its figures from
them as substitutions, and the README marks each figure it quotes with the record it comes from.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

import figures  # noqa: E402

README = ROOT / "README.md"
SUBS = figures.substitutions()
#: Numbers of the README's performance section that are settings, not results: the step, a
#: model size, the baseline commit, a run length, a recorded setting.
SETTINGS = [r"h = 1e-5 s", r"n = 6", r"5d66484", r"of\s+2 s", r"integrator = 1"]


def _section(text: str, title: str) -> str:
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def test_every_figure_the_readme_quotes_is_its_records():
    bad = figures.stale_quotes(README.read_text(encoding="utf-8"), SUBS)
    assert not bad, "README.md quotes figures its records do not hold (refresh the record, then run " \
                    "`.venv/bin/python docs/_ext/figures.py readme --update`):\n" + "\n".join(bad)


def test_the_readme_quotes_figures_at_all():
    assert len(figures.quoted(README.read_text(encoding="utf-8"))) >= 10


def test_no_figure_in_the_readmes_performance_section_is_typed_by_hand():
    text = _section(README.read_text(encoding="utf-8"), "Performance")
    text = figures.QUOTED.sub("", text)
    text = re.sub(r"`[^`]*`", "", text)
    for pattern in SETTINGS:
        text = re.sub(pattern, "", text)
    stray = re.findall(r"[^\s|]*\d[^\s|]*", text)
    assert not stray, f"numbers in the README's performance section without a record: {stray}"


def test_a_stale_or_unknown_quote_is_found():
    subs = {"bench": {"x": "1.50"}}
    assert figures.stale_quotes("it took 1.50<!-- fig: bench.x --> s", subs) == []
    assert figures.stale_quotes("it took 1.40<!-- fig: bench.x --> s", subs) == [
        "line 1: 1.40 quotes bench.x, which is 1.50"]
    assert "which no record holds" in figures.stale_quotes("1<!-- fig: other.y -->", subs)[0]
    assert figures.update_quotes("a 1.40<!-- fig: bench.x --> b", subs) == "a 1.50<!-- fig: bench.x --> b"


PAGES = sorted(p for p in (ROOT / "docs").rglob("*.md") if not p.relative_to(ROOT / "docs").parts[0].startswith("_"))


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT / "docs")) for p in PAGES])
def test_every_substitution_a_page_uses_exists(page):
    text = page.read_text(encoding="utf-8")
    for m in re.finditer(r"\{\{\s*([A-Za-z0-9_]+)\.([A-Za-z0-9_]+)\s*\}\}", text):
        assert m.group(1) in SUBS and m.group(2) in SUBS[m.group(1)], f"{page.name}: {m.group(0)} has no record"
    for m in re.finditer(r"```\{record-text\}\s+(\S+)\s+(\S+)", text):
        figures.record_text(m.group(1), m.group(2))  # raises KeyError for a missing one


def test_the_performance_page_types_no_measured_figure():
    """A time, a size or a ratio on the performance page comes from a substitution."""
    text = (ROOT / "docs" / "performance.md").read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"\{\{[^}]*\}\}", "", text)
    text = re.sub(r"`[^`]*`", "", text)
    for pattern in (r"h = [0-9.e-]+ s", r"t_stop = [0-9]+ s", r"[0-9]+ s runs", r"10 s run", r"n = [0-9.]+( and [0-9]+)?"):
        text = re.sub(pattern, "", text)
    measured = re.findall(r"\b[0-9][0-9.,]*\s*(?:us|ms|MB|GB|GiB|%)\b|\b[0-9]+\.[0-9]+\s*s\b", text)
    assert not measured, f"figures typed by hand on the performance page: {measured}"


@pytest.mark.parametrize("name", sorted(figures.load_records()))
def test_every_record_says_where_it_comes_from_and_holds_what_it_printed(name):
    rec = figures.load_records()[name]
    assert rec["format"] == figures.FORMAT and rec["commit"] and rec["date"] and rec["machine"]["cores"]
    if "output" in rec:  # a command's output: its figures are in it, as printed
        assert rec["output"].strip(), f"record {name} holds no output"
        for key, text in rec["figures"].items():
            assert text in rec["output"], f"record {name}: {key} = {text} is not in the output it recorded"
        script = next((w for w in rec["command"] if w.endswith(".py") or w.endswith("arnn-cosim")), None)
        assert script and (ROOT / script).exists(), f"record {name}: {rec['command']} names no file of the project"
    else:  # files a command wrote into a results folder
        assert rec["files"], f"record {name} holds no files"


def test_the_counts_are_the_codes():
    from cosim import registry
    from cosim.experiments.scenarios import SCENARIOS

    counts = SUBS["counts"]
    assert counts["fmus"] == str(len(registry.MODELS)) and counts["scenarios"] == str(len(SCENARIOS))
    assert counts["baselines"] == "3" and counts["baselines_word"] == "three"  # RBFNN, backstepping, PD


def test_no_page_of_the_project_counts_the_fmus_by_hand():
    words = r"(?:two|three|four|five|six|seven|eight|nine|ten|[0-9]+)"
    for page in [README, *PAGES]:
        if page.name in ("other-tools.md", "runtime.md"):
            continue  # pages of the FMU runtime's own documentation
        text = page.read_text(encoding="utf-8")
        # not a version number's last digit ("FMI 2.0 and 3.0 FMUs")
        assert not re.search(rf"(?<![0-9.])\b{words} FMUs\b", text), f"{page.name} types a count of FMUs"
