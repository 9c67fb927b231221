"""The models of the project, in one place: every command, scenario and study reads this table.

===============================  ======================  ============================  ================================================
model identifier (FMU)           CLI name                label                         spec builder
===============================  ======================  ============================  ================================================
``ManipulatorPlant``             ``plant``               plant                         ``plant.fmu_spec.manipulator_spec``
``ARNNController``               ``arnn``                ARNN                          ``controller.fmu_spec.arnn_spec``
``RBFNNController``              ``rbfnn``               RBFNN [3]                     ``controller.fmu_spec.rbfnn_spec``
``BacksteppingController``       ``backstepping``        backstepping (exact model)    ``controller.fmu_spec.backstepping_spec``
``PDController``                 ``pd``                  PD                            ``controller.fmu_spec.pd_spec``
``ARNNServoController``          ``arnn-servo``          ARNN (servo variant)          ``controller.fmu_spec.arnn_servo_spec``
``BacksteppingServoController``  ``backstepping-servo``  backstepping (servo variant)  ``controller.fmu_spec.backstepping_servo_spec``
``PDServoController``            ``pd-servo``            PD (servo variant)            ``controller.fmu_spec.pd_servo_spec``
===============================  ======================  ============================  ================================================

The three servo variants are the laws with the servo-rate techniques compiled in (command
filter, weight projection, torque saturation; :mod:`controller.servo` designs their gains for a
sampling period).

The spec builders are imported only when a spec is asked for, so reading the table costs nothing
(``arnn-cosim --help`` stays fast).  Each builder called with no argument gives the paper's
model: the 3-link arm with tip masses, or the controller with the paper's parameters.
"""

from __future__ import annotations

import difflib
import functools
import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from cosim.errors import ScenarioError


@dataclass(frozen=True)
class Model:
    """One FMU the project builds.

    Parameters
    ----------
    identifier
        FMI model identifier and FMU file stem (``"ARNNController"``).
    cli_name
        Short name used on the command line (``"arnn"``).
    label
        Text for legends and tables (``"ARNN"``).
    role
        ``"plant"`` or ``"controller"``.
    builder
        ``"module:function"`` returning the model's :class:`fmu_src.spec.ModelSpec` when called
        with no argument.
    """

    identifier: str
    cli_name: str
    label: str
    role: str
    builder: str

    def spec(self):
        """The model's :class:`fmu_src.spec.ModelSpec` (imports the builder's module now)."""
        module, function = self.builder.split(":")
        return getattr(importlib.import_module(module), function)()


#: The plant: the paper's 3-link arm.
PLANT = Model("ManipulatorPlant", "plant", "plant", "plant", "plant.fmu_spec:manipulator_spec")
ARNN = Model("ARNNController", "arnn", "ARNN", "controller", "controller.fmu_spec:arnn_spec")
RBFNN = Model("RBFNNController", "rbfnn", "RBFNN [3]", "controller", "controller.fmu_spec:rbfnn_spec")
BACKSTEPPING = Model("BacksteppingController", "backstepping", "backstepping (exact model)",
                     "controller", "controller.fmu_spec:backstepping_spec")
PD = Model("PDController", "pd", "PD", "controller", "controller.fmu_spec:pd_spec")
#: The servo-rate variants: the same laws with the techniques compiled in (controller.servo designs them).
ARNN_SERVO = Model("ARNNServoController", "arnn-servo", "ARNN (servo variant)", "controller",
                   "controller.fmu_spec:arnn_servo_spec")
BACKSTEPPING_SERVO = Model("BacksteppingServoController", "backstepping-servo", "backstepping (servo variant)",
                           "controller", "controller.fmu_spec:backstepping_servo_spec")
PD_SERVO = Model("PDServoController", "pd-servo", "PD (servo variant)", "controller",
                 "controller.fmu_spec:pd_servo_spec")

#: Every model, plant first, by model identifier.
MODELS: Mapping[str, Model] = MappingProxyType(
    {m.identifier: m for m in (PLANT, ARNN, RBFNN, BACKSTEPPING, PD, ARNN_SERVO, BACKSTEPPING_SERVO, PD_SERVO)})
#: The controllers, by model identifier.
CONTROLLERS: Mapping[str, Model] = MappingProxyType(
    {k: m for k, m in MODELS.items() if m.role == "controller"})


def model(name: str) -> Model:
    """The model called ``name`` (a model identifier or a CLI name).

    Raises
    ------
    ScenarioError
        For an unknown name, with the closest known names.
    """
    if name in MODELS:
        return MODELS[name]
    for m in MODELS.values():
        if m.cli_name == name:
            return m
    known = [*MODELS, *(m.cli_name for m in MODELS.values())]
    close = difflib.get_close_matches(name, known, n=3)
    hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
    raise ScenarioError(f"unknown model {name!r}{hint}; known: {', '.join(MODELS)}")


@functools.lru_cache(maxsize=None)
def spec(name: str):
    """The :class:`fmu_src.spec.ModelSpec` of the model ``name`` (identifier or CLI name), built once
    per process (a plant spec derives the dynamics symbolically: about a second); also of a
    closed-loop FMU, ``name`` a :func:`loop_identifier` of the plant and a controller."""
    for ident in CONTROLLERS:
        if name == loop_identifier(ident):
            from fmu_src.closed_loop import closed_loop_spec  # the loop's spec, only when asked for

            return closed_loop_spec(spec(PLANT.identifier), spec(ident))
    return model(name).spec()


def loop_identifier(controller: str, plant: str = PLANT.identifier) -> str:
    """The model identifier of the closed-loop FMU of ``plant`` under ``controller``
    (:func:`fmu_src.closed_loop.closed_loop_spec`'s default: Gauss-Seidel inside)."""
    return f"{controller}{plant}Loop"


def controller(name: str) -> Model:
    """The controller called ``name`` (identifier or CLI name); a :class:`~cosim.errors.ScenarioError` otherwise."""
    m = model(name)
    if m.role != "controller":
        raise ScenarioError(f"{name!r} is the plant, not a controller; controllers: "
                            f"{', '.join(c.cli_name for c in CONTROLLERS.values())}")
    return m
