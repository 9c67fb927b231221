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
``robot(name)``, ``robot_names()``, ``from_urdf(path, tool=None, lock=None)``
    Spatial arms: a named robot of ``example-robot-data`` or any URDF file, as a
    ``SerialChain`` (``Joint``, ``Body``, ``Frame``); ``derive_model(chain)`` derives it by the
    rigid-body algorithms (:mod:`plant.spatial`), ``Manipulator.chain()`` is a planar arm as one.

Importing the package imports CasADi but builds nothing; SymPy (the exact proofs) is imported
when ``verify_properties`` is first used, the URDF parser when a URDF is first read.
"""

from plant.arm import Link, Manipulator, parameter_names
from plant.chain import Body, Frame, Joint, SerialChain
from plant.errors import ConfigurationError, ModelicaError, ParameterError, PlantError, UrdfError
from plant.examples import example_arm
from plant.lagrangian import derive_model
from plant.paper import paper_arm, paper_manipulator
from plant.printed import printed_model
from plant.robots import robot, robot_names
from plant.spatial import SpatialModel, derive_spatial
from plant.symbolic_model import SymbolicModel
from plant.urdf import from_urdf

__all__ = [
    "Body",
    "ConfigurationError",
    "Frame",
    "Joint",
    "Link",
    "Manipulator",
    "ModelicaError",
    "ParameterError",
    "PlantError",
    "SerialChain",
    "SpatialModel",
    "SymbolicModel",
    "UrdfError",
    "derive_model",
    "derive_spatial",
    "example_arm",
    "from_urdf",
    "paper_arm",
    "paper_manipulator",
    "parameter_names",
    "printed_model",
    "robot",
    "robot_names",
    "verify_properties",
]


def __getattr__(name: str):
    # verify_properties needs SymPy (the exact proofs of plant.properties), about 0.3 s to
    # import; a co-simulation or a study worker imports plant without ever calling it
    if name == "verify_properties":
        from plant.properties import verify_properties

        return verify_properties
    raise AttributeError(f"module 'plant' has no attribute {name!r}")
