"""Shared pytest fixtures: seeded randomness, the FMUs the tests build, a figure checker.

The FMUs of tests/cosim, tests/sweep and tests/fastloop are built once per session by one
helper, ``tests.shared_fmus.build_test_fmu``, into ``build/test-fmus/`` (git-ignored), cached by
spec hash by ``fmu_src.build_fmu``, so a second session reuses them and any spec change
rebuilds.  A project module that does not import is an error of the suite, never a skip; only a
missing optional tool skips (with the command that installs it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.shared_fmus import FMU_CACHE, PAPER_MODELS, build_test_fmu

#: The one seed every randomised test derives from; change it to re-run the
#: suite on other samples.
SEED = 20221128


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator, so each test sees the same samples."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="session")
def fmu_cache() -> Path:
    """The folder the test FMUs are built into (cached by spec hash)."""
    return FMU_CACHE


@pytest.fixture(scope="session")
def toy_fmus() -> dict[str, Path]:
    """The toy mass plant and toy PID controller FMUs (tests/cosim/toy_loop.py), by instance name."""
    from tests.cosim.toy_loop import toy_controller, toy_plant

    return {"plant": build_test_fmu(toy_plant()), "controller": build_test_fmu(toy_controller())}


@pytest.fixture(scope="session")
def paper_fmus() -> dict[str, Path]:
    """The paper's plant and the ARNN and PD controller FMUs, by model identifier."""
    from cosim.experiments.experiment import model_spec

    return {ident: build_test_fmu(model_spec(ident)) for ident in PAPER_MODELS}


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


@pytest.fixture(scope="session", autouse=True)
def ownership_key_of_the_session(tmp_path_factory):
    """The key that proves which files arnn-cosim wrote (cosim.results.ownership) is the session's
    own, in a temporary folder: the tests never read or create the user's key."""
    import os

    old = os.environ.get("ARNN_COSIM_STATE_DIR")
    os.environ["ARNN_COSIM_STATE_DIR"] = str(tmp_path_factory.mktemp("arnn-cosim-state"))
    yield
    if old is None:
        os.environ.pop("ARNN_COSIM_STATE_DIR", None)
    else:
        os.environ["ARNN_COSIM_STATE_DIR"] = old
