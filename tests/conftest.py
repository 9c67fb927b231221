"""Shared pytest fixtures: seeded randomness and a per-session build folder."""

from __future__ import annotations

import numpy as np
import pytest

#: The one seed every randomised test derives from; change it to re-run the
#: suite on other samples.
SEED = 20221128


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator, so each test sees the same samples."""
    return np.random.default_rng(SEED)


def _outside_canvas(fig) -> list[str]:
    """What of ``fig`` is not wholly inside its canvas, described (empty: everything is inside): each
    panel with everything it draws (tick labels, axis labels, title, its legend, annotations), the
    figure's own legends and texts (the title).  Half a pixel of slack: extents are rounded to
    pixel edges when drawn."""
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    canvas = fig.bbox
    items = [(f"panel {i} ({ax.get_title() or ax.get_ylabel()!r})", ax.get_tightbbox(renderer))
             for i, ax in enumerate(fig.axes) if ax.get_visible()]
    items += [(f"legend {[t.get_text() for t in leg.get_texts()]}", leg.get_window_extent(renderer))
              for leg in fig.legends]
    items += [(f"text {t.get_text()!r}", t.get_window_extent(renderer))
              for t in [*fig.texts, *([fig._suptitle] if fig._suptitle is not None else [])] if t.get_text()]
    return [f"{what}: {box.bounds} outside the canvas {canvas.bounds}" for what, box in items
            if box.x0 < canvas.x0 - 0.5 or box.y0 < canvas.y0 - 0.5
            or box.x1 > canvas.x1 + 0.5 or box.y1 > canvas.y1 + 0.5]


@pytest.fixture
def outside_canvas():
    """The checker :func:`_outside_canvas`: what of a figure lies outside its canvas."""
    return _outside_canvas
