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


def middle_level(levels: int) -> int:
    """0-based index of the middle level of ``levels`` (odd) levels, the reference of :func:`lattice_nodes`."""
    return (int(levels) - 1) // 2


def lattice_nodes(dimension: int, levels: int, order: int | None = None) -> list[tuple[int, ...]]:
    """The nodes of a lattice as 0-based level indices ``(j_1, ..., j_k)``, first coordinate slowest.

    With ``order = None`` (or ``order >= dimension``) every one of the ``levels ** dimension``
    points; otherwise only the points whose level differs from the middle level in at most
    ``order`` coordinates (an interaction-order truncation, see :func:`lattice_gaussian_basis`),
    in the same order.
    """
    k, p = int(dimension), int(levels)
    r = k if order is None else min(int(order), k)
    mid = middle_level(p)
    nodes: list[tuple[tuple[int, ...], int]] = [((), 0)]
    for _ in range(k):
        nodes = [(idx + (j,), off + (j != mid)) for idx, off in nodes for j in range(p) if off + (j != mid) <= r]
    return [idx for idx, _ in nodes]


def lattice_size(dimension: int, levels: int, order: int | None = None) -> int:
    """Number of nodes of the lattice, ``levels ** dimension`` in full, or of its truncation to
    interactions of at most ``order`` coordinates: ``sum_{i <= order} C(dimension, i) (levels - 1)^i``."""
    import math

    k, p = int(dimension), int(levels)
    r = k if order is None else min(int(order), k)
    return sum(math.comb(k, i) * (p - 1) ** i for i in range(r + 1))


def lattice_gaussian_basis(s: casadi.SX, levels: casadi.SX, width: casadi.SX, order: int | None = None) -> casadi.SX:
    """Gaussian basis with one node at every point of a tensor lattice (or of its truncation).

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

    Truncation (``order = r < k``).  ``p^k`` is 78,125 nodes for ``k = 7`` joints and the
    paper's 5 levels: no network of that size learns in seconds, and its generated code does not
    compile in reasonable time.  The truncated lattice keeps the nodes whose centre differs from
    the box's middle ``ell_mid`` (the middle level, ``p`` odd) in at most ``r`` coordinates, in the
    same order: ``sum_{i <= r} C(k, i) (p - 1)^i`` nodes (``r = 2``: 265 for ``k = 6``, 365 for
    ``k = 7``).  It is the interaction-order (ANOVA) truncation of the lattice: the nodes of
    the one-coordinate lines and two-coordinate planes through the middle, which represent
    functions ``f_0 + sum_i f_i(s_i) + sum_{i<j} f_ij(s_i, s_j)`` (the structure of the low
    levels of a sparse grid; H.-J. Bungartz, M. Griebel, "Sparse grids", Acta Numerica 13, 2004,
    section 3; the ANOVA form: M. Griebel, "Sparse grids and related approximation schemes for
    higher dimensional problems", 2006).  With ``r >= k`` it is the full lattice, node for node
    and product for product (the same floating-point operations).

    Parameters
    ----------
    s
        Network input, a ``k x 1`` column (already scaled to the lattice's box).
    levels
        ``p x 1`` column of lattice levels, shared by every coordinate.
    width
        Scalar width ``d > 0``.
    order
        ``None``: the full lattice; ``r``: its truncation to ``r``-coordinate interactions
        (``p`` odd, so that there is a middle level).

    Returns
    -------
    casadi.SX
        ``N x 1`` column ``Xi(s)``, ``N = lattice_size(k, p, order)``.
    """
    k, p = s.shape[0], levels.shape[0]
    r = k if order is None else min(int(order), k)
    scale = 2.0 * width**2
    factors = [[casadi.exp(-(s[i] - levels[j]) ** 2 / scale) for j in range(p)] for i in range(k)]
    mid = middle_level(p)
    nodes = [(f, int(j != mid)) for j, f in enumerate(factors[0]) if int(j != mid) <= r]
    for i in range(1, k):
        nodes = [(a * b, off + (j != mid)) for a, off in nodes for j, b in enumerate(factors[i])
                 if off + (j != mid) <= r]
    return casadi.vertcat(*[f for f, _ in nodes])
