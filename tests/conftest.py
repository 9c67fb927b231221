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
