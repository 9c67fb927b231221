"""Session fixtures of the runtime tests: the toy FMUs are built and extracted once."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_src import build_fmu
from runtime_harness import unzip
from runtime_toy import toy_spec


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def toy_fmu(fmu_dir) -> Path:
    """The toy Duffing FMU."""
    return build_fmu(toy_spec(), fmu_dir)


@pytest.fixture(scope="session")
def toy_dir(toy_fmu, tmp_path_factory) -> Path:
    """The toy FMU extracted."""
    return unzip(toy_fmu, tmp_path_factory.mktemp("toy"))


@pytest.fixture(scope="session")
def other_toy_fmu(fmu_dir) -> Path:
    """The same toy model under another identifier: same sizes, another GUID and binary."""
    return build_fmu(toy_spec("ToyDuffingTwin"), fmu_dir)


@pytest.fixture(scope="session")
def other_toy_dir(other_toy_fmu, tmp_path_factory) -> Path:
    return unzip(other_toy_fmu, tmp_path_factory.mktemp("twin"))


@pytest.fixture(scope="session")
def plant_spec():
    """The plant's ModelSpec for the paper arm (plant.fmu_spec, the plant engineer's contract)."""
    import plant
    from plant.fmu_spec import manipulator_spec

    return manipulator_spec(plant.paper_arm())


@pytest.fixture(scope="session")
def plant_fmu(plant_spec, fmu_dir) -> Path:
    return build_fmu(plant_spec, fmu_dir)


@pytest.fixture(scope="session")
def plant_dir(plant_fmu, tmp_path_factory) -> Path:
    return unzip(plant_fmu, tmp_path_factory.mktemp("plant"))
