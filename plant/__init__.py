"""The manipulator plant: data, symbolic derivation, the paper's printed model, properties.

Public API
----------
``paper_arm(link_model="tip")``
    The paper's three-link arm, derived; attributes ``M``, ``C``, ``G``, ``F``,
    ``tau_d``, ``forward_dynamics``, ``energy`` are ``casadi.Function`` objects.
``paper_manipulator(link_model)``, ``Manipulator``, ``Link``
    The arm as data; ``derive_model(Manipulator(...))`` builds the same for any
    parameter values and any ``n``.
``example_arm(n, link_model="rod")``
    An n-link arm built from the paper's links, for n-link checks.
``printed_model()``
    The paper's printed M, C, G transcribed literally (for comparison only).
``verify_properties(model)``
    Properties 1-3 (:mod:`plant.properties`).

Importing the package imports CasADi but builds nothing; SymPy (the exact proofs) is imported
when ``verify_properties`` is first used.
"""

from plant.arm import Link, Manipulator, parameter_names
from plant.errors import ConfigurationError, ModelicaError, ParameterError, PlantError
from plant.examples import example_arm
from plant.lagrangian import derive_model
from plant.paper import paper_arm, paper_manipulator
from plant.printed import printed_model
from plant.symbolic_model import SymbolicModel

__all__ = [
    "ConfigurationError",
    "Link",
    "Manipulator",
    "ModelicaError",
    "ParameterError",
    "PlantError",
    "SymbolicModel",
    "derive_model",
    "example_arm",
    "paper_arm",
    "paper_manipulator",
    "parameter_names",
    "printed_model",
    "verify_properties",
]


def __getattr__(name: str):
    # verify_properties needs SymPy (the exact proofs of plant.properties), about 0.3 s to
    # import; a co-simulation or a study worker imports plant without ever calling it
    if name == "verify_properties":
        from plant.properties import verify_properties

        return verify_properties
    raise AttributeError(f"module 'plant' has no attribute {name!r}")
