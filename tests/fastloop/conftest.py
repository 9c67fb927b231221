"""Session fixtures of the fast-path tests: FMUs built once (cached by spec hash in build/test-fmus)."""

from __future__ import annotations

from pathlib import Path

import pytest

CACHE = Path(__file__).resolve().parents[2] / "build" / "test-fmus"


def _build(spec) -> Path:
    from fmu_src import build_fmu

    return Path(build_fmu(spec, CACHE))


@pytest.fixture(scope="session")
def toy_fmus() -> dict[str, Path]:
    """The toy mass plant and toy PID controller FMUs of tests/cosim/toy_loop.py."""
    from tests.cosim.toy_loop import toy_controller, toy_plant

    return {"plant": _build(toy_plant()), "controller": _build(toy_controller())}


@pytest.fixture(scope="session")
def paper_fmus() -> dict[str, Path]:
    """The paper's plant and ARNN controller FMUs, as instances ``plant`` and ``controller``."""
    from cosim.experiments.experiment import model_spec

    return {"plant": _build(model_spec("ManipulatorPlant")), "controller": _build(model_spec("ARNNController"))}


@pytest.fixture(scope="session")
def fast_library():
    """The compiled loop; the tests that need it skip loudly when this machine cannot build it."""
    from cosim.master.fastloop import FastLoopUnavailable
    from cosim.master.fastloop.build import library

    try:
        return library()
    except FastLoopUnavailable as e:
        pytest.skip(f"the fast loop cannot be built here: {e}")
