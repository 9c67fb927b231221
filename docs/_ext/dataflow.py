"""The architecture page's data-flow figure, drawn from the code's own import graph.

Run ``python docs/_ext/dataflow.py`` to write ``docs/_static/dataflow.svg``;
``tests/test_dataflow_figure.py`` fails when the file is not what this script draws from the
current source.

The nodes are the four packages, with ``cosim`` split into its layers (``errors``, ``registry``,
``results``, ``master``, ``experiments``, ``studies``, ``commands``); ``cosim/__init__.py``, the
lazy public API that names every layer, is left out.  An arrow ``A -> B`` says that code of
``B`` imports ``A`` (at any depth: function-local imports count, as in the architecture rules),
so data and objects flow along the arrows, from the models through the packager and the master
to the commands.  Arrows implied by a longer path are left out (the transitive reduction), so
the figure shows the layering, not every import.  The columns are the longest import chain
below a node.  The SVG is written by hand (no graphviz), the same text for the same source.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from xml.sax.saxutils import escape

ROOT = Path(__file__).resolve().parents[2]
TARGET = ROOT / "docs" / "_static" / "dataflow.svg"
PACKAGES = ("plant", "controller", "fmu_src", "cosim")
#: The layers of ``cosim``, in their order (the architecture rules).
COSIM_LAYERS = ("errors", "registry", "results", "master", "experiments", "studies", "commands")

#: Box height, gaps between columns and rows, margin, lane spacing (px); a bold 14 px character's width.
BOX_H, GAP_X, GAP_Y, MARGIN, LANE, CHAR_W = 44, 56, 22, 20, 10, 9.5


def node_of(module: str) -> str | None:
    """The figure's node of a dotted module name (``cosim.master.plan`` -> ``cosim.master``)."""
    parts = module.split(".")
    if parts[0] not in PACKAGES:
        return None
    if parts[0] != "cosim":
        return parts[0]
    if len(parts) > 1 and parts[1] in COSIM_LAYERS:
        return f"cosim.{parts[1]}"
    return None


def _imports(path: Path) -> set[str]:
    """Every absolute import of the file, at any depth (``from a import b`` also names ``a.b``)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Node -> the nodes its code imports (itself excluded)."""
    graph: dict[str, set[str]] = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).with_suffix("")
            if rel.parts == ("cosim", "__init__"):
                continue  # the lazy public API names every layer
            here = node_of(".".join(rel.parts))
            if here is None:
                continue
            deps = graph.setdefault(here, set())
            deps |= {n for n in map(node_of, _imports(path)) if n is not None and n != here}
    return graph


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), list(graph[start])
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo += graph.get(n, ())
    return seen


def reduced(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The transitive reduction: ``B -> A`` kept only when no other import of ``B`` reaches ``A``."""
    return {b: {a for a in deps if not any(a in _reachable(graph, c) for c in deps - {a})}
            for b, deps in graph.items()}


def _levels(graph: dict[str, set[str]]) -> dict[str, int]:
    """The column of each node: the length of the longest import chain below it."""
    level: dict[str, int] = {}

    def depth(n: str, path: tuple[str, ...] = ()) -> int:
        if n in path:
            raise SystemExit(f"import cycle between the figure's nodes: {' -> '.join(path + (n,))}")
        if n not in level:
            level[n] = 1 + max((depth(d, path + (n,)) for d in graph.get(n, ())), default=-1)
        return level[n]

    for n in graph:
        depth(n)
    return level


def _order(n: str) -> tuple[int, int]:
    """Rows in the order of the packages and of cosim's layers."""
    head, _, tail = n.partition(".")
    return PACKAGES.index(head), COSIM_LAYERS.index(tail) if tail else -1


def svg(graph: dict[str, set[str]]) -> str:
    """The figure's SVG text.

    An arrow between neighbouring columns is a straight line; one that skips columns runs up
    the gap beside its source, along a lane above the boxes, and down the gap before its
    target, so it crosses no box."""
    edges = sorted(((a, b) for b in edges_of(graph) for a in reduced(graph)[b]),
                   key=lambda e: (_order(e[1]), _order(e[0])))
    level = _levels(graph)
    long = [e for e in edges if level[e[1]] - level[e[0]] > 1]
    columns = [sorted((n for n in graph if level[n] == k), key=_order) for k in range(max(level.values()) + 1)]
    width_of = [max(int(len(n) * CHAR_W) + 32 for n in col) for col in columns]
    x_of = [MARGIN + sum(width_of[:k]) + GAP_X * k for k in range(len(columns))]
    lanes = MARGIN + LANE * len(long)
    rows = max(len(c) for c in columns)
    height = lanes + GAP_Y + rows * (BOX_H + GAP_Y) + 2 * MARGIN
    box = {}
    for k, col in enumerate(columns):
        top = lanes + GAP_Y + (rows - len(col)) * (BOX_H + GAP_Y) / 2
        for i, n in enumerate(col):
            box[n] = (x_of[k], top + i * (BOX_H + GAP_Y), width_of[k])
    width = x_of[-1] + width_of[-1] + MARGIN
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height:.0f}" '
           f'viewBox="0 0 {width} {height:.0f}" font-family="sans-serif">',
           "<title>Data flow between the packages, from their imports</title>",
           '<defs><marker id="a" markerWidth="10" markerHeight="8" refX="9" refY="4" orient="auto">'
           '<path d="M0,0 L10,4 L0,8 z" fill="#444"/></marker></defs>',
           f'<rect width="{width}" height="{height:.0f}" fill="white"/>']
    for a, b in edges:
        xa, ya, wa = box[a]
        xb, yb, _ = box[b]
        x1, y1, x2, y2 = xa + wa, ya + BOX_H / 2, xb, yb + BOX_H / 2
        if (a, b) in long:
            lane = MARGIN + LANE * long.index((a, b))
            g = GAP_X / 2
            d = (f"M{x1:.0f},{y1:.0f} C{x1 + g:.0f},{y1:.0f} {x1 + g:.0f},{lane:.0f} {x1 + GAP_X:.0f},{lane:.0f} "
                 f"L{x2 - GAP_X:.0f},{lane:.0f} C{x2 - g:.0f},{lane:.0f} {x2 - g:.0f},{y2:.0f} {x2:.0f},{y2:.0f}")
        else:
            d = f"M{x1:.0f},{y1:.0f} L{x2:.0f},{y2:.0f}"
        out.append(f'<path d="{d}" fill="none" stroke="#444" stroke-width="1.2" marker-end="url(#a)"/>')
    for n in sorted(box, key=_order):
        x, y, w = box[n]
        out.append(f'<rect x="{x:.0f}" y="{y:.0f}" width="{w}" height="{BOX_H}" rx="8" fill="#eef3fb" '
                   'stroke="#36c" stroke-width="1.5"/>')
        out.append(f'<text x="{x + w / 2:.0f}" y="{y + BOX_H / 2 + 5:.0f}" text-anchor="middle" font-size="14" '
                   f'font-weight="bold" fill="#123">{escape(n)}</text>')
    out.append(f'<text x="{MARGIN}" y="{height - MARGIN:.0f}" font-size="12" fill="#555">An arrow A -&gt; B: '
               "code of B imports A, so data flows from A to B; arrows implied by a longer path are left out. "
               "Drawn from the source by docs/_ext/dataflow.py.</text>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def edges_of(graph: dict[str, set[str]]) -> list[str]:
    """The importing nodes, in the figure's order."""
    return sorted(graph, key=_order)


def main() -> int:
    TARGET.write_text(svg(import_graph()))
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
