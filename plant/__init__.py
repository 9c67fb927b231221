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
``manipulator_spec(arm)``
    The arm as the FMU packager's :class:`fmu_src.spec.ModelSpec` (:mod:`plant.fmu_spec`).

Importing the package imports CasADi but builds nothing; SymPy (the exact proofs) is imported
when ``verify_properties`` is first used, the URDF parser when a URDF is first read.
"""

import importlib
from typing import TYPE_CHECKING

from plant.arm import Link, Manipulator, parameter_names
from plant.chain import Body, Frame, Joint, SerialChain
from plant.errors import ConfigurationError, ModelicaError, ParameterError, PlantError, UrdfError
from plant.examples import example_arm
from plant.fmu_spec import manipulator_spec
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
    "manipulator_spec",
    "paper_arm",
    "paper_manipulator",
    "parameter_names",
    "printed_model",
    "robot",
    "robot_names",
    "verify_properties",
]


#: Names imported on first use: verify_properties needs SymPy (the exact proofs of
#: plant.properties, about 0.3 s to import); a co-simulation or a study worker imports plant
#: without ever calling it.
_LAZY = {"verify_properties": "plant.properties"}

if TYPE_CHECKING:  # what editors and type checkers see; at run time these come from __getattr__
    from plant.properties import verify_properties


def __getattr__(name: str):
    """A lazily imported public name (:data:`_LAZY`), imported on first use and kept here after."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'plant' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
