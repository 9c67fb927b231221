"""The Gaussian radial basis shared by all RBF networks, eq. (22)."""

from __future__ import annotations

import casadi


def gaussian_basis(s: casadi.SX, centres: casadi.SX, width: casadi.SX) -> casadi.SX:
    """Hidden-layer outputs of an RBF network with diagonal centres, eq. (22).

    .. math::

        \\Xi_j(s) = \\exp\\left(-\\frac{\\|s - c_j \\mathbf{1}\\|^2}{2 d^2}\\right),
        \\qquad j = 1, \\dots, m

    Node ``j``'s centre vector has every coordinate equal to ``centres[j]``
    (the paper's printed centre matrices have identical rows
    ``(-1, -0.5, 0, 0.5, 1)``); all nodes share the width ``d``.

    Parameters
    ----------
    s
        Network input, a column of any length (``q``, ``(q, qd)`` or ``qd``).
    centres
        ``m x 1`` column of node centres.
    width
        Scalar width ``d > 0``.

    Returns
    -------
    casadi.SX
        ``m x 1`` column ``Xi(s)``.
    """
    m = centres.shape[0]
    scale = 2.0 * width**2
    return casadi.vertcat(*[casadi.exp(-casadi.sumsqr(s - centres[j]) / scale) for j in range(m)])
