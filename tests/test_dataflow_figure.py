"""The architecture page's data-flow figure is the one docs/_ext/dataflow.py draws from the source."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

import dataflow  # noqa: E402


def test_the_figure_is_current():
    drawn = dataflow.svg(dataflow.import_graph())
    assert dataflow.TARGET.read_text() == drawn, \
        "docs/_static/dataflow.svg is out of date: run python docs/_ext/dataflow.py and commit it"


def test_the_reduction_keeps_every_import_reachable():
    """Every import of the source is an arrow of the figure or follows from a path of arrows."""
    graph = dataflow.import_graph()
    kept = dataflow.reduced(graph)
    for b, deps in graph.items():
        reach = dataflow._reachable(kept, b)
        assert deps <= reach, f"{b}: imports {sorted(deps - reach)} the figure does not show"


def test_the_graph_follows_the_layout_rules():
    """The runtime and packager import none of the other packages; the commands sit on top."""
    graph = dataflow.import_graph()
    assert graph["fmu_src"] == set()
    assert "cosim.studies" in graph["cosim.commands"]
    assert not any("cosim.commands" in deps for deps in graph.values())


def test_a_function_local_import_counts(tmp_path):
    (tmp_path / "plant").mkdir()
    (tmp_path / "plant" / "m.py").write_text("def f():\n    import fmu_src.spec\n")
    for name in ("controller", "fmu_src", "cosim"):
        (tmp_path / name).mkdir()
    assert dataflow.import_graph(tmp_path) == {"plant": {"fmu_src"}}
