"""The ARNN controller (Vu Thi Yen 2022) and its baselines, symbolic (CasADi) and as FMU specs.

Public API
----------
Every name below is importable from here (``from controller import arnn_spec``).

``arnn_spec(n, m, params, servo, arm)``, ``rbfnn_spec(n, m, params, order, arm)``, ``backstepping_spec(arm, params, servo)``, ``pd_spec(n, params, servo, arm)``, ``controller_spec(model_identifier, n, params, arm)``
    :class:`fmu_src.spec.ModelSpec` objects for the packager (model identifiers
    ``ARNNController``, ``RBFNNController``, ``BacksteppingController``, ``PDController``;
    :mod:`controller.fmu_spec`); ``arnn_servo_spec()``, ``backstepping_servo_spec()``,
    ``pd_servo_spec()``: the servo-rate variants.  ``arm`` (a ``plant.SerialChain`` or a derived
    model) gives ``n`` and the backstepping's model.
``arnn_functions``, ``rbfnn_functions``, ``backstepping_functions``, ``pd_functions``
    The laws (eqs. (5)-(38) for the ARNN) as CasADi functions of a held-input ODE,
    :class:`~controller.symbolic.ControllerFunctions` (:mod:`controller.arnn` and the others).
``parameter_values(controller, n, m, **changes)``, ``ParameterSet``, ``xi_from_weight_bounds``
    FMU parameter values by name, the parameter tables (:mod:`controller.parameters`).
``servo_parameters(h, tau_max, arm, controller, margin, n, m, trajectory, joint_scaling)``
    The servo-rate techniques' design for a sampling period (:mod:`controller.servo`;
    ``joint_scaling=True``: per-joint gains of a 6- or 7-axis arm).
``within_limits(chain)``, ``tracking_scenario(arm, h)``
    A reference inside every joint's limits as ``traj_*`` values (:mod:`controller.trajectory`);
    the robot scenario as data: reference, designs, payload event (:mod:`controller.robot_tracking`).
``arnn_reference``, ``rbfnn_reference``, ``backstepping_reference``, ``pd_reference``, ``rk4_held``
    Plain numpy references of the four laws and the runtime's held-input RK4 step
    (:mod:`controller.reference`).
``ControllerError``, ``DimensionError``, ``ParameterError``
    The package's errors (:mod:`controller.errors`).

Importing the package imports nothing else (no CasADi, no model built): each name is imported
from its module on first use; ``dir(controller)`` and editors (through the ``TYPE_CHECKING``
imports below) see them all.  See the README, section "The controllers", for the equations,
the readings of the printed text and the parameter table.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Public name -> the module that defines it (imported on first use: CasADi costs 0.2 s).
_WHERE = {
    **dict.fromkeys(("arnn_spec", "rbfnn_spec", "backstepping_spec", "pd_spec", "controller_spec",
                     "arnn_servo_spec", "backstepping_servo_spec", "pd_servo_spec"), "controller.fmu_spec"),
    "arnn_functions": "controller.arnn",
    "rbfnn_functions": "controller.rbfnn",
    "backstepping_functions": "controller.backstepping",
    "pd_functions": "controller.pd",
    "ControllerFunctions": "controller.symbolic",
    **dict.fromkeys(("parameter_values", "ParameterSet", "xi_from_weight_bounds"), "controller.parameters"),
    "servo_parameters": "controller.servo",
    "within_limits": "controller.trajectory",
    "tracking_scenario": "controller.robot_tracking",
    **dict.fromkeys(("arnn_reference", "rbfnn_reference", "backstepping_reference", "pd_reference", "rk4_held"),
                    "controller.reference"),
    **dict.fromkeys(("ControllerError", "DimensionError", "ParameterError"), "controller.errors"),
}

__all__ = sorted(_WHERE)

if TYPE_CHECKING:  # what editors and type checkers see; at run time the names come from __getattr__
    from controller.arnn import arnn_functions
    from controller.backstepping import backstepping_functions
    from controller.errors import ControllerError, DimensionError, ParameterError
    from controller.fmu_spec import (
        arnn_servo_spec, arnn_spec, backstepping_servo_spec, backstepping_spec, controller_spec, pd_servo_spec,
        pd_spec, rbfnn_spec,
    )
    from controller.parameters import ParameterSet, parameter_values, xi_from_weight_bounds
    from controller.pd import pd_functions
    from controller.rbfnn import rbfnn_functions
    from controller.reference import arnn_reference, backstepping_reference, pd_reference, rbfnn_reference, rk4_held
    from controller.robot_tracking import tracking_scenario
    from controller.servo import servo_parameters
    from controller.trajectory import within_limits
    from controller.symbolic import ControllerFunctions


def __getattr__(name: str):
    """A public name, imported from its module on first use (and kept here after)."""
    if name not in _WHERE:
        raise AttributeError(f"module 'controller' has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
