"""The paper's simulation cases as data.

A :class:`Scenario` is a list of closed loops (:class:`~cosim.experiments.closed_loop.ClosedLoop`:
one controller FMU against the plant FMU, with or without the disturbance) plus the stepping and
metric settings.  Nothing here runs anything; :mod:`cosim.commands.run` and
:func:`cosim.experiments.experiment.run_scenarios` do.

=============  ============================================================  =========================
scenario       runs                                                          paper
=============  ============================================================  =========================
``fig4``       ARNN and RBFNN [3], both with the disturbance                 Figure 4
``fig5``       ARNN with and without the disturbance                         Figure 5
``baselines``  exact-model backstepping (law (18)) and PD, with disturbance  (the project's baselines)
``payload``    all four, with the disturbance; +1.6 kg at the tip at 5 s     "parameter variation"
``mismatch``   all four, with the disturbance; masses, friction +30 %        "parameter variation"
``servo``      ARNN, PD, backstepping designed for 1 ms; paper's law         (the project's variant)
``matched``    ``fig4`` with matched initial conditions, beside the ARNN     (the start-up's cause)
               with the paper's
``one_fmu``    the servo ARNN with the payload step, as two FMUs and as one  (the closed-loop FMU)
               closed-loop FMU (``ClosedLoop.one_fmu``)
=============  ============================================================  =========================

``one_fmu``
    The servo ARNN at 1 ms with the disturbance and the ``payload`` scenario's step, run as the
    plant's and the controller's FMUs and as their one closed-loop FMU
    (:mod:`fmu_src.closed_loop`, the master's Gauss-Seidel loop inside): the two rows of its table
    are the same loop, so they are equal, bit for bit in every recorded signal (a test checks it).
    Every communication point is recorded (``record_every = 1``): the one FMU has no connections,
    so the master's every-step torque window has nothing to summarise there, and its torque
    metrics come from the recorded samples, which are all of them (the same values as the two
    FMUs' window; the RMS and the total variation summed in another order, equal to rounding).
``matched``
    The paper's initial state ``q(0) = (0.1, 0, -0.1)``, ``qd(0) = 0`` is off the reference
    ``q_d(0) = 0``, ``q_d'(0) = (1.5, 1, 1.5)`` rad/s, so the law starts from
    ``z2(0) = q_d'(0) + L1 z1(0) - qd(0) = (-6.5, 1, 9.5)`` rad/s and
    ``alpha1'(0) = q_d''(0) + L1 (q_d'(0) - qd(0)) = (120, 80, 120)`` rad/s^2: the weight law (38)
    drives ``W_M`` at ``k_M Xi alpha1'_j z2_k``, some 1e4 per second, and ``Mhat alpha1'`` asks for
    about 5e4 N m within milliseconds.  The ``matched`` scenario starts the plant on the reference,
    ``q(0) = q_d(0)``, ``qd(0) = q_d'(0)`` (:func:`matched_initial_state`), so ``z1(0) = z2(0) = 0``
    and ``alpha1'(0) = q_d''(0) = 0``: the same loops, without the start-up peak.  ``arnn_dist`` (the
    paper's start) runs beside them, so one table shows both peaks.

``servo``
    A real joint controller samples at 1-8 kHz and its torque is bounded: the paper's law is
    stable only below about 36 us and asks for 5e4 N m in its first millisecond.  The ARNN's
    servo-rate techniques (command filter, smooth projection, saturation at the arm's limits
    ``plant.paper.PAPER_TORQUE_LIMITS`` with conditional adaptation, boundary layer) and gains
    designed for the sampling period come from :func:`controller.servo.servo_parameters` for
    h = 1 ms; PD and exact-model backstepping get the same design rule for their gains and the
    same limits.  The paper's law runs beside them at its own stable step (a run's ``h``).

The two parameter-variation scenarios change the *plant* while every controller keeps its
nominal settings: the exact-model backstepping then uses the nominal model, so it shows what model
error costs a law that relies on the model, and the learning controllers have to adapt.

``payload``
    A point mass of 1.6 kg (the last link's own mass: the payload doubles it) appears at the tip
    of the last link at t = 5 s, set by the master on the plant's tunable ``payload`` parameter
    between two steps (:class:`cosim.master.events.ParameterEvent`).  5 s is after every
    controller's transient and leaves 5 s to recover.
``mismatch``
    Every link mass and the Coulomb friction amplitude are 30 % larger than the controllers
    assume, from t = 0: the size of the uncertainty the paper's robustness argument has to cover
    (a payload-and-wear figure, not a number of the paper's, which gives none).

Every run uses the paper's section-4 values (plant: ``plant.fmu_spec``;
controllers: ``controller.parameters``), the desired trajectory
``q_d = (sin 1.5t, 0.5 sin 2t, sin 1.5t)`` and ``q(0) = (0.1, 0, -0.1)``.
"With the disturbance" is the plant's ``tau_d = 2 sin(t)`` on every joint
(``d_amp[i] = 2``); "without" sets ``d_amp[i] = 0``.

Numbers the paper leaves out, and the choices made here:

``t_stop = 10 s``
    The paper's plots appear to cover about 10 s: 2.4 periods of the
    slowest reference component (1.5 rad/s) and 1.6 periods of the
    disturbance (1 rad/s), long enough to see the errors converge and the
    adaptation settle.
``h = 1e-5 s`` (:data:`DEFAULT_H`)
    The communication step, which is the controller's sampling period.
    Found by measurement: ``benchmarks/cosim_stable_step.py`` runs every
    scenario run on the monolithic sampled reference for the full 10 s at
    h = 1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 4e-5, 2.5e-5, 2e-5, 1e-5 (stable: no
    value beyond 1e6 and max ``|e|`` after the transient below 0.05 rad):

    =========================  =========================  ========================
    run                        largest stable h measured  first diverging h
    =========================  =========================  ========================
    ARNN (with/without tau_d)  2.5e-5 s                   4e-5 s (at t = 0.6 ms)
    RBFNN [3]                  5e-4 s                     1e-3 s (at t = 0.19 s)
    backstepping, PD           5e-4 s                     1e-3 s (error > 0.3 rad)
    =========================  =========================  ========================

    The ARNN's limit is set by its start-up: the ``Mhat alpha1'`` term,
    ``alpha1' = q_d'' + L1 (q_d' - qd)``, is an extra, adaptive velocity
    gain (``L1 Mhat``) that grows while the weights adapt to the large initial
    ``alpha1'``; with L1 = 80 and L2 = 60 the sampled loop blows up within the
    first millisecond for h >= 4e-5 s.  The default 1e-5 s is a factor 2.5
    below the largest stable step and 4 below the first diverging one (a
    margin for changed parameters), and converged: max ``|e|`` after the
    transient differs from the h = 2e-5 s value by 0.5 % (0.01014 vs 0.01019
    rad for joint 1 of the ARNN).
``transient = 2 s`` (:data:`TRANSIENT`)
    Metrics "after the transient" use t >= 2 s.  The initial error
    (e(0) = -0.1 rad on joint 1, +0.1 rad on joint 3) decays with the backstepping time
    constant 1/L1 = 12.5 ms, and the weakly damped start-up oscillation of
    the RBFNN and PD runs has died out by about 1 s (see the error figures);
    2 s leaves a factor 2 of margin, so what remains is the steady tracking
    error (disturbance, friction, unlearned dynamics).
``record_every = 100``
    Record every 100th communication point (1 ms at the default h): 10 001
    rows per run, fine enough for the figures and the tracking errors.  The torque metrics
    (peak, RMS and chattering after the transient) do not depend on it: the master summarises
    the torque at every step (see :mod:`cosim.experiments.metrics`).
``e_band = 0.02 rad`` (:data:`E_BAND`)
    The band of the convergence time (the first time after which ``|e|`` stays inside it): twice
    the largest error the ARNN keeps after the transient on the paper's trajectory (about
    0.01 rad on joint 1), so a controller that tracks as well as the ARNN converges, and one whose
    error stays larger than that does not.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType

from cosim import registry
from cosim.errors import ScenarioError
from cosim.experiments.closed_loop import (
    N_JOINTS, ClosedLoop, disturbance_parameters, loop_connections, servo_design_parameters,
)
from cosim.master.events import ParameterEvent
from cosim.registry import ARNN, BACKSTEPPING, PD, RBFNN

__all__ = [
    "ARNN_DIST", "ARNN_MATCHED", "ARNN_NODIST", "ARNN_PAPER_REFERENCE", "ARNN_SERVO", "ARNN_SERVO_PAYLOAD",
    "ARNN_SERVO_PAYLOAD_ONE_FMU", "BACKSTEPPING_DIST", "BACKSTEPPING_SERVO",
    "BOUND", "DEFAULT_H", "E_BAND", "MISMATCH", "MISMATCH_RUNS", "N_JOINTS", "PAYLOAD_RUNS", "PAYLOAD_STEP",
    "PD_DIST", "PD_SERVO", "RBFNN_DIST", "RBFNN_MATCHED", "RECORD_EVERY", "SCENARIOS", "SERVO_H", "Scenario", "TRANSIENT",
    "T_STOP", "disturbance_parameters", "get_scenario", "loop_connections", "matched_initial_state",
    "mismatch_parameters",
    "record_names", "servo_design_parameters",
]

#: Default communication step (s); measured, see the module docstring.
DEFAULT_H = 1e-5
#: Default stop time (s).
T_STOP = 10.0
#: Start of the "after the transient" window of the metrics (s).
TRANSIENT = 2.0
#: Recording stride (communication points).
RECORD_EVERY = 100
#: Divergence bound on any connected or recorded value.
BOUND = 1e6
#: Convergence band of the tracking error (rad); see the module docstring.
E_BAND = 0.02


@dataclass(frozen=True)
class Scenario:
    """A set of closed loops (its *runs*) compared in one figure set and one metric table."""

    name: str
    title: str
    description: str
    runs: tuple[ClosedLoop, ...]
    t_stop: float = T_STOP
    h: float = DEFAULT_H
    transient: float = TRANSIENT
    record_every: int = RECORD_EVERY
    bound: float = BOUND
    n_joints: int = N_JOINTS
    e_band: float = E_BAND


ARNN_DIST = ClosedLoop("arnn_dist", ARNN.label, ARNN.identifier, disturbance=True)
ARNN_NODIST = ClosedLoop("arnn_nodist", f"{ARNN.label} without disturbance", ARNN.identifier, disturbance=False)
RBFNN_DIST = ClosedLoop("rbfnn_dist", RBFNN.label, RBFNN.identifier, disturbance=True)
BACKSTEPPING_DIST = ClosedLoop("backstepping_dist", BACKSTEPPING.label, BACKSTEPPING.identifier, disturbance=True)
PD_DIST = ClosedLoop("pd_dist", PD.label, PD.identifier, disturbance=True)

#: The payload step of the ``payload`` scenario: time (s), mass (kg).
PAYLOAD_STEP = (5.0, 1.6)
#: The factor on every mass and on the friction in the ``mismatch`` scenario.
MISMATCH = 1.3


def mismatch_parameters(factor: float = MISMATCH, link_model: str = "tip") -> dict[str, float]:
    """Plant parameters of the paper's arm with every link mass and the Coulomb friction times ``factor``.

    ``link_model="rod"``: the arm of uniform rods (:func:`plant.paper_manipulator`), whose inertias
    ``I_c = m l^2 / 12`` grow with the masses; the tip arm's are 0.
    """
    from plant.paper import paper_manipulator  # the arm's data, only for this scenario

    arm = paper_manipulator(link_model)
    out = {f"m[{k}]": factor * link.m for k, link in enumerate(arm.links, start=1)}
    out.update({f"F_c[{k}]": factor * f for k, f in enumerate(arm.F_c, start=1)})
    if link_model != "tip":
        out.update({f"r_c[{k}]": link.r_c for k, link in enumerate(arm.links, start=1)})
        out.update({f"I_c[{k}]": factor * link.I_c for k, link in enumerate(arm.links, start=1)})
    return out


def matched_initial_state(n: int = N_JOINTS) -> dict[str, float]:
    """Plant parameters ``q0[i] = q_d,i(0)``, ``qd0[i] = q_d,i'(0)``: the plant starts on the
    controllers' default reference ``q_d = o + a sin(w t + phi)`` (``controller.parameters``)."""
    import math

    from controller.parameters import TRAJ_AMPLITUDE, TRAJ_OFFSET, TRAJ_OMEGA, TRAJ_PHASE

    o, a, w, ph = (d.default(n, 1) for d in (TRAJ_OFFSET, TRAJ_AMPLITUDE, TRAJ_OMEGA, TRAJ_PHASE))
    out = {f"q0[{i}]": o[i - 1] + a[i - 1] * math.sin(ph[i - 1]) for i in range(1, n + 1)}
    out.update({f"qd0[{i}]": a[i - 1] * w[i - 1] * math.cos(ph[i - 1]) for i in range(1, n + 1)})
    return out


def _variation_runs(suffix: str, label: str, **kw) -> tuple[ClosedLoop, ...]:
    return tuple(ClosedLoop(f"{base.key.removesuffix('_dist')}_{suffix}", f"{base.label}, {label}", base.controller,
                            disturbance=True, **kw)
                 for base in (ARNN_DIST, RBFNN_DIST, BACKSTEPPING_DIST, PD_DIST))


PAYLOAD_RUNS = _variation_runs("payload", f"+{PAYLOAD_STEP[1]:g} kg at {PAYLOAD_STEP[0]:g} s",
                               events=(ParameterEvent(PAYLOAD_STEP[0], "plant", "payload", PAYLOAD_STEP[1]),))
MISMATCH_RUNS = _variation_runs("mismatch", f"masses, friction +{(MISMATCH - 1) * 100:.0f} %",
                                plant_parameters=mismatch_parameters())

ARNN_MATCHED = ClosedLoop("arnn_matched", f"{ARNN.label}, matched start", ARNN.identifier,
                          disturbance=True, plant_parameters=matched_initial_state())
RBFNN_MATCHED = ClosedLoop("rbfnn_matched", f"{RBFNN.label}, matched start", RBFNN.identifier,
                           disturbance=True, plant_parameters=matched_initial_state())

#: The sampling period of the servo scenario (s): a 1 kHz joint controller.
SERVO_H = 1e-3
ARNN_SERVO = ClosedLoop("arnn_servo", f"{ARNN.label}, servo design at {SERVO_H * 1e3:g} ms",
                        registry.ARNN_SERVO.identifier, disturbance=True, servo_design=SERVO_H)
PD_SERVO = ClosedLoop("pd_servo", f"{PD.label}, re-tuned for {SERVO_H * 1e3:g} ms", registry.PD_SERVO.identifier,
                      disturbance=True, servo_design=SERVO_H)
BACKSTEPPING_SERVO = ClosedLoop("backstepping_servo", f"backstepping, re-tuned for {SERVO_H * 1e3:g} ms",
                                registry.BACKSTEPPING_SERVO.identifier, disturbance=True, servo_design=SERVO_H)
#: The servo ARNN with the payload step, as two FMUs and as one closed-loop FMU (``one_fmu``).
ARNN_SERVO_PAYLOAD = ClosedLoop("arnn_servo_payload", f"{ARNN.label}, servo design, +{PAYLOAD_STEP[1]:g} kg at "
                                f"{PAYLOAD_STEP[0]:g} s", registry.ARNN_SERVO.identifier, disturbance=True,
                                servo_design=SERVO_H, events=PAYLOAD_RUNS[0].events)
ARNN_SERVO_PAYLOAD_ONE_FMU = replace(ARNN_SERVO_PAYLOAD, key="arnn_servo_payload_one_fmu",
                                     label=f"{ARNN_SERVO_PAYLOAD.label}, one FMU", one_fmu=True)
ARNN_PAPER_REFERENCE = ClosedLoop("arnn_paper_1e-5", f"{ARNN.label}, paper's law at h = {DEFAULT_H:g} s",
                                  ARNN.identifier, disturbance=True, h=DEFAULT_H)

#: The paper's scenarios by name (the table of the module docstring).
SCENARIOS: Mapping[str, Scenario] = MappingProxyType({
    "fig4": Scenario(
        "fig4", "Figure 4: ARNN vs RBFNN [3]",
        "ARNN against the RBFNN of [3] (Lewis form), both with the disturbance tau_d = 2 sin t.",
        (ARNN_DIST, RBFNN_DIST),
    ),
    "fig5": Scenario(
        "fig5", "Figure 5: ARNN with and without disturbance",
        "The ARNN with the disturbance tau_d = 2 sin t and without it.",
        (ARNN_DIST, ARNN_NODIST),
    ),
    "baselines": Scenario(
        "baselines", "Baselines: exact-model backstepping and PD",
        "Law (18) with the true M, C, G, F (an upper bound on what the networks can learn) and the "
        "PD part of law (33) alone, with the disturbance.",
        (BACKSTEPPING_DIST, PD_DIST),
    ),
    "payload": Scenario(
        "payload", f"Parameter variation: +{PAYLOAD_STEP[1]:g} kg payload at t = {PAYLOAD_STEP[0]:g} s",
        "All four controllers with their nominal settings; a payload appears at the tip of the last link "
        "at 5 s (the plant's tunable parameter, set by the master), with the disturbance.",
        PAYLOAD_RUNS,
    ),
    "mismatch": Scenario(
        "mismatch", f"Parameter variation: masses and friction +{(MISMATCH - 1) * 100:.0f} %",
        "All four controllers with their nominal settings against a plant whose link masses and Coulomb "
        "friction are 30 % larger, from t = 0, with the disturbance.",
        MISMATCH_RUNS,
    ),
    "servo": Scenario(
        "servo", f"Servo rate: h = {SERVO_H * 1e3:g} ms within the torque limits",
        "The ARNN's servo-rate design, PD and exact-model backstepping re-tuned for 1 ms, all within the "
        "paper arm's torque limits (150, 60, 20) N m, with the disturbance; the paper's law at its stable "
        "1e-5 s beside them.",
        (ARNN_SERVO, PD_SERVO, BACKSTEPPING_SERVO, ARNN_PAPER_REFERENCE),
        h=SERVO_H, record_every=1,
    ),
    "matched": Scenario(
        "matched", "Figure 4 from a matched start, q(0) = q_d(0), qd(0) = q_d'(0)",
        "The ARNN and the RBFNN [3] started on the reference (z1(0) = z2(0) = 0), with the disturbance, "
        "beside the ARNN from the paper's initial state: the start-up peak and its cause.",
        (ARNN_DIST, ARNN_MATCHED, RBFNN_MATCHED),
    ),
    "one_fmu": Scenario(
        "one_fmu", "One FMU: the servo ARNN and the arm as one closed-loop FMU",
        "The servo ARNN at 1 ms with the disturbance and a 1.6 kg payload at 5 s, run as the plant's and the "
        "controller's FMUs and as their one closed-loop FMU: the same loop, the same values.",
        (ARNN_SERVO_PAYLOAD, ARNN_SERVO_PAYLOAD_ONE_FMU),
        h=SERVO_H, record_every=1,
    ),
})


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; a :class:`~cosim.errors.ScenarioError` listing the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None


def record_names(n: int = N_JOINTS) -> list[str]:
    """What the scenarios record: plant q, qd and the torque it received, tau; controller tau, q_d, z1, z2
    and (where present) y_hat, tau_smc."""
    names = [f"plant.{b}[{i}]" for b in ("q", "qd", "tau") for i in range(1, n + 1)]
    names += [f"controller.{b}[{i}]" for b in ("tau", "q_d", "z1", "z2", "y_hat", "tau_smc") for i in range(1, n + 1)]
    return names
