"""Fixtures of the fast-path tests: the shared FMUs as the instances of one loop, and the compiled stepper."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def paper_fmus(paper_fmus) -> dict[str, Path]:
    """The paper's plant and ARNN controller FMUs (tests/conftest.py), as instances ``plant`` and ``controller``."""
    return {"plant": paper_fmus["ManipulatorPlant"], "controller": paper_fmus["ARNNController"]}


@pytest.fixture(scope="session")
def fast_library():
    """The compiled stepper; the tests that need it skip loudly when this machine cannot build it."""
    from cosim.master.fastloop import FastLoopUnavailable
    from cosim.master.fastloop.build import library

    try:
        return library()
    except FastLoopUnavailable as e:
        pytest.skip(f"the compiled stepper cannot be built here: {e}")
