"""Example arms of any length n, for the property checks, the benchmark and the n-link tests.

``example_arm(n, link_model)`` repeats the paper's three links cyclically
(link ``k`` gets the paper's mass and length of link ``((k - 1) mod 3) + 1``),
with the paper's g, friction and disturbance and ``q0 = qd0 = 0``.  For
``n = 3`` it is the paper's arm apart from ``q0``.
"""

from __future__ import annotations

from plant.arm import Link, Manipulator
from plant.errors import ConfigurationError
from plant.paper import LINK_MODELS, PAPER_LENGTHS, PAPER_MASSES


def example_arm(n: int, link_model: str = "rod") -> Manipulator:
    """An ``n``-link arm built from the paper's links (module docstring).

    Raises
    ------
    ConfigurationError
        ``n`` not an integer >= 1, or unknown ``link_model``.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigurationError(f"n must be an integer >= 1, not {n!r}")
    if link_model not in LINK_MODELS:
        raise ConfigurationError(
            f"unknown link_model {link_model!r}; choose one of {', '.join(map(repr, LINK_MODELS))}"
        )
    make = Link.point_mass_at_tip if link_model == "tip" else Link.uniform_rod
    links = [make(PAPER_MASSES[k % 3], PAPER_LENGTHS[k % 3]) for k in range(n)]
    return Manipulator(links, g=10.0, F_c=2.0, d_amp=2.0, d_omega=1.0,
                       name=f"example n={n} ({link_model})")
