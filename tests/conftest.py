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
