"""The desired joint trajectory the controllers track, with analytic derivatives."""

from __future__ import annotations

import math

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

    from controller.errors import ParameterError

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
