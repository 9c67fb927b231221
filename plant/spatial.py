"""Eq. (1) of the paper for a spatial serial chain, derived symbolically in CasADi SX.

The chain (:class:`plant.chain.SerialChain`) gives the kinematics as constants (joint
placements ``R_k, p_k``, axes ``s_k``, the tool frame, the direction of gravity ``u_g``) and the
inertial data as the symbols of the parameter vector ``p`` (per body ``m, c, I_c``; ``g``,
friction, disturbance, initial state, payload), so one derivation serves every parameter set
and the FMU exposes them.  Everything is written in the moving frames, with, per body ``k``
(frame ``k``, parent frame ``k - 1``):

.. math::

    E_k = R_k\\,\\mathrm{Rot}(s_k, q_k), \\quad r_k = p_k \\;\\; \\text{(revolute)}, \\qquad
    E_k = R_k, \\quad r_k = p_k + R_k s_k q_k \\;\\; \\text{(prismatic)},

    h_k = m_k c_k, \\qquad
    J_k = I_{c,k} + m_k (c_k^T c_k\\, 1 - c_k c_k^T)

(``E_k`` rotates frame ``k`` into frame ``k - 1``, ``h_k`` the first moment and ``J_k`` the
inertia about the frame's origin).  The payload ``m_p`` at the tool point ``t`` of frame ``n`` is
a point mass added to body ``n``: ``m_n + m_p``, ``h_n + m_p t``, ``J_n + m_p (t^T t 1 - t t^T)``.
The parameter-only quantities ``h, J`` are what the FMU packager computes once per parameter set
(``casadi.extract_parametric`` in :mod:`fmu_src.codegen`).

Recursive Newton-Euler (RNEA), ``tau = ID(q, qd, qdd)``, with the base accelerated upwards by
``g`` instead of gravity (``a_0 = -g u_g``, ``omega_0 = alpha_0 = 0``):

.. math::

    \\omega_k = E_k^T \\omega_{k-1} + s_k \\dot q_k, \\qquad
    \\alpha_k = E_k^T \\alpha_{k-1} + s_k \\ddot q_k + (E_k^T \\omega_{k-1}) \\times s_k \\dot q_k,

    a_k = E_k^T \\big(a_{k-1} + \\alpha_{k-1} \\times r_k + \\omega_{k-1} \\times (\\omega_{k-1} \\times r_k)\\big)

(revolute; a prismatic joint adds ``s_k qdd_k + 2 omega_k x s_k qd_k`` to ``a_k`` and nothing to
``omega, alpha``), the force and moment about the origin of frame ``k`` that body ``k`` needs,

.. math::

    f_k = m_k a_k + \\alpha_k \\times h_k + \\omega_k \\times (\\omega_k \\times h_k), \\qquad
    n_k = J_k \\alpha_k + \\omega_k \\times (J_k \\omega_k) + h_k \\times a_k,

accumulated from the tip (``f_{k-1} += E_k f_k``, ``n_{k-1} += E_k n_k + r_k \\times E_k f_k``), and
``tau_k = s_k . n_k`` (revolute) or ``s_k . f_k`` (prismatic).  ``G(q) = ID(q, 0, 0)`` and the
bias ``b(q, qd) = C(q, qd) qd + G(q) = ID(q, qd, 0)``.

Composite rigid bodies (CRBA): the composite ``(m^c, h^c, J^c)`` of bodies ``k..n`` in frame ``k``
is body ``k`` plus the composite of ``k + 1`` moved into frame ``k``,

.. math::

    m' = m, \\quad h' = E h + m r, \\quad
    J' = E J E^T - m [r]_\\times^2 - [r]_\\times [E h]_\\times - [E h]_\\times [r]_\\times ;

the unit acceleration of joint ``k`` needs the force ``(f, n) = (s_k \\times h^c_k, J^c_k s_k)``
(revolute) or ``(m^c_k s_k, h^c_k \\times s_k)`` (prismatic) in frame ``k``; carried down to frame
``j <= k`` as in RNEA, ``M_{jk} = s_j . n`` (or ``s_j . f``).  Only ``j <= k`` is computed and
``M_{kj}`` is the same expression node as ``M_{jk}``: M is symmetric by construction.

From that M: ``C`` by the Christoffel symbols of the first kind (:func:`plant.lagrangian.christoffel_C`,
so ``M' - 2C`` is skew-symmetric, Property 2, eq. (3), term by term, without any trigonometric
identity: :mod:`plant.properties` proves it exactly), ``F(qd) = F_c sign(qd) + F_v qd``, ``tau_d =
d_amp sin(d_omega t)``, and the forward dynamics

.. math::

    \\ddot q = M(q)^{-1}\\big(\\tau - b(q, \\dot q) - F(\\dot q) - \\tau_d(t)\\big)

by ``M = L D L^T`` (:func:`plant.absolute_dynamics.ldl_solve`: ``n`` divisions, no square root).
This is what the plant FMU evaluates: it costs fewer instructions than the articulated-body
algorithm here (``benchmarks/spatial_dynamics.py`` measures both on the UR5 and the Panda; the
articulated-body form is :func:`aba_expr`, kept for that comparison and as a cross-check).

Energy: ``T = qd^T M qd / 2`` and ``V = -g u_g . sum_k (m_k o_k + W_k h_k)`` with ``o_k, W_k``
the position and orientation of frame ``k`` in the base (``V = 0`` for all mass at the base
origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi
import numpy as np

from plant.chain import SerialChain, parameter_names, parameter_slices
from plant.errors import ConfigurationError
from plant.lagrangian import christoffel_C
from plant.symbolic_model import SymbolicModel, model_symbols


# ---------------------------------------------------------------------- small 3-vector algebra on SX
def _vec(values) -> casadi.SX:
    return casadi.vertcat(*values)


def _cross(a: casadi.SX, b: casadi.SX) -> casadi.SX:
    return _vec([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _skew(a: casadi.SX) -> casadi.SX:
    return casadi.blockcat([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def _dot(a: casadi.SX, b: casadi.SX) -> casadi.SX:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def axis_rotation(axis: tuple[float, float, float], angle: casadi.SX) -> casadi.SX:
    """``Rot(axis, angle)`` by Rodrigues' formula; exact zeros and ones for a coordinate axis.

    .. math::

        \\mathrm{Rot}(s, q) = \\cos q\\, 1 + \\sin q\\, [s]_\\times + (1 - \\cos q)\\, s s^T
    """
    c, s = casadi.cos(angle), casadi.sin(angle)
    ax = [float(a) for a in axis]
    for i in range(3):  # +-x, +-y, +-z: the textbook matrices, no 1 - cos term
        if ax[i] in (1.0, -1.0) and all(ax[j] == 0.0 for j in range(3) if j != i):
            sgn = ax[i]
            j, k = (i + 1) % 3, (i + 2) % 3
            R = casadi.SX.zeros(3, 3)
            R[i, i] = 1
            R[j, j] = c
            R[k, k] = c
            R[j, k] = -sgn * s
            R[k, j] = sgn * s
            return R
    u = np.array(ax)
    v = 1 - c
    return (c * casadi.SX.eye(3) + s * casadi.SX(np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]))
            + v * casadi.SX(np.outer(u, u)))


#: Rotation entries within this distance of 0 or +-1 are folded in as exactly 0 or +-1: the double
#: nearest to pi/2 has cos = 6.1e-17, not 0, and folded literally it makes every right-angle
#: rotation dense; the change is below the rounding of the model's own arithmetic.
ROTATION_SNAP = 1e-15


def _rotation_constant(rotation) -> casadi.SX:
    """A joint's fixed rotation as SX, with entries within :data:`ROTATION_SNAP` of 0 or +-1 set
    to exactly that.

    The double nearest to pi/2, which a URDF's ``rpy="1.5707963267948966 0 0"`` gives, has
    ``cos = 6.1e-17``, not 0; taken literally it makes every rotation by a right angle dense, about
    twice the operations of the exact signed permutation it stands for.  Setting such entries to 0
    (and 0.99999999999999989 to 1) changes the model by less than 1e-15 relative, below the rounding
    of its own arithmetic.  A URDF angle written to fewer digits (``1.57079632679``: cos = 4.9e-12;
    ``1.5708``: cos = -3.7e-6) is a different rotation and is kept as written.
    """
    R = np.array(rotation, dtype=float)
    R = np.where(np.abs(R) <= ROTATION_SNAP, 0.0, R)
    R = np.where(np.abs(np.abs(R) - 1.0) <= ROTATION_SNAP, np.sign(R), R)
    return _constant(R)


def _constant(matrix) -> casadi.SX:
    """A numeric matrix as SX whose exact zeros are structural (so products skip them)."""
    a = np.asarray(matrix, dtype=float)
    out = casadi.SX(*a.shape) if a.ndim == 2 else casadi.SX(a.shape[0], 1)
    for idx in zip(*np.nonzero(a)):
        out[idx] = float(a[idx])
    return out


@dataclass(frozen=True)
class Inertials:
    """Per body the mass, first moment ``h = m c`` and inertia ``J`` about the frame origin, as SX
    expressions of the parameters (payload included in the last body)."""

    m: list[casadi.SX]
    h: list[casadi.SX]
    J: list[casadi.SX]


def inertials(chain: SerialChain, p: casadi.SX) -> Inertials:
    """``m_k, h_k, J_k`` of the module docstring from the parameter symbols ``p``."""
    n = chain.n
    sl = parameter_slices(n)
    P = {name: p[s] for name, s in sl.items()}
    ms, hs, Js = [], [], []
    for k in range(n):
        m = P["m"][k]
        c = _vec([P["c_x"][k], P["c_y"][k], P["c_z"][k]])
        xx, xy, xz, yy, yz, zz = (P[e][k] for e in ("I_xx", "I_xy", "I_xz", "I_yy", "I_yz", "I_zz"))
        Ic = casadi.blockcat([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        h = m * c
        J = Ic - m * casadi.mtimes(_skew(c), _skew(c))  # = Ic + m (c.c 1 - c c^T)
        ms.append(m)
        hs.append(h)
        Js.append(J)
    t = _constant(chain.tool.translation)
    mp = P["payload"]
    tt = _skew(t)
    ms[-1] = ms[-1] + mp
    hs[-1] = hs[-1] + mp * t
    Js[-1] = Js[-1] - mp * casadi.mtimes(tt, tt)
    return Inertials(ms, hs, Js)


@dataclass(frozen=True)
class Placements:
    """``E_k`` (3 x 3) and ``r_k`` (3) of every joint at ``q`` (module docstring)."""

    E: list[casadi.SX]
    r: list[casadi.SX]


def placements(chain: SerialChain, q: casadi.SX) -> Placements:
    """The joint placements ``E_k(q_k), r_k(q_k)``."""
    Es, rs = [], []
    for k, joint in enumerate(chain.joints):
        R = _rotation_constant(joint.rotation)
        if joint.kind == "revolute":
            Es.append(casadi.mtimes(R, axis_rotation(joint.axis, q[k])))
            rs.append(_constant(joint.translation))
        else:
            Es.append(R)
            rs.append(_constant(joint.translation) + casadi.mtimes(R, _constant(joint.axis)) * q[k])
    return Placements(Es, rs)


def _gravity_acceleration(chain: SerialChain, g: casadi.SX) -> casadi.SX:
    return -g * _constant(chain.gravity_direction)


def rnea(chain: SerialChain, q, qd, qdd, p, gravity: bool = True, X: Placements | None = None,
         B: Inertials | None = None) -> casadi.SX:
    """Inverse dynamics ``tau = M qdd + C qd + G`` by RNEA (module docstring); ``qd`` or ``qdd``
    may be ``None`` (zero), ``gravity=False`` drops ``G``; ``X, B`` the placements and inertials
    when they are already built (so that expressions share them)."""
    n = chain.n
    X = X or placements(chain, q)
    B = B or inertials(chain, p)
    g = p[parameter_slices(n)["g"]]
    w = casadi.SX.zeros(3)
    al = casadi.SX.zeros(3)
    a = _gravity_acceleration(chain, g) if gravity else casadi.SX.zeros(3)
    forces = []
    for k, joint in enumerate(chain.joints):
        E, r = X.E[k], X.r[k]
        s = _constant(joint.axis)
        a = casadi.mtimes(E.T, a + _cross(al, r) + _cross(w, _cross(w, r)))
        w_in = casadi.mtimes(E.T, w)
        al_in = casadi.mtimes(E.T, al)
        if joint.kind == "revolute":
            sqd = s * qd[k] if qd is not None else casadi.SX.zeros(3)
            w = w_in + sqd
            al = al_in + _cross(w_in, sqd)
            if qdd is not None:
                al = al + s * qdd[k]
        else:
            w, al = w_in, al_in
            if qd is not None:
                a = a + 2 * _cross(w, s * qd[k])
            if qdd is not None:
                a = a + s * qdd[k]
        m, h, J = B.m[k], B.h[k], B.J[k]
        f = m * a + _cross(al, h) + _cross(w, _cross(w, h))
        nm = casadi.mtimes(J, al) + _cross(w, casadi.mtimes(J, w)) + _cross(h, a)
        forces.append([f, nm])
    tau = [None] * n
    for k in reversed(range(n)):
        f, nm = forces[k]
        s = _constant(chain.joints[k].axis)
        tau[k] = _dot(s, nm) if chain.joints[k].kind == "revolute" else _dot(s, f)
        if k > 0:
            E, r = X.E[k], X.r[k]
            fp = casadi.mtimes(E, f)
            forces[k - 1][0] = forces[k - 1][0] + fp
            forces[k - 1][1] = forces[k - 1][1] + casadi.mtimes(E, nm) + _cross(r, fp)
    return _vec(tau)


def _moved_inertia(E, J, r, Eh, m) -> casadi.SX:
    r"""``E J E^T - m [r]x^2 - [r]x [Eh]x - [Eh]x [r]x`` (module docstring), one expression node per
    entry of the upper triangle, mirrored: with ``[a]x [b]x = b a^T - (a.b) 1``,

    .. math::

        -m [r]_\times^2 - [r]_\times [u]_\times - [u]_\times [r]_\times
        = m (r.r\, 1 - r r^T) + 2 (r.u)\, 1 - r u^T - u r^T, \qquad u = E h .
    """
    A = casadi.mtimes(E, J)
    rr, ru = _dot(r, r), _dot(r, Eh)
    out = casadi.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            entry = A[i, 0] * E[j, 0] + A[i, 1] * E[j, 1] + A[i, 2] * E[j, 2]
            entry = entry - m * r[i] * r[j] - r[i] * Eh[j] - Eh[i] * r[j]
            if i == j:
                entry = entry + m * rr + 2 * ru
            out[i, j] = entry
            out[j, i] = entry
    return out


def crba(chain: SerialChain, q, p, X: Placements | None = None, B: Inertials | None = None) -> casadi.SX:
    """The inertia matrix ``M(q)`` by composite rigid bodies, symmetric by construction (module
    docstring); ``X, B`` as for :func:`rnea`."""
    n = chain.n
    X = X or placements(chain, q)
    B = B or inertials(chain, p)
    mc, hc, Jc = list(B.m), list(B.h), list(B.J)
    for k in reversed(range(1, n)):  # composite of k..n, moved into frame k - 1 and added to body k - 1
        E, r = X.E[k], X.r[k]
        Eh = casadi.mtimes(E, hc[k])
        mc[k - 1] = mc[k - 1] + mc[k]
        hc[k - 1] = hc[k - 1] + Eh + mc[k] * r
        Jc[k - 1] = Jc[k - 1] + _moved_inertia(E, Jc[k], r, Eh, mc[k])
    M = [[None] * n for _ in range(n)]
    for k in range(n):
        s = _constant(chain.joints[k].axis)
        if chain.joints[k].kind == "revolute":
            f, nm = _cross(s, hc[k]), casadi.mtimes(Jc[k], s)
        else:
            f, nm = mc[k] * s, _cross(hc[k], s)
        j = k
        while True:
            sj = _constant(chain.joints[j].axis)
            M[j][k] = _dot(sj, nm) if chain.joints[j].kind == "revolute" else _dot(sj, f)
            M[k][j] = M[j][k]
            if j == 0:
                break
            E, r = X.E[j], X.r[j]
            f = casadi.mtimes(E, f)
            nm = casadi.mtimes(E, nm) + _cross(r, f)
            j -= 1
    return casadi.blockcat(M)


def _spatial_cross_motion(w, v):
    """``[v]x`` of the spatial motion ``(w, v)`` as the 6 x 6 SX matrix (angular part first)."""
    W, V = _skew(w), _skew(v)
    Z = casadi.SX.zeros(3, 3)
    return casadi.blockcat([[W, Z], [V, W]])


def aba_expr(chain: SerialChain, q, qd, tau_net, p) -> casadi.SX:
    """Forward dynamics by the articulated-body algorithm (Featherstone 2008, table 7.1), in
    6-vectors ``(angular; linear)`` at the frame origins, for the comparison with
    :func:`forward_dynamics_expr`; ``tau_net = tau - F - tau_d``.
    """
    n = chain.n
    X = placements(chain, q)
    B = inertials(chain, p)
    g = p[parameter_slices(n)["g"]]
    # spatial transform from frame k - 1 to frame k: Xk = [[E^T, 0], [-E^T [r]x, E^T]]
    Xs = []
    for k in range(n):
        ET = X.E[k].T
        Z = casadi.SX.zeros(3, 3)
        Xs.append(casadi.blockcat([[ET, Z], [-casadi.mtimes(ET, _skew(X.r[k])), ET]]))
    S = []
    for joint in chain.joints:
        s = _constant(joint.axis)
        S.append(casadi.vertcat(s, casadi.SX.zeros(3)) if joint.kind == "revolute"
                 else casadi.vertcat(casadi.SX.zeros(3), s))
    I = []
    for k in range(n):
        m, h, J = B.m[k], B.h[k], B.J[k]
        hx = _skew(h)
        I.append(casadi.blockcat([[J, hx], [-hx, m * casadi.SX.eye(3)]]))
    v, c, IA, pA = [None] * n, [None] * n, [None] * n, [None] * n
    for k in range(n):  # pass 1: velocities, velocity-product accelerations, bias forces
        vJ = S[k] * qd[k]
        v[k] = vJ if k == 0 else casadi.mtimes(Xs[k], v[k - 1]) + vJ
        cross = _spatial_cross_motion(v[k][:3], v[k][3:])
        c[k] = casadi.mtimes(cross, vJ)
        IA[k] = I[k]
        pA[k] = -casadi.mtimes(cross.T, casadi.mtimes(I[k], v[k]))  # v x* (I v)
    U, d, u = [None] * n, [None] * n, [None] * n
    for k in reversed(range(n)):  # pass 2: articulated inertias
        U[k] = casadi.mtimes(IA[k], S[k])
        d[k] = casadi.mtimes(S[k].T, U[k])
        u[k] = tau_net[k] - casadi.mtimes(S[k].T, pA[k])
        if k > 0:
            Ia = IA[k] - casadi.mtimes(U[k], U[k].T) / d[k]
            pa = pA[k] + casadi.mtimes(Ia, c[k]) + U[k] * (u[k] / d[k])
            IA[k - 1] = IA[k - 1] + casadi.mtimes([Xs[k].T, Ia, Xs[k]])
            pA[k - 1] = pA[k - 1] + casadi.mtimes(Xs[k].T, pa)
    a = casadi.vertcat(casadi.SX.zeros(3), _gravity_acceleration(chain, g))  # the base accelerates up by g
    qdd = [None] * n
    for k in range(n):  # pass 3: accelerations
        a_par = casadi.mtimes(Xs[k], a) + c[k]
        qdd[k] = (u[k] - casadi.mtimes(U[k].T, a_par)) / d[k]
        a = a_par + S[k] * qdd[k]
    return _vec(qdd)


class SpatialModel(SymbolicModel):
    """A :class:`plant.SymbolicModel` of a :class:`plant.chain.SerialChain` (module docstring).

    Beside the attributes of :class:`~plant.symbolic_model.SymbolicModel` (``M``, ``C``, ``G``,
    ``F``, ``tau_d``, ``forward_dynamics``, ``energy`` and their ``*_p`` forms), ``bias_expr`` is
    ``C qd + G`` by RNEA, and ``qdd_expr`` (hence ``forward_dynamics``) is CRBA + RNEA + ``L D L^T``.
    ``manipulator`` is the chain.
    """

    #: the placements and inertials every expression of the model is built from
    shared: tuple[Placements, Inertials]

    @cached_property
    def bias_expr(self) -> casadi.SX:
        """``b = C(q, qd) qd + G(q)`` by RNEA with ``qdd = 0``."""
        X, B = getattr(self, "shared", (None, None))
        return rnea(self.manipulator, self.q, self.qd, None, self.p, X=X, B=B)

    @cached_property
    def qdd_expr(self) -> casadi.SX:
        """``qdd`` by ``M = L D L^T`` of the CRBA ``M`` and the RNEA bias (module docstring)."""
        return forward_dynamics_expr(self)

    @cached_property
    def aba_qdd_expr(self) -> casadi.SX:
        """``qdd`` by the articulated-body algorithm (:func:`plant.spatial.aba_expr`), for comparison."""
        net = self.tau - self.F_expr - self.tau_d_expr
        return aba_expr(self.manipulator, self.q, self.qd, net, self.p)


def forward_dynamics_expr(model: SpatialModel) -> casadi.SX:
    """``qdd(t, q, qd, tau, p)`` by CRBA + RNEA + ``L D L^T`` (module docstring)."""
    from plant.absolute_dynamics import ldl_solve

    n = model.n
    rhs = model.tau - model.bias_expr - model.F_expr - model.tau_d_expr
    M = model.M_expr
    A = [[M[i, j] for j in range(n)] for i in range(n)]
    return _vec(ldl_solve(A, [rhs[i] for i in range(n)]))


def energy_expr(chain: SerialChain, q, qd, p, M: casadi.SX, X: Placements | None = None,
                B: Inertials | None = None) -> casadi.SX:
    """Mechanical energy ``T + V`` (module docstring).

    ``T = qd^T M qd / 2`` from the model's own ``M``; ``V`` from the heights ``z_k`` of the frame
    origins along ``u_g`` and the rows ``rho_k = W_k^T u_g``, carried out from the base
    (``z_k = z_{k-1} + rho_{k-1}^T r_k``, ``rho_k = E_k^T rho_{k-1}``), as
    ``V = -g sum_k (m_k z_k + rho_k^T h_k)``; ``X, B`` as for :func:`rnea`.
    """
    n = chain.n
    X = X or placements(chain, q)
    B = B or inertials(chain, p)
    g = p[parameter_slices(n)["g"]]
    rho = _constant(chain.gravity_direction)
    z = casadi.SX(0)
    V = casadi.SX(0)
    for k in range(n):
        z = z + _dot(rho, X.r[k])
        rho = casadi.mtimes(X.E[k].T, rho)
        V = V + B.m[k] * z + _dot(rho, B.h[k])
    T = 0.5 * casadi.bilin(M, qd, qd)
    return T - g * V


def derive_spatial(chain: SerialChain, name: str | None = None) -> SpatialModel:
    """The derived model of a spatial chain: eq. (1) with M by CRBA, C by Christoffel symbols of
    that M, G by RNEA (module docstring).

    Parameters
    ----------
    chain
        The chain as data (:func:`plant.from_urdf`, :func:`plant.robot`, :meth:`plant.Manipulator.chain`).
    name
        Label for tables; default ``chain.name``.
    """
    if not isinstance(chain, SerialChain):
        raise ConfigurationError(f"derive_spatial needs a plant.SerialChain, not {chain!r}")
    n = chain.n
    names = parameter_names(n)
    q, qd, t, tau, p = model_symbols(n, names)
    sl = parameter_slices(n)
    X = placements(chain, q)
    B = inertials(chain, p)
    M = crba(chain, q, p, X, B)
    G = rnea(chain, q, None, None, p, X=X, B=B)
    C = christoffel_C(M, q, qd)
    F = p[sl["F_c"]] * casadi.sign(qd) + p[sl["F_v"]] * qd
    tau_d = p[sl["d_amp"]] * casadi.sin(p[sl["d_omega"]] * t)
    model = SpatialModel(
        name=name or chain.name, q=q, qd=qd, t=t, tau=tau, p=p, p_names=names,
        p_values=chain.parameter_vector(), M_expr=M, C_expr=C, G_expr=G, F_expr=F, tau_d_expr=tau_d,
        energy_expr=energy_expr(chain, q, qd, p, M, X, B), manipulator=chain,
    )
    model.shared = (X, B)
    return model
