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


# --------------------------------------------------------------------------- one harness, every API

from harness import APIS, CS_APIS, Instance  # noqa: E402


@pytest.fixture(scope="session")
def toy_dirs(fmu_dir, tmp_path_factory) -> dict[int, Path]:
    """The toy FMU of each FMI version, extracted."""
    return {v: unzip(build_fmu(toy_spec(), fmu_dir / f"v{v}", fmi_version=v), tmp_path_factory.mktemp(f"toy{v}"))
            for v in (2, 3)}


@pytest.fixture(scope="session")
def other_toy_dirs(fmu_dir, tmp_path_factory) -> dict[int, Path]:
    """The same toy model under another identifier (same sizes, another GUID), each version."""
    return {v: unzip(build_fmu(toy_spec("ToyDuffingTwin"), fmu_dir / f"v{v}", fmi_version=v),
                     tmp_path_factory.mktemp(f"twin{v}")) for v in (2, 3)}


def _api_id(api) -> str:
    return f"fmi{api[0]}-{api[1]}"


@pytest.fixture(params=APIS, ids=_api_id)
def api(request):
    """(FMI version, interface): every test that takes it runs for each."""
    return request.param


@pytest.fixture(params=CS_APIS, ids=_api_id)
def cs_api(request):
    """(FMI version, "cs"): the Co-Simulation APIs."""
    return request.param


def _factory(dirs, api):
    made = []

    def make(**kwargs) -> Instance:
        inst = Instance(dirs[api[0]], api[0], api[1], **kwargs)
        made.append(inst)
        return inst

    return make, made


@pytest.fixture
def make(toy_dirs, api):
    """``make(**kwargs)``: a toy instance of the test's API (freed afterwards)."""
    factory, made = _factory(toy_dirs, api)
    yield factory
    for inst in made:
        inst.free()


@pytest.fixture
def make_cs(toy_dirs, cs_api):
    factory, made = _factory(toy_dirs, cs_api)
    yield factory
    for inst in made:
        inst.free()
