"""One closed loop, as data: the domain model the scenarios, the studies and the command line share.

A :class:`ClosedLoop` is a controller FMU against a plant FMU (by model identifier), the number
of joints ``n`` that sizes their connections (``q[1..n]``, ``qd[1..n]`` -> controller,
``tau[1..n]`` -> plant), the parameter values it sets on each, the tunable parameters the master
changes during a run (:class:`~cosim.master.events.ParameterEvent`), and optionally a step of
its own and a servo-rate design of the controller's gains.  Nothing here runs anything: a
scenario (:mod:`cosim.experiments.scenarios`) lists loops and compares them, a step-size study
(:mod:`cosim.studies`) crosses them with variations and steps.

A loop may also run as one FMU (``one_fmu``): the plant and the controller built as one
closed-loop FMU (:mod:`fmu_src.closed_loop`, :func:`~cosim.registry.loop_identifier`), which the
master runs as its one member :data:`ROBOT`, no connections, its control period ``h_control``
the run's step.  The loop then maps the two-FMU names onto it
(:meth:`~cosim.experiments.closed_loop.ClosedLoop.member_parameters`,
:meth:`~cosim.experiments.closed_loop.ClosedLoop.member_signal`), so its parameters, events and
records read as the two FMUs'.

A loop is plain, immutable, picklable data (its parameter values are ``(name, value)`` pairs in
the order given), so a study can hash it into a cache key and send it to other processes.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

from cosim.errors import ScenarioError
from cosim.master.connections import Connection, connect_vectors
from cosim.master.events import ParameterEvent
from cosim.registry import PLANT, loop_identifier

#: Number of joints of the paper's arm.
N_JOINTS = 3
#: The paper's disturbance amplitude (N m): ``tau_d = 2 sin t`` on every joint.
DISTURBANCE = 2.0
#: The instance name of the closed-loop FMU in a one-FMU run.
ROBOT = "robot"



def loop_connections(n: int = N_JOINTS) -> list[Connection]:
    """The closed loop: plant ``q, qd`` -> controller ``q, qd``; controller ``tau`` -> plant ``tau``."""
    return connect_vectors("plant", "controller", ("q", "qd"), n) + connect_vectors("controller", "plant", ("tau",), n)


def disturbance_parameters(on: bool, amplitude: float = DISTURBANCE, n: int = N_JOINTS) -> dict[str, float]:
    """Plant parameters switching ``tau_d = d_amp sin(d_omega t)`` on (paper: 2 N m) or off."""
    return {f"d_amp[{i}]": (amplitude if on else 0.0) for i in range(1, n + 1)}


@functools.lru_cache(maxsize=None)
def servo_design_parameters(controller: str, h: float) -> dict[str, float]:
    """FMU parameter values of ``controller``'s servo-rate design for period ``h``
    (:func:`controller.servo.servo_parameters` with the paper arm's torque limits), computed once."""
    from controller.parameters import parameter_values  # the design needs the controller package
    from controller.servo import servo_parameters

    return parameter_values(controller, **servo_parameters(h, controller=controller))


def _pairs(values) -> tuple[tuple[str, float], ...]:
    """Parameter values as ``(name, value)`` pairs in the order given (a mapping is accepted)."""
    items = values.items() if isinstance(values, Mapping) else (values or ())
    return tuple((str(k), float(v)) for k, v in items)


@dataclass(frozen=True)
class ClosedLoop:
    """One closed loop: a controller FMU against a plant FMU.

    Parameters
    ----------
    key
        Short identifier, used in file names and tables (``"arnn_dist"``).
    label
        Legend text (``"ARNN"``).
    controller
        Model identifier of the controller FMU (a controller of :mod:`cosim.registry`, or any
        identifier a study's FMU mapping holds).
    plant
        Model identifier of the plant FMU (default the paper's arm, ``"ManipulatorPlant"``).
    n_joints
        Number of joints ``n`` of the connections.
    disturbance
        ``True``/``False`` switch the plant's ``tau_d`` on/off (``d_amp[i]``); ``None`` keeps the
        plant FMU's own value.
    plant_parameters, controller_parameters
        FMU parameter values (FMU variable names), a mapping or ``(name, value)`` pairs; applied
        after the disturbance and the servo design.
    events
        Tunable parameters the master changes during a run (a payload step).
    h
        The loop's own communication step (s), instead of the scenario's or the command line's:
        the paper's law beside the servo design needs its own.
    servo_design
        The controller's gains come from :func:`controller.servo.servo_parameters` for the
        sampling period ``servo_design`` (s) and the paper arm's torque limits.
    one_fmu
        Run the plant and the controller as one closed-loop FMU (module docstring): the same
        loop, the master's Gauss-Seidel exchange inside it.
    """

    key: str
    label: str
    controller: str
    plant: str = PLANT.identifier
    n_joints: int = N_JOINTS
    disturbance: bool | None = None
    plant_parameters: tuple[tuple[str, float], ...] = ()
    controller_parameters: tuple[tuple[str, float], ...] = ()
    events: tuple[ParameterEvent, ...] = ()
    h: float | None = None
    servo_design: float | None = None
    one_fmu: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "plant_parameters", _pairs(self.plant_parameters))
        object.__setattr__(self, "controller_parameters", _pairs(self.controller_parameters))
        object.__setattr__(self, "events", tuple(self.events))
        if not self.key or "/" in self.key:
            raise ScenarioError(f"closed loop key {self.key!r} must be a non-empty name without '/'")
        if isinstance(self.n_joints, bool) or int(self.n_joints) != self.n_joints or self.n_joints < 1:
            raise ScenarioError(f"closed loop {self.key!r}: n_joints must be a positive integer, not {self.n_joints!r}")
        bad = [e for e in self.events if not isinstance(e, ParameterEvent)]
        if bad:
            raise ScenarioError(f"closed loop {self.key!r}: events must be cosim.ParameterEvent objects, not {bad[0]!r}")

    def members(self) -> dict[str, str]:
        """Instance name -> model identifier of the FMUs the loop couples (one closed-loop FMU,
        :data:`ROBOT`, for ``one_fmu``)."""
        if self.one_fmu:
            return {ROBOT: loop_identifier(self.controller, self.plant)}
        return {"plant": self.plant, "controller": self.controller}

    def connections(self) -> list[Connection]:
        """The loop's connections (:func:`loop_connections` for its ``n``; none for ``one_fmu``)."""
        return [] if self.one_fmu else loop_connections(self.n_joints)

    def member_parameters(self, values: Mapping[str, Mapping[str, float]], h: float) -> dict[str, dict[str, float]]:
        """``values`` (``{"plant": {...}, "controller": {...}}``, as :meth:`parameters`) for the
        members: the same for two FMUs; for ``one_fmu`` the closed-loop FMU's names
        (``plant.m[3]``, ``controller.L2[1]``) and its control period ``h_control = h``."""
        if not self.one_fmu:
            return {inst: dict(v) for inst, v in values.items()}
        return {ROBOT: {**{f"{inst}.{k}": v for inst, vs in values.items() for k, v in vs.items()}, "h_control": h}}

    def member_signal(self, name: str) -> str:
        """The members' name of the two-FMU signal ``name`` (``"plant.q[1]"``): itself for two
        FMUs; for ``one_fmu`` the exchanged signals (``q``, ``qd``, ``tau``) under their own name,
        ``robot.q[1]``, the others under their component, ``robot.controller.z1[1]``."""
        if not self.one_fmu:
            return name
        inst, var = name.split(".", 1)
        exchanged = {c.src_var for c in loop_connections(self.n_joints)}
        return f"{ROBOT}.{var}" if var in exchanged else f"{ROBOT}.{inst}.{var}"

    def parameters(self) -> dict[str, dict[str, float]]:
        """``{"plant": {...}, "controller": {...}}`` for :class:`cosim.master.cosimulation.CoSimulation`."""
        disturbance = {} if self.disturbance is None else disturbance_parameters(self.disturbance, n=self.n_joints)
        designed = servo_design_parameters(self.controller, self.servo_design) if self.servo_design else {}
        return {
            "plant": {**disturbance, **dict(self.plant_parameters)},
            "controller": {**designed, **dict(self.controller_parameters)},
        }

    def events_until(self, t_stop: float) -> list[ParameterEvent]:
        """The events of a run stopped at ``t_stop`` (a shortened run stops before some), on the
        closed-loop FMU's parameter (``plant.payload``) for ``one_fmu``."""
        events = [e for e in self.events if e.time <= t_stop]
        if self.one_fmu:
            return [ParameterEvent(e.time, ROBOT, f"{e.instance}.{e.name}", e.value) for e in events]
        return events
