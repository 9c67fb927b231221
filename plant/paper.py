"""The paper's three-link arm (Vu Thi Yen 2022, section 4) as a named parameter set.

=========  ===========================  ========  ===================================
name       value                        unit      source
=========  ===========================  ========  ===================================
m          (4.5, 3.2, 1.6)              kg        paper: p1, p2, p3
l          (0.45, 0.34, 0.22)           m         paper: 450, 340, 220 mm
r_c        l (tip) or l/2 (rod)         m         link model, see below
I_c        0 (tip) or m l^2/12 (rod)    kg m^2    link model, see below
g          10                           m/s^2     paper
F_c        (2, 2, 2)                    N m       paper: F = 2 sign(qd)
F_v        (0, 0, 0)                    N m s     paper has no viscous term
d_amp      (2, 2, 2)                    N m       paper: tau_d = 2 sin(t)
d_omega    1                            rad/s     paper: sin(t)
q0         (0.1, 0, -0.1)               rad       paper
qd0        (0, 0, 0)                    rad/s     paper
tau_max    (150, 60, 20)                N m       not in the paper, see below
=========  ===========================  ========  ===================================

``tau_max`` (:data:`PAPER_TORQUE_LIMITS`) are actuator limits for the servo-rate
design (:func:`controller.servo.servo_parameters`); the paper has none (its law
asks for about 4.9e4 N m on joint 1 in the first milliseconds).  They are 2.4, 3.0
and 5.7 times the largest static gravity torques of the tip arm (61.7, 19.8 and
3.5 N m, every link horizontal), so each joint can hold any pose and still
accelerate, and 1.7, 1.8 and 3.1 times the largest torques the paper's law uses
after its start-up (87, 34 and 6.4 N m for t >= 1 s at h = 1e-5 s, with the
disturbance; ``benchmarks/servo_study.py``).  They are plant data, not plant-FMU parameters (the plant
applies whatever torque it receives).

Link models (``link_model``):

``"tip"`` (default)
    Each link's mass is a point at its distal end (``r_c = l``, ``I_c = 0``).  This
    is the only reading under which the derived G equals the paper's printed G
    term for term (tested in ``tests/plant/test_printed.py``).
``"rod"``
    Uniform slender rods (``r_c = l/2``, ``I_c = m l^2/12``), where the printed M's
    1/3, 1/4 and 1/12 coefficients come from.
"""

from __future__ import annotations

from plant.arm import Link, Manipulator
from plant.errors import ConfigurationError
from plant.lagrangian import derive_model
from plant.symbolic_model import SymbolicModel

#: Masses p1, p2, p3 (kg) and lengths l1, l2, l3 (m) of the paper's arm.
PAPER_MASSES = (4.5, 3.2, 1.6)
PAPER_LENGTHS = (0.45, 0.34, 0.22)
#: Actuator torque limits of the paper's arm (N m), per joint; see the module table.
PAPER_TORQUE_LIMITS = (150.0, 60.0, 20.0)

LINK_MODELS = ("tip", "rod")


def paper_manipulator(link_model: str = "tip") -> Manipulator:
    """The paper's arm as data (see the module table).

    Parameters
    ----------
    link_model
        ``"tip"`` (point masses at the distal ends, the default) or ``"rod"``
        (uniform rods).

    Raises
    ------
    ConfigurationError
        Unknown ``link_model``.
    """
    if link_model == "tip":
        make = Link.point_mass_at_tip
    elif link_model == "rod":
        make = Link.uniform_rod
    else:
        raise ConfigurationError(
            f"unknown link_model {link_model!r}; choose one of {', '.join(map(repr, LINK_MODELS))}"
        )
    return Manipulator(
        links=[make(m, l) for m, l in zip(PAPER_MASSES, PAPER_LENGTHS)],
        g=10.0,
        F_c=2.0,
        F_v=0.0,
        d_amp=2.0,
        d_omega=1.0,
        q0=(0.1, 0.0, -0.1),
        qd0=0.0,
        name=f"paper arm ({link_model})",
        tau_max=PAPER_TORQUE_LIMITS,
    )


def paper_arm(link_model: str = "tip") -> SymbolicModel:
    """The derived model of the paper's arm.

    Its attributes ``M``, ``C``, ``G``, ``F`` are :class:`casadi.Function` objects of
    ``(q)``, ``(q, qd)``, ``(q)``, ``(qd)`` with the paper's values;
    ``forward_dynamics(t, q, qd, tau)`` gives ``qdd``.

    Examples
    --------
    >>> import plant
    >>> arm = plant.paper_arm()
    >>> arm.G([0.1, 0.2, 0.3])  # doctest: +SKIP
    """
    return derive_model(paper_manipulator(link_model))
