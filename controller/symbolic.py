"""Turn a controller law into the held-input ODE functions an FMU hosts.

Every controller is ``xdot = f(t, x, u, p)``, ``y = g(t, x, u, p)`` with
``u = (q, qd)`` and ``x`` the adaptive weights (empty for a static law).  A
law is a Python function ``law(t, x, u, p, n, m) -> (xdot, signals)`` on
CasADi SX symbols, where ``signals`` maps each :class:`Signal` name to its
expression; ``y`` stacks the signals in the order the law's signal table gives
(``tau`` first).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi

from controller import parameters, trajectory as trajectories
from controller.errors import ControllerError


@dataclass(frozen=True)
class Signal:
    """One (vector) entry of the controller output ``y``.

    Parameters
    ----------
    name
        Base name (``"tau"``, ``"z1"``, ``"W_norm_M"``).
    size
        ``"joint"`` (``n`` values, FMU names ``name[1]..name[n]``) or ``"scalar"``.
    unit, description
        For the FMU variable.
    """

    name: str
    size: str
    unit: str
    description: str

    def fmu_names(self, n: int) -> list[str]:
        """Structured FMU names of the entries."""
        if self.size == "scalar":
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(n)]


TAU = Signal("tau", "joint", "N.m", "Joint torque command (direct feedthrough from q, qd).")
Q_D = Signal("q_d", "joint", "rad", "Desired joint position q_d(t).")
Z1 = Signal("z1", "joint", "rad", "Tracking error z1 = q_d - q, eq. (5).")
Z2 = Signal("z2", "joint", "rad/s", "Second backstepping error z2 = alpha1 - qd, eq. (8).")
TAU_SMC = Signal("tau_smc", "joint", "N.m", "Robust term tau_SMC, eq. (37).")


@dataclass(frozen=True)
class ControllerFunctions:
    """The CasADi functions of one controller and the names of their entries.

    Attributes
    ----------
    ode, output, initial_state
        ``(t, x, u, p) -> xdot``, ``(t, x, u, p) -> y``, ``(p) -> x0``.
    states
        FMU names of the entries of ``x``, in order.
    signals
        The entries of ``y``, in order (``tau`` first).
    trajectory
        Where the desired trajectory comes from (:data:`controller.trajectory.TRAJECTORIES`):
        ``"paper"``, or ``"inputs"`` (``u = (q, qd, q_d, qd_d, qdd_d)``, and ``p`` without the
        ``traj_*`` parameters).
    law
        The law's model identifier, which names its parameter table
        (:func:`controller.parameters.table`); ``model_identifier`` is the FMU's, the law's
        with :data:`TRAJECTORY_INPUTS_SUFFIX` for trajectory inputs.
    """

    model_identifier: str
    n: int
    m: int
    ode: casadi.Function
    output: casadi.Function
    initial_state: casadi.Function
    states: tuple[str, ...]
    signals: tuple[Signal, ...]
    trajectory: str = "paper"
    law: str = ""

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The names of the parameter table's entries in ``p`` (``traj_*`` and the blend-in's
        left out for trajectory inputs, :data:`controller.trajectory.PAPER_ONLY`)."""
        return tuple(d.name for d in parameters.table(self.law or self.model_identifier)
                     if self.trajectory == "paper" or d.name not in trajectories.PAPER_ONLY)

    def output_names(self) -> list[str]:
        """FMU names of the entries of ``y``."""
        return [name for s in self.signals for name in s.fmu_names(self.n)]

    def output_slices(self) -> dict[str, slice]:
        """Signal name -> slice of ``y``."""
        out, k = {}, 0
        for s in self.signals:
            width = self.n if s.size == "joint" else 1
            out[s.name] = slice(k, k + width)
            k += width
        return out


#: The suffix of the model identifier of a controller with trajectory inputs
#: (``ARNNController`` -> ``ARNNControllerTrajectoryInputs``).
TRAJECTORY_INPUTS_SUFFIX = "TrajectoryInputs"


def _law_parameters(model_identifier: str, p: casadi.SX, n: int, m: int) -> casadi.SX:
    """The law's full parameter vector from the FMU's ``p`` of a controller with trajectory
    inputs: the ``traj_*`` and blend-in entries (:data:`controller.trajectory.PAPER_ONLY`),
    absent from ``p``, are 0 (the law does not read them; with ``blend_time = 0`` nothing is
    blended, and the servo ARNN's command filter starts at rest, ``alpha1_c(0) = alpha1_c'(0) =
    0``, as no trajectory is known before the first sample)."""
    entries, k = [], 0
    for d in parameters.table(model_identifier):
        length = d.length(n, m)
        if d.name in trajectories.PAPER_ONLY:
            entries += [casadi.SX(0.0)] * length
        else:
            entries += [p[k + j] for j in range(length)]
            k += length
    return casadi.vertcat(*entries) if entries else casadi.SX(0, 1)


def build_functions(
    model_identifier: str,
    law: Callable,
    signals: tuple[Signal, ...],
    states: tuple[str, ...],
    n_parameters: int,
    n: int,
    m: int,
    initial_state: Callable | None = None,
    trajectory: str = "paper",
) -> ControllerFunctions:
    """Evaluate ``law`` on SX symbols and wrap it as named CasADi functions.

    The states start at zero (the adaptive weights), unless ``initial_state``,
    a function of the SX parameter vector ``p``, gives their start values.
    ``trajectory = "inputs"`` gives ``u`` the ``3 n`` trajectory inputs after ``q, qd`` and
    leaves the ``traj_*`` parameters out of ``p`` (:mod:`controller.trajectory`); ``law``
    then reads the trajectory from ``u``, and the signal ``q_d``, an input then, is no output.
    """
    trajectories.check(trajectory)
    law_identifier = model_identifier
    t = casadi.SX.sym("t")
    x = casadi.SX.sym("x", len(states))
    u = casadi.SX.sym("u", trajectories.input_count(n, trajectory))
    if trajectory == "paper":
        p = p_law = casadi.SX.sym("p", n_parameters)
    else:
        model_identifier += TRAJECTORY_INPUTS_SUFFIX
        n_traj = sum(d.length(n, m) for d in parameters.table(law_identifier)
                     if d.name in trajectories.PAPER_ONLY)
        p = casadi.SX.sym("p", n_parameters - n_traj)
        p_law = _law_parameters(law_identifier, p, n, m)
    xdot, values = law(t, x, u, p_law, n, m)
    if trajectory == "inputs":  # the desired position is an input then, not an output as well
        signals = tuple(s for s in signals if s.name != "q_d")
    missing = [s.name for s in signals if s.name not in values]
    if missing:
        raise ControllerError(f"{model_identifier}: the law gives no value for signals {missing}")
    y = casadi.densify(casadi.vertcat(*[values[s.name] for s in signals]))
    xdot = casadi.densify(casadi.reshape(xdot, len(states), 1))
    names_in = ["t", "x", "u", "p"]
    ode = casadi.Function(f"{model_identifier}_ode", [t, x, u, p], [xdot], names_in, ["xdot"])
    output = casadi.Function(f"{model_identifier}_output", [t, x, u, p], [y], names_in, ["y"])
    x0 = casadi.SX.zeros(len(states), 1) if initial_state is None else initial_state(p_law)
    initial_state = casadi.Function(
        f"{model_identifier}_initial_state", [p], [casadi.densify(x0)], ["p"], ["x0"]
    )
    return ControllerFunctions(model_identifier, n, m, ode, output, initial_state, states, signals,
                               trajectory, law_identifier)
