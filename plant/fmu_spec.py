"""The plant as an FMU model: the variable table and the held-input ODE for the packager.

The FMU ``ManipulatorPlant`` hosts eq. (1) of the paper as

.. math::

    x = (q, \\dot q), \\quad u = \\tau, \\quad
    \\dot x = f(t, x, u, p) = (\\dot q,\\; \\ddot q(t, q, \\dot q, \\tau, p)), \\quad
    y = (q, \\dot q, \\ddot q, E), \\quad x(0) = (q_0, \\dot q_0),

with ``qdd`` from the absolute-angle form of the same Lagrangian
(:func:`plant.absolute_dynamics.forward_dynamics_expr`: about a quarter of the operations of the
Christoffel form :attr:`plant.symbolic_model.SymbolicModel.qdd_expr`, equal to it to round-off)
and ``E = T + V`` the mechanical energy.  ``p`` is the full parameter vector
of :func:`plant.arm.parameter_names` (masses, lengths, centre-of-mass
positions, inertias, g, friction, disturbance, initial state), so one FMU
binary serves every parameter set of the same ``n``.

A spatial chain (:class:`plant.chain.SerialChain`: a URDF arm, :func:`plant.robot`) gives the same
FMU interface with its own parameters (per body mass, centre of mass and inertia; per joint
friction; :data:`plant.chain.PARAMETER_KINDS`) and ``qdd`` by CRBA + RNEA + ``L D L^T``
(:func:`plant.spatial.forward_dynamics_expr`), the kinematics of the URDF folded in as constants.
"""

from __future__ import annotations

import casadi

from fmu_src.spec import ModelSpec, Variable
from plant.absolute_dynamics import forward_dynamics_expr
from plant.arm import Manipulator
from plant.chain import SerialChain
from plant.errors import ConfigurationError
from plant.lagrangian import derive_model
from plant.paper import paper_manipulator
from plant.symbolic_model import SymbolicModel

#: The FMU's DefaultExperiment (s): the paper's closed loop, which its scenarios run for 10 s at
#: 1e-5 s (the ARNN's sampled loop is stable up to about 36 us; every other controller's up to
#: about 0.9 ms).
DEFAULT_EXPERIMENT = (1e-5, 10.0)
#: RK4 internal step default (s) and why; see :func:`manipulator_spec`.
DEFAULT_MAX_INTERNAL_STEP = 1e-4
MAX_INTERNAL_STEP_REASON = (
    "1e-4 s: the paper arm's fastest small-oscillation mode is 10.8 rad/s (tip links; 15.4 rad/s "
    "with rods), so h*omega = 1e-3, far inside RK4's stability limit 2.8 and with a relative local "
    "error near 1e-17; the Coulomb term sign(qd) makes the solution non-smooth at qd = 0, where the "
    "velocity jitters by about h*F_c/M_33 = 3e-3 rad/s; use 1e-5 s for finer friction stick phases"
)


#: The DefaultExperiment of a spatial arm's plant (s): the 1 ms communication step of a servo
#: loop, 10 s.
SPATIAL_DEFAULT_EXPERIMENT = (1e-3, 10.0)
SPATIAL_MAX_INTERNAL_STEP_REASON = (
    "1e-4 s: the named arms' fastest rate of the free arm under gravity, sqrt(max |eig(M^-1 dG/dq)|) "
    "over their joint ranges, is below 50 rad/s (the Kinova Jaco 2: 43 over 20,000 samples; the Panda "
    "22, the UR5 9.5), so h*omega <= 5e-3, far inside RK4's stability limit 2.8; a stiff friction "
    "F_v / M_jj or a fast controller may need less"
)


def _derived(arm: Manipulator | SerialChain | SymbolicModel | None) -> SymbolicModel:
    if arm is None:
        return derive_model(paper_manipulator("tip"))
    if isinstance(arm, (Manipulator, SerialChain)):
        return derive_model(arm)
    if isinstance(arm, SymbolicModel):
        if arm.manipulator is None or arm.energy_expr is None:
            raise ConfigurationError(
                f"{arm.name!r} is not derived from a plant.Manipulator (the printed model has no "
                "parameter declarations or energy); pass a Manipulator or a derived model"
            )
        return arm
    raise ConfigurationError(
        f"manipulator_spec needs a plant.Manipulator, a plant.SerialChain or a derived model, not {arm!r}")


def parameter_values(arm: Manipulator | SerialChain | SymbolicModel | None = None) -> dict[str, float]:
    """``{FMU parameter name: value}`` for ``arm`` (default: the paper arm, tip links)."""
    model = _derived(arm)
    return {name: float(v) for name, v in zip(model.p_names, model.p_values)}


def manipulator_spec(
    arm: Manipulator | SerialChain | SymbolicModel | None = None,
    model_identifier: str = "ManipulatorPlant",
) -> ModelSpec:
    """The :class:`fmu_src.spec.ModelSpec` of the plant FMU.

    Parameters
    ----------
    arm
        A :class:`plant.Manipulator`, a :class:`plant.SerialChain` (``plant.robot("ur5")``)
        or a derived model (``plant.paper_arm()``); its values become the parameter
        defaults.  Default: the paper arm with tip masses.
    model_identifier
        The FMU's model identifier; it also prefixes the CasADi function names
        (``<id>_ode``, ``<id>_output``, ``<id>_initial_state``), which are C identifiers.

    Returns
    -------
    ModelSpec
        Parameters (all ``fixed``) in the order of ``p``; inputs ``tau[i]``;
        outputs ``q[i]``, ``qd[i]`` (causality output) and ``qdd[i]``,
        ``energy`` (local observables; ``qdd`` depends on ``tau``, direct
        feedthrough); states ``x[1..2n] = (q, qd)``.
    """
    model = _derived(arm)
    spatial = isinstance(model.manipulator, SerialChain)
    inputs, outputs, states, local = _variables(model, spatial)
    ode, output, initial_state = _functions(model, spatial, model_identifier)
    description, experiment, reason = _description(model, spatial)
    return ModelSpec(
        model_identifier=model_identifier,
        description=description,
        parameters=model.manipulator.parameters(),  # type: ignore[union-attr]
        inputs=inputs,
        outputs=outputs,
        states=states,
        ode=ode,
        output=output,
        initial_state=initial_state,
        local_outputs=local,
        default_max_internal_step=DEFAULT_MAX_INTERNAL_STEP,
        max_internal_step_reason=reason,
        default_step=experiment[0],
        default_stop_time=experiment[1],
    )


def _variables(model: SymbolicModel, spatial: bool) -> tuple[tuple[Variable, ...], tuple[Variable, ...],
                                                             tuple[Variable, ...], frozenset[str]]:
    """The plant FMU's inputs ``tau``, outputs ``q, qd`` (and the local ``qdd``, ``energy``),
    states ``x = (q, qd)``, and the names of the local outputs."""
    n = model.n
    signals = {sg.name: sg for sg in model.manipulator.signals()}  # type: ignore[union-attr]
    inputs = tuple(
        Variable(sg.name, start=sg.start, unit=sg.unit, description=sg.description, variability="continuous")
        for sg in signals.values() if sg.causality == "input"
    )
    outputs = (
        *(Variable(sg.name, unit=sg.unit, description=sg.description, variability="continuous")
          for sg in signals.values() if sg.causality == "output"),
        *(Variable(f"qdd[{k}]", unit=_qdd_unit(model, k), description=f"{'' if spatial else 'angular '}"
                   f"acceleration of joint {k} (depends on tau: direct feedthrough)", variability="continuous")
          for k in range(1, n + 1)),
        Variable("energy", unit="J", description="mechanical energy T + V (V = 0 at the base height)",
                 variability="continuous"),
    )
    states = tuple(
        Variable(f"x[{i + 1}]", unit=signals[f"{'q' if i < n else 'qd'}[{i % n + 1}]"].unit,
                 description=f"state {'q' if i < n else 'qd'}[{i % n + 1}]", variability="continuous")
        for i in range(2 * n)
    )
    local = frozenset([f"qdd[{k}]" for k in range(1, n + 1)] + ["energy"])
    return inputs, outputs, states, local


def _functions(model: SymbolicModel, spatial: bool,
               model_identifier: str) -> tuple[casadi.Function, casadi.Function, casadi.Function]:
    """The held-input ODE of eq. (1) as ``<id>_ode``, ``<id>_output`` and ``<id>_initial_state``.

    .. math::

        \\dot x = (\\dot q,\\; \\ddot q(t, q, \\dot q, \\tau, p)), \\quad
        y = (q, \\dot q, \\ddot q, E), \\quad x(0) = (q_0, \\dot q_0)
    """
    n = model.n
    t, p = model.t, model.p
    x = casadi.vertcat(model.q, model.qd)
    u = model.tau
    qdd = model.qdd_expr if spatial else forward_dynamics_expr(model)
    xdot = casadi.vertcat(model.qd, qdd)
    y = casadi.vertcat(model.q, model.qd, qdd, model.energy_expr)
    names = list(model.p_names)
    x0 = casadi.vertcat(*[p[names.index(f"q0[{k}]")] for k in range(1, n + 1)],
                        *[p[names.index(f"qd0[{k}]")] for k in range(1, n + 1)])
    ode = casadi.Function(f"{model_identifier}_ode", [t, x, u, p], [xdot], ["t", "x", "u", "p"], ["xdot"])
    output = casadi.Function(f"{model_identifier}_output", [t, x, u, p], [y], ["t", "x", "u", "p"], ["y"])
    initial_state = casadi.Function(f"{model_identifier}_initial_state", [p], [x0], ["p"], ["x0"])
    return ode, output, initial_state


def _description(model: SymbolicModel, spatial: bool) -> tuple[str, tuple[float, float], str]:
    """The FMU's description, its DefaultExperiment ``(step, stop time)`` and the reason for its
    internal step: those of a spatial chain or of the planar arm."""
    n = model.n
    if spatial:
        description = (
            f"{n}-joint spatial manipulator {model.name}"
            f"{' (' + model.manipulator.source.split('/')[-1] + ')' if model.manipulator.source else ''}, "
            "eq. (1) of Vu Thi Yen (2022): M(q) qdd + C(q, qd) qd + G(q) + F(qd) + tau_d(t) = tau, M by composite "
            "rigid bodies, C qd + G by recursive Newton-Euler, qdd by L D L^T")
        return description, SPATIAL_DEFAULT_EXPERIMENT, SPATIAL_MAX_INTERNAL_STEP_REASON
    description = (
        f"{n}-link planar manipulator in a vertical plane ({model.name}), eq. (1) of Vu Thi Yen "
        "(2022): M(q) qdd + C(q, qd) qd + G(q) + F(qd) + tau_d(t) = tau, derived from its Lagrangian")
    return description, DEFAULT_EXPERIMENT, MAX_INTERNAL_STEP_REASON


def _qdd_unit(model: SymbolicModel, k: int) -> str:
    chain = model.manipulator
    return chain.joints[k - 1].units["qdd"] if isinstance(chain, SerialChain) else "rad/s2"
