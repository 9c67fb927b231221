"""The desired joint trajectory the controllers track, with analytic derivatives."""

from __future__ import annotations

import casadi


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
