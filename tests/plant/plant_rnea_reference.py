"""An independent reference for the planar arm: recursive Newton-Euler in plain numpy.

Written separately from :mod:`plant.lagrangian` (no CasADi, no Lagrangian):
forward pass of link velocities and accelerations, backward pass of forces
and moments, with gravity entered as an upward acceleration of the base.

    tau = rnea(q, qd, qdd, g) = M(q) qdd + C(q, qd) qd + G(q)

so ``M[:, j] = rnea(q, 0, e_j, 0)``, ``C qd = rnea(q, qd, 0, 0)``,
``G = rnea(q, 0, 0, g)``.
"""

from __future__ import annotations

import numpy as np


def _perp(r: np.ndarray) -> np.ndarray:
    """z x r for a planar vector r (rotation by +90 degrees)."""
    return np.array([-r[1], r[0]])


def _cross(r: np.ndarray, f: np.ndarray) -> float:
    """z component of r x f."""
    return float(r[0] * f[1] - r[1] * f[0])


def rnea(m, l, r_c, I_c, q, qd, qdd, g) -> np.ndarray:
    """Joint torques of a planar chain, angles from the downward vertical (y up)."""
    n = len(m)
    theta = np.cumsum(q)
    omega = np.cumsum(qd)
    alpha = np.cumsum(qdd)
    u = [np.array([np.sin(th), -np.cos(th)]) for th in theta]
    a_joint = np.array([0.0, g])  # base accelerates upwards by g == gravity downwards
    a_com = []
    for k in range(n):
        rc = r_c[k] * u[k]
        a_com.append(a_joint + alpha[k] * _perp(rc) - omega[k] ** 2 * rc)
        rl = l[k] * u[k]
        a_joint = a_joint + alpha[k] * _perp(rl) - omega[k] ** 2 * rl
    tau = np.zeros(n)
    f_next = np.zeros(2)  # force link k+1 exerts on ... (reaction), at joint k+1
    n_next = 0.0
    for k in reversed(range(n)):
        f_k = m[k] * a_com[k] + f_next
        n_k = I_c[k] * alpha[k] + _cross(r_c[k] * u[k], m[k] * a_com[k]) + _cross(l[k] * u[k], f_next) + n_next
        tau[k] = n_k
        f_next, n_next = f_k, n_k
    return tau


def mass_matrix(m, l, r_c, I_c, q) -> np.ndarray:
    """M(q) column by column from unit accelerations (zero velocity, no gravity)."""
    n = len(m)
    return np.column_stack([rnea(m, l, r_c, I_c, q, np.zeros(n), np.eye(n)[j], 0.0) for j in range(n)])


def coriolis_vector(m, l, r_c, I_c, q, qd) -> np.ndarray:
    """C(q, qd) qd from RNEA with zero acceleration and no gravity."""
    return rnea(m, l, r_c, I_c, q, qd, np.zeros(len(m)), 0.0)


def gravity_vector(m, l, r_c, I_c, q, g) -> np.ndarray:
    """G(q) from RNEA with zero velocity and acceleration."""
    n = len(m)
    return rnea(m, l, r_c, I_c, q, np.zeros(n), np.zeros(n), g)
