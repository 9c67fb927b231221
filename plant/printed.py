"""The paper's printed M, C, G (section 4), transcribed literally, for comparison only.

This model is *not* a consistent mechanical model and is never used to
simulate the plant; it exists so that :mod:`plant.properties` can show where
it breaks Properties 1 and 2.  Symbols: the paper's ``p_k`` (masses) are
``m[k]`` here, ``l_k`` are ``l[k]``.

Transcription decisions (each also marked where it is implemented):

D1.
    ``M11`` is taken exactly as printed, including its last term
    ``1/2 l2 (l1 + l3 cos(q2+q3) + l2 cos(q2^2))``, which has no mass factor
    (so it is not even dimensionally an inertia).
D2.
    ``cos(q2^2)`` is read as printed: the cosine of ``q2`` squared (it is
    probably a garbled ``cos^2(q2)`` or ``cos(q2)``, but no reading is
    better justified than another, so the literal one is kept).
D3.
    ``cos(q2 + q3)^2`` is read as ``(cos(q2 + q3))^2``.
D4.
    The paper prints a formula labelled ``M12`` and later declares
    ``M12 = M13 = M21 = M31 = 0``; it never prints ``M22``.  The formula
    labelled ``M12`` is used as ``M22``: ``M22`` is otherwise missing (an
    ``M`` without it is singular), the later line fixes ``M12 = 0``, and the
    formula has the shape of a diagonal entry (constant ``l2^2`` terms plus
    ``cos`` terms).  ``M12 = M13 = M21 = M31 = 0`` as printed.
D5.
    ``M23 = M32`` and ``M33`` as printed.
D6.
    ``C`` entries exactly as printed, including ``C31``'s last term
    ``p3 l2 l3 sin(q2 + q3) (2 qd2 + qd1 + qd3)`` (``sin(q2+q3)`` kept, not
    corrected to ``sin(q3)``), and ``C33 = 0``.
D7.
    ``G`` as printed (it equals the derived G of the tip-mass arm).
D8.
    ``F = F_c sign(qd)`` and ``tau_d = d_amp sin(d_omega t)`` as for the derived model,
    with the paper's values ``F_c = 2``, ``d_amp = 2``, ``d_omega = 1``.
"""

from __future__ import annotations

import casadi

from plant.paper import PAPER_MASSES, PAPER_LENGTHS
from plant.symbolic_model import SymbolicModel

_NAMES = (
    "m[1]", "m[2]", "m[3]", "l[1]", "l[2]", "l[3]", "g",
    "F_c[1]", "F_c[2]", "F_c[3]", "d_amp[1]", "d_amp[2]", "d_amp[3]", "d_omega",
)


def printed_model() -> SymbolicModel:
    """The paper's printed three-link M, C, G with the paper's values (decisions D1-D8 above)."""
    q = casadi.SX.sym("q", 3)
    qd = casadi.SX.sym("qd", 3)
    t = casadi.SX.sym("t")
    tau = casadi.SX.sym("tau", 3)
    p = casadi.SX.sym("p", len(_NAMES))
    for i, nm in enumerate(_NAMES):
        p[i] = casadi.SX.sym(nm)
    p1, p2, p3, l1, l2, l3, g = (p[i] for i in range(7))
    F_c, d_amp, d_omega = p[7:10], p[10:13], p[13]
    q1, q2, q3 = q[0], q[1], q[2]
    qd1, qd2, qd3 = qd[0], qd[1], qd[2]
    cos, sin = casadi.cos, casadi.sin

    M = casadi.SX.zeros(3, 3)
    # D1, D2: M11 literally, with cos(q2^2) and the mass-less last term
    M[0, 0] = (p2 * (l1 + 0.5 * l2 * cos(q2)) ** 2 + p1 * l1**2 / 3
               + 0.5 * l2 * (l1 + l3 * cos(q2 + q3) + l2 * cos(q2**2)))
    # D4 (formula printed as "M12" used as M22), D2, D3
    M[1, 1] = (p2 * l2**2 / 4 + p1 * l3**2 / 12 + p3 * l2**2 / 4 + p1 * l3**2 / 12 * cos(q2 + q3) ** 2
               + p1 * l2**2 / 12 * cos(q2**2) + p3 * l1 * l3 * cos(q2 + q3) + 2 * p3 * l2 * l3 * cos(q3))
    # D5
    M[1, 2] = M[2, 1] = p1 * l3**2 / 12 + p3 * l2 * l3 * cos(q3) / 4
    M[2, 2] = (p1 / 12 + p3 / 4) * l3**2
    # D4: M12 = M13 = M21 = M31 = 0 (already zero)

    C = casadi.SX.zeros(3, 3)  # D6: every entry as printed
    C[0, 0] = (-2 * (p2 + p3) * l1 * l2 * sin(q2) * qd2 - 2 * p3 * l2 * l3 * sin(q3) * qd3
               - 2 * p3 * l1 * l3 * sin(q2 + q3) * (qd2 + qd3))
    C[0, 1] = (-(p2 + p3) * l1 * l2 * sin(q2) * qd2 - p3 * l1 * l3 * sin(q2 + q3) * qd2
               - 2 * p3 * l2 * l3 * sin(q3) * qd3 - 2 * p3 * l1 * l3 * sin(q2 + q3) * qd3)
    C[0, 2] = -p3 * l2 * l3 * sin(q3) * qd3 - p3 * l1 * l3 * sin(q2 + q3) * qd3
    C[1, 0] = (-(p2 + p3) * l1 * l2 * sin(q2) * qd2 - p3 * l1 * l3 * sin(q2 + q3) * (qd2 + qd3)
               - 2 * p3 * l2 * l3 * sin(q3) * qd3 + (p2 + p3) * l1 * l2 * sin(q2) * (qd2 + qd1)
               + p3 * l1 * l3 * sin(q2 + q3) * (qd2 + qd1 + qd3))
    C[1, 1] = -2 * p3 * l2 * l3 * sin(q3) * qd3
    C[1, 2] = -p3 * l2 * l3 * sin(q3) * qd3
    C[2, 0] = (-p3 * l1 * l3 * sin(q2 + q3) * (qd2 + qd3) - p3 * l2 * l3 * sin(q3) * qd3
               + p3 * l1 * l3 * sin(q2 + q3) * (qd2 + qd1 + qd3)
               + p3 * l2 * l3 * sin(q2 + q3) * (2 * qd2 + qd1 + qd3))
    C[2, 1] = p3 * l2 * l3 * sin(q3) * qd3
    # C[2, 2] = 0 as printed

    G = casadi.vertcat(  # D7
        (p1 + p2 + p3) * g * l1 * sin(q1) + (p2 + p3) * g * l2 * sin(q1 + q2) + p3 * g * l3 * sin(q1 + q2 + q3),
        (p2 + p3) * g * l2 * sin(q1 + q2) + p3 * g * l3 * sin(q1 + q2 + q3),
        p3 * g * l3 * sin(q1 + q2 + q3),
    )
    F = F_c * casadi.sign(qd)  # D8
    tau_d = d_amp * sin(d_omega * t)
    values = (*PAPER_MASSES, *PAPER_LENGTHS, 10.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 1.0)
    return SymbolicModel(
        name="printed (paper, as printed)", q=q, qd=qd, t=t, tau=tau, p=p,
        p_names=_NAMES, p_values=values, M_expr=M, C_expr=C, G_expr=G, F_expr=F, tau_d_expr=tau_d,
    )
