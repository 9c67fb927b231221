"""Session fixtures of the co-simulation tests: FMUs built once (cached by spec hash)."""

from __future__ import annotations

from pathlib import Path

import pytest

#: FMUs built by the tests are cached here (``build/`` is git-ignored), so a
#: second test session reuses them; ``fmu_src.build_fmu`` rebuilds on any spec change.
CACHE = Path(__file__).resolve().parents[2] / "build" / "test-fmus"


def _build(spec) -> Path:
    try:
        from fmu_src import build_fmu
    except ImportError as e:  # pragma: no cover
        pytest.skip(f"fmu_src.build_fmu is not importable ({e}); the co-simulation tests need it")
    return Path(build_fmu(spec, CACHE))


@pytest.fixture(scope="session")
def fmu_cache() -> Path:
    """The folder the test FMUs are built into (cached by spec hash)."""
    return CACHE


@pytest.fixture(scope="session")
def toy_fmus() -> dict[str, Path]:
    """The toy mass plant and toy PID controller FMUs (tests/cosim/toy_loop.py)."""
    from toy_loop import toy_controller, toy_plant

    return {"plant": _build(toy_plant()), "controller": _build(toy_controller())}


@pytest.fixture(scope="session")
def paper_fmus() -> dict[str, Path]:
    """The paper's plant and the ARNN and PD controller FMUs, by model identifier."""
    from cosim.experiments.experiment import model_spec

    return {ident: _build(model_spec(ident)) for ident in ("ManipulatorPlant", "ARNNController", "PDController")}
