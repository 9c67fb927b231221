"""The desired joint trajectory the controllers track: the paper's sinusoid or inputs.

A controller is built with one of two sources of ``q_d, qd_d, qdd_d`` (:data:`TRAJECTORIES`):

``"paper"`` (the default)
    The sinusoid of :func:`desired_trajectory`, computed inside the controller from the
    ``traj_*`` parameters with its analytic derivatives; inside a communication step the time
    advances, so the reference of every RK4 stage is exact.
``"inputs"``
    ``3 n`` more inputs after ``q, qd``: ``q_d[i]``, ``qd_d[i]``, ``qdd_d[i]`` (rad, rad/s,
    rad/s^2), for a motion planner or any other source.  Like every input of this project's
    FMUs they are *held* over the communication step (a zero-order hold), not interpolated: the
    controller samples ``q, qd`` at the communication point ``t_k`` and holds them, so the
    reference sampled at the same instant keeps the errors ``z1 = q_d - q`` and
    ``z2 = alpha1 - qd`` of one instant; interpolating it over the step would need the next
    sample, which a causal master does not have at ``t_k`` (an extrapolation would add an error
    of its own), and the derivatives the law needs are given explicitly, so nothing is lost by
    holding.  The ``traj_*`` parameters are then not in the FMU.  Fed the paper's sinusoid,
    the outputs at a communication point are those of the built-in trajectory bit for bit when
    the state is the same; the weights of an adaptive law differ by O(h), the time the
    built-in reference advances inside a step.
"""

from __future__ import annotations

import math

import casadi

from controller.errors import ParameterError

#: The sources of the desired trajectory (see the module docstring).
TRAJECTORIES = ("paper", "inputs")
#: The parameters of the paper's trajectory, absent from a controller with trajectory inputs.
PARAMETERS = ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase")
#: Every parameter that means something only with the paper's trajectory, all absent from a
#: controller with trajectory inputs: the trajectory's; the servo ARNN's start-up blend-in
#: (:func:`blended_trajectory`: trajectory inputs are tracked as given, their source chooses
#: where they start, so the blend's ``blend_time``, ``q_start``, ``qd_start`` would be inert);
#: and its ``state_time_shift``, which delays the time the paper's reference is evaluated at
#: (held inputs do not depend on the time).
PAPER_ONLY = (*PARAMETERS, "blend_time", "q_start", "qd_start", "state_time_shift")
#: The trajectory inputs, each one per joint: (name, unit, what it is).
INPUTS = (
    ("q_d", "rad", "Desired position"),
    ("qd_d", "rad/s", "Desired velocity (the time derivative of q_d)"),
    ("qdd_d", "rad/s2", "Desired acceleration (the time derivative of qd_d)"),
)


def check(trajectory: str) -> str:
    """``trajectory`` if it is one of :data:`TRAJECTORIES`, else a ``ParameterError``."""
    if trajectory not in TRAJECTORIES:
        raise ParameterError(
            f"trajectory = {trajectory!r}: use 'paper' (the sinusoid of the traj_* parameters) "
            "or 'inputs' (q_d, qd_d, qdd_d as inputs)")
    return trajectory


def input_count(n: int, trajectory: str) -> int:
    """Length of a controller's input vector ``u``: ``(q, qd)``, then the trajectory inputs."""
    return 2 * n + (3 * n if check(trajectory) == "inputs" else 0)


def desired_trajectory(
    t: casadi.SX, offset: casadi.SX, amplitude: casadi.SX, omega: casadi.SX, phase: casadi.SX
) -> tuple[casadi.SX, casadi.SX, casadi.SX]:
    """Sinusoidal desired trajectory per joint and its first two time derivatives.

    .. math::

        q_{d,i} = o_i + a_i \\sin(\\omega_i t + \\varphi_i), \\quad
        \\dot q_{d,i} = a_i \\omega_i \\cos(\\omega_i t + \\varphi_i), \\quad
        \\ddot q_{d,i} = -a_i \\omega_i^2 \\sin(\\omega_i t + \\varphi_i)

    The defaults (:mod:`controller.parameters`) give the paper's
    ``q_d = (sin 1.5t, 0.5 sin 2t, sin 1.5t)`` rad (section 4).

    Parameters
    ----------
    t
        Time (s).
    offset, amplitude, omega, phase
        ``n x 1`` columns (rad, rad, rad/s, rad).

    Returns
    -------
    q_d, qd_d, qdd_d
        Desired position (rad), velocity (rad/s), acceleration (rad/s^2).
    """
    arg = omega * t + phase
    q_d = offset + amplitude * casadi.sin(arg)
    qd_d = amplitude * omega * casadi.cos(arg)
    qdd_d = -amplitude * omega**2 * casadi.sin(arg)
    return q_d, qd_d, qdd_d


def reference(t, u, P, n: int, trajectory: str = "paper"):
    """``q_d, qd_d, qdd_d`` of a law: the paper's sinusoid from the parameters ``P``
    (:func:`desired_trajectory`), or the held inputs ``u[2n:3n], u[3n:4n], u[4n:5n]``."""
    if check(trajectory) == "paper":
        return desired_trajectory(t, P["traj_offset"], P["traj_amplitude"], P["traj_omega"],
                                  P["traj_phase"])
    return u[2 * n:3 * n], u[3 * n:4 * n], u[4 * n:5 * n]


def blended_trajectory(
    t: casadi.SX, q_d: casadi.SX, qd_d: casadi.SX, qdd_d: casadi.SX, q_d0: casadi.SX, qd_d0: casadi.SX,
    q_start: casadi.SX, qd_start: casadi.SX, blend_time: casadi.SX,
) -> tuple[casadi.SX, casadi.SX, casadi.SX]:
    """The reference blended in from the measured start state over ``T_b = blend_time`` seconds.

    A start-up technique of the servo variant (not in the paper).  The desired trajectory starts
    where the arm is not (``q_d(0) - q(0) = (-0.1, 0, 0.1)`` rad and ``q_d'(0) - qd(0) = (1.5, 1,
    1.5)`` rad/s for the paper's arm): the tracking errors ``z1(0)``, ``z2(0) = q_d'(0) + L1 z1(0) -
    qd(0)`` are then large, and a sampled loop with gains high enough for its steady tracking rides
    its torque limits, switching between them, until they decay.  The controller tracks instead

    .. math::

        q_r(t) = q_d(t) + \\beta(t)\\,(e_p + e_v t), \\qquad
        e_p = q_{start} - q_d(0), \\quad e_v = \\dot q_{start} - \\dot q_d(0),

    with the quintic blend ``beta(t) = 1 - (10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / T_b``, for
    ``t < T_b`` and ``beta = 0`` after: ``q_r(0) = q_start``, ``q_r'(0) = qd_start`` and ``q_r''(0) =
    q_d''(0)`` (``beta'(0) = beta''(0) = 0``), and ``q_r`` joins ``q_d`` at ``T_b`` with its first two
    derivatives (``beta'(T_b) = beta''(T_b) = 0``), so the start-up needs no step in torque.  From
    ``T_b`` on the reference is the paper's.  ``blend_time = 0`` (default) returns ``q_d, q_d', q_d''``
    themselves.

    Stability argument: the paper's proof (39)-(46) holds for any reference with bounded first and
    second derivatives; ``q_r`` is one (its derivatives exceed ``q_d``'s by at most
    ``5.77 |e_p| / T_b^2 + 9.52 |e_v| / T_b`` in acceleration), and equals ``q_d`` after ``T_b``.

    Parameters
    ----------
    t
        Time (s).
    q_d, qd_d, qdd_d
        The desired trajectory at ``t`` (:func:`desired_trajectory`).
    q_d0, qd_d0
        It and its velocity at ``t = 0``.
    q_start, qd_start
        The arm's state at ``t = 0`` (the plant's ``q0``, ``qd0``).
    blend_time
        ``T_b`` (s); 0: no blend.

    Returns
    -------
    q_r, qd_r, qdd_r
    """
    on = casadi.logic_and(blend_time > 0, t < blend_time)
    T = casadi.if_else(blend_time > 0, blend_time, 1.0)
    s = t / T
    beta = 1.0 - s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    d_beta = -30.0 * s * s * (1.0 - s) ** 2 / T
    dd_beta = -60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T)
    e_p, e_v = q_start - q_d0, qd_start - qd_d0
    offset = e_p + e_v * t
    return (casadi.if_else(on, q_d + beta * offset, q_d),
            casadi.if_else(on, qd_d + d_beta * offset + beta * e_v, qd_d),
            casadi.if_else(on, qdd_d + dd_beta * offset + 2.0 * d_beta * e_v, qdd_d))


#: The paper's frequencies (rad/s), repeated over the joints as the parameter defaults are.
PAPER_OMEGA = (1.5, 2.0, 1.5)
#: Half-range (rad or m) taken for a joint without position limits (a URDF ``continuous`` joint).
UNLIMITED_HALF_RANGE = math.pi


def within_limits(chain, fraction: float = 0.2, speed_fraction: float = 0.5) -> dict[str, tuple[float, ...]]:
    """A smooth joint-space reference inside every joint's limits, as ``traj_*`` parameter values.

    .. math::

        q_{d,i}(t) = o_i + a_i \\sin(\\omega_i t - \\pi/2) = o_i - a_i \\cos \\omega_i t,
        \\qquad o_i = \\tfrac{1}{2}(\\underline q_i + \\overline q_i), \\quad
        a_i = f\\, \\tfrac{1}{2}(\\overline q_i - \\underline q_i)

    Each joint swings about the middle of its range with the amplitude ``fraction`` ``f`` of
    its half-range, at the paper's frequency for that joint (``PAPER_OMEGA`` repeated, 1.5, 2,
    1.5, 1.5, ... rad/s), slowed where the peak speed ``a_i w_i`` would exceed ``speed_fraction``
    of the joint's velocity limit.  The phase ``-pi/2`` starts every joint at rest at
    ``o_i - a_i``: an arm started there (``q0 = o - a``, ``qd0 = 0``) has ``z1(0) = z2(0) = 0``,
    so the reference asks for no velocity step at ``t = 0``, only the acceleration
    ``a_i w_i^2``.  A joint without limits (URDF ``continuous``) is centred on 0 with the
    half-range ``pi``.

    Parameters
    ----------
    chain
        A :class:`plant.SerialChain` (its position and velocity limits).
    fraction
        ``f`` in ``(0, 1)``: the share of each half-range the reference covers.
    speed_fraction
        In ``(0, 1]``: the largest share of each velocity limit the reference reaches.

    Returns
    -------
    dict
        ``traj_offset``, ``traj_amplitude``, ``traj_omega``, ``traj_phase``: ``n`` values each, for
        :meth:`controller.parameters.ParameterSet.replace` of any controller (and the start
        position ``o - a`` is :func:`start_position`).
    """
    import numpy as np

    if not (0.0 < fraction < 1.0):
        raise ParameterError(f"fraction = {fraction!r}: give a number in (0, 1), the share of each half-range")
    if not (0.0 < speed_fraction <= 1.0):
        raise ParameterError(f"speed_fraction = {speed_fraction!r}: give a number in (0, 1]")
    lo, hi = chain.position_limits
    limited = np.isfinite(lo) & np.isfinite(hi)
    offset = np.where(limited, 0.5 * (np.where(limited, lo, 0.0) + np.where(limited, hi, 0.0)), 0.0)
    half = np.where(limited, 0.5 * (np.where(limited, hi, 0.0) - np.where(limited, lo, 0.0)), UNLIMITED_HALF_RANGE)
    amplitude = fraction * half
    omega = np.array([PAPER_OMEGA[i % len(PAPER_OMEGA)] for i in range(chain.n)])
    omega = np.minimum(omega, speed_fraction * np.asarray(chain.velocity_limits, float) / amplitude)
    phase = np.full(chain.n, -0.5 * math.pi)
    return {"traj_offset": tuple(map(float, offset)), "traj_amplitude": tuple(map(float, amplitude)),
            "traj_omega": tuple(map(float, omega)), "traj_phase": tuple(map(float, phase))}


def start_position(trajectory: dict[str, tuple[float, ...]]) -> tuple[float, ...]:
    """``q_d(0) = o + a sin(phase)`` of ``traj_*`` values: where an arm starts with no tracking error."""
    return tuple(float(o + a * math.sin(ph)) for o, a, ph in
                 zip(trajectory["traj_offset"], trajectory["traj_amplitude"], trajectory["traj_phase"]))
