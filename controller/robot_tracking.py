"""A 6- or 7-axis arm tracking a smooth joint-space reference at a servo rate: the scenario as data.

What the robot scenario of the paper's controllers is, for any :class:`plant.SerialChain`
(``plant.robot("ur5")``, ``plant.robot("panda")``, ``plant.from_urdf(path)``):

* the reference :func:`controller.trajectory.within_limits`: every joint swings about the middle
  of its range with 20 % of its half-range, at the paper's frequencies slowed to half the joint's
  velocity limit, starting at rest (the arm starts there, ``q0 = q_d(0)``, ``qd0 = 0``);
* the servo-rate designs of :func:`controller.servo.servo_parameters` for the communication
  step ``h`` (default 1 ms, a 1 kHz joint controller), with the URDF's effort limits as the
  actuator limits and ``joint_scaling=True`` (per-joint gains, the networks' inputs scaled to
  the reference): the ARNN (``ARNNServoController``), PD (``PDServoController``) and the
  exact-model backstepping (``BacksteppingServoController``);
* a payload step at the tool frame: :data:`PAYLOAD` kg set by the master on the plant's
  tunable ``payload`` at :data:`PAYLOAD_TIME`, unknown to every controller (the backstepping's
  model is the arm without it);
* no disturbance ``tau_d`` (the URDF gives none; the paper's ``2 sin t`` N m is a planar arm's
  number), 10 s, metrics after :data:`TRANSIENT`.

Numbers the scenario chooses, and why:

``PAYLOAD = 2 kg``
    Within the rated payload of both named arms (UR5: 5 kg, Panda: 3 kg, the makers' data
    sheets; the URDF files hold no rated payload): on the UR5 it adds up to 16 N m to the
    shoulder's gravity torque (59 N m without), on the Panda 7 N m to joint 4's (23 N m).
``PAYLOAD_TIME = 5 s``
    As in the paper arm's ``payload`` scenario: after the networks' start-up, with 5 s left to
    see them recover.
``TRANSIENT = 2 s``
    As the paper's scenarios.

:func:`tracking_scenario` returns it as a :class:`RobotTracking`, whose fields are what the
master needs (:class:`cosim.master.cosimulation.CoSimulation`: FMU parameters per instance, the
payload as a ``(time, instance, name, value)`` event) and whose :meth:`RobotTracking.specs`
builds the FMUs' specs with the designed values as their start values.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

#: The payload at the tool frame (kg) (module docstring).
PAYLOAD = 2.0
#: When the payload appears (s) (module docstring).
PAYLOAD_TIME = 5.0
#: Communication step (s): a 1 kHz joint controller.
H = 1e-3
#: Stop time (s).
T_STOP = 10.0
#: Start of the metrics' window (s), as in the paper's scenarios.
TRANSIENT = 2.0
#: The share of each joint's half-range the reference covers.
RANGE_FRACTION = 0.2
#: The largest share of each joint's velocity limit the reference reaches.
SPEED_FRACTION = 0.5
#: The controllers of the scenario: the ARNN's servo design and the two baselines re-tuned for ``h``.
CONTROLLERS = ("ARNNServoController", "PDServoController", "BacksteppingServoController")


@dataclass(frozen=True)
class RobotTracking:
    """The robot scenario for one arm (module docstring).

    Attributes
    ----------
    chain
        The arm, starting at the reference's start (``q0 = q_d(0)``, ``qd0 = 0``).
    model
        Its derived model (:func:`plant.derive_model`), the backstepping's model.
    h, t_stop, transient
        Communication step, stop time and start of the metrics' window (s).
    trajectory
        The ``traj_*`` values every controller gets (:func:`controller.trajectory.within_limits`).
    plant_parameters
        Plant FMU parameter values: the start state, no disturbance, no payload at ``t = 0``.
    controllers
        Model identifier -> FMU parameter values of its design.
    payload_event
        ``(time, "plant", "payload", mass)``: the payload step, set by the master.
    """

    chain: object
    model: object
    h: float
    t_stop: float
    transient: float
    trajectory: Mapping[str, tuple[float, ...]]
    plant_parameters: Mapping[str, float]
    controllers: Mapping[str, Mapping[str, float]]
    payload_event: tuple[float, str, str, float]
    designs: Mapping[str, Mapping[str, object]] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.chain.n

    @property
    def tau_max(self) -> tuple[float, ...]:
        """The actuator limits the controllers saturate at: the URDF's effort limits."""
        return self.chain.tau_max

    def parameter_set(self, controller: str):
        """The :class:`controller.parameters.ParameterSet` of ``controller``'s design."""
        from controller.parameters import ParameterSet

        m = 5 if controller.startswith("ARNN") else 1
        return ParameterSet.default(controller, self.n, m).replace(**self.designs[controller])

    def parameters(self, controller: str) -> dict[str, dict[str, float]]:
        """``{"plant": ..., "controller": ...}`` for :class:`cosim.master.cosimulation.CoSimulation`."""
        return {"plant": dict(self.plant_parameters), "controller": dict(self.controllers[controller])}

    def specs(self, controllers: tuple[str, ...] = CONTROLLERS, plant_identifier: str | None = None) -> dict:
        """``{"plant": ModelSpec, controller: ModelSpec, ...}``: the plant FMU of the arm (model
        identifier ``plant_identifier``, default ``ManipulatorPlant_<name>``) and the controllers
        with their designs as start values (:func:`controller.fmu_spec.controller_spec`)."""
        from controller.fmu_spec import controller_spec
        from plant.fmu_spec import manipulator_spec

        ident = plant_identifier or f"ManipulatorPlant_{_identifier(self.chain.name)}"
        out = {"plant": manipulator_spec(self.chain, model_identifier=ident)}
        for c in controllers:
            out[c] = controller_spec(c, params=self.parameter_set(c), arm=self.model)
        return out


def _identifier(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in str(name))


def tracking_scenario(arm, h: float = H, payload: float = PAYLOAD, payload_time: float = PAYLOAD_TIME,
                      t_stop: float = T_STOP, fraction: float = RANGE_FRACTION,
                      controllers: tuple[str, ...] = CONTROLLERS) -> RobotTracking:
    """The robot scenario of ``arm`` (module docstring).

    Parameters
    ----------
    arm
        A :class:`plant.SerialChain` (or a robot name of :func:`plant.robot_names`).
    h
        Communication step the controllers are designed for (s).
    payload, payload_time
        The payload step at the tool frame (kg, s); ``payload = 0``: none.
    t_stop
        Stop time (s), a multiple of ``h``, after ``payload_time``.
    fraction
        The share of each half-range the reference covers (:func:`controller.trajectory.within_limits`).
    controllers
        Which designs to make (:data:`CONTROLLERS`, or a subset).

    Raises
    ------
    controller.errors.ParameterError
        A joint without an effort limit (give the chain one), or values out of range.
    """
    import plant
    from controller.errors import ParameterError
    from controller.parameters import parameter_values
    from controller.servo import servo_parameters
    from controller.trajectory import start_position, within_limits

    chain = plant.robot(arm) if isinstance(arm, str) else arm
    if not isinstance(chain, plant.SerialChain):
        raise ParameterError(f"tracking_scenario needs a plant.SerialChain or a robot name, not {arm!r}")
    if chain.tau_max is None:
        raise ParameterError(f"{chain.name}: a joint has no effort limit, so the controllers have no actuator "
                             "limits to respect; give every joint an <limit effort=...> in the URDF")
    if not (payload >= 0 and 0 < payload_time < t_stop):
        raise ParameterError(f"payload = {payload!r} kg at {payload_time!r} s: give a mass >= 0 and a time in "
                             f"(0, t_stop = {t_stop!r} s)")
    unknown = sorted(set(controllers) - set(CONTROLLERS))
    if unknown:
        raise ParameterError(f"tracking_scenario: no design for {unknown}; choose from {CONTROLLERS}")
    trajectory = within_limits(chain, fraction, SPEED_FRACTION)
    q0 = start_position(trajectory)
    chain = chain.with_values(q0=q0, qd0=0.0, payload=0.0, d_amp=0.0)
    model = plant.derive_model(chain)
    designs, values = {}, {}
    for c in controllers:
        designs[c] = servo_parameters(h, arm=model, controller=c, trajectory=trajectory, joint_scaling=True)
        values[c] = parameter_values(c, chain.n, 5 if c.startswith("ARNN") else 1, **designs[c])
    n = chain.n
    plant_values = {**{f"q0[{k}]": q0[k - 1] for k in range(1, n + 1)},
                    **{f"qd0[{k}]": 0.0 for k in range(1, n + 1)},
                    **{f"d_amp[{k}]": 0.0 for k in range(1, n + 1)}, "payload": 0.0}
    return RobotTracking(
        chain=chain, model=model, h=float(h), t_stop=float(t_stop), transient=TRANSIENT,
        trajectory=MappingProxyType(dict(trajectory)), plant_parameters=MappingProxyType(plant_values),
        controllers=MappingProxyType({c: MappingProxyType(v) for c, v in values.items()}),
        payload_event=(float(payload_time), "plant", "payload", float(payload)),
        designs=MappingProxyType({c: MappingProxyType(d) for c, d in designs.items()}),
    )
