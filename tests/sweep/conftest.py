"""Session fixtures of the step-size study tests: the one-link FMUs (the paper's come from tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.shared_fmus import FMU_CACHE, build_test_fmu

#: The paper FMUs' folder (tests/conftest.py builds them there), for the command-line tests' --fmu-dir.
PAPER_CACHE = FMU_CACHE
#: The one-link FMUs: their own folder (their model identifier PDController clashes with the 3-joint PD).
ONE_LINK_CACHE = FMU_CACHE / "sweep-one-link"

#: The one-link arm of the closed-form tests: a point mass m = 1 kg at l = 1 m, so M = m l^2 = 1 kg m^2,
#: no gravity, no friction, no disturbance (a double integrator), starting 0.1 rad off the reference.
ONE_LINK_MASS = 1.0
ONE_LINK_LENGTH = 1.0


def one_link_manipulator():
    import plant

    return plant.Manipulator([plant.Link.point_mass_at_tip(ONE_LINK_MASS, ONE_LINK_LENGTH)],
                             g=0.0, F_c=0.0, F_v=0.0, d_amp=0.0, q0=0.1, qd0=0.0, name="one_link")


@pytest.fixture(scope="session")
def one_link_fmus() -> dict[str, Path]:
    """``{"OneLinkPlant": ..., "PDController": ...}``: the linear one-link plant and the PD law for n = 1."""
    from controller.fmu_spec import pd_spec
    from plant.fmu_spec import manipulator_spec

    return {"OneLinkPlant": build_test_fmu(manipulator_spec(one_link_manipulator(), "OneLinkPlant"), ONE_LINK_CACHE),
            "PDController": build_test_fmu(pd_spec(n=1), ONE_LINK_CACHE)}
