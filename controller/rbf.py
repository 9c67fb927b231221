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


def lattice_size(dimension: int, levels: int) -> int:
    """Number of nodes ``levels ** dimension`` of a full tensor lattice."""
    return int(levels) ** int(dimension)


def lattice_gaussian_basis(s: casadi.SX, levels: casadi.SX, width: casadi.SX) -> casadi.SX:
    """Gaussian basis with one node at every point of a tensor lattice.

    .. math::

        \\Xi_l(s) = \\exp\\left(-\\frac{\\|s - c_l\\|^2}{2 d^2}\\right)
        = \\prod_{i=1}^{k} \\exp\\left(-\\frac{(s_i - \\ell_{j_i})^2}{2 d^2}\\right),
        \\qquad c_l = (\\ell_{j_1}, \\dots, \\ell_{j_k})

    for every multi-index ``(j_1, ..., j_k)`` in ``{1..p}^k``, where ``k`` is the
    length of ``s`` and ``ell_1..ell_p`` are the levels.  Node ``l`` (0-based)
    has ``l = sum_i (j_i - 1) p^(k - i)``: the first coordinate varies slowest.
    Unlike :func:`gaussian_basis` (centres on the diagonal ``c_j 1``), the
    nodes fill the box ``[min ell, max ell]^k``, so a smooth function of all
    ``k`` coordinates can be represented; the price is ``p^k`` nodes.  The
    product form evaluates ``k p`` exponentials instead of ``p^k``.

    Parameters
    ----------
    s
        Network input, a ``k x 1`` column (already scaled to the lattice's box).
    levels
        ``p x 1`` column of lattice levels, shared by every coordinate.
    width
        Scalar width ``d > 0``.

    Returns
    -------
    casadi.SX
        ``p^k x 1`` column ``Xi(s)``.
    """
    k, p = s.shape[0], levels.shape[0]
    scale = 2.0 * width**2
    factors = [[casadi.exp(-(s[i] - levels[j]) ** 2 / scale) for j in range(p)] for i in range(k)]
    nodes = factors[0]
    for i in range(1, k):
        nodes = [a * b for a in nodes for b in factors[i]]
    return casadi.vertcat(*nodes)
