"""One classical RK4 step of a model's ODE with the inputs held: staged, or in closed form.

Every FMU integrates ``xdot = f(t, x, u, p)`` over an internal step ``dt`` with ``u, p`` held
(zero-order hold), by the classical Runge-Kutta rule in one operation order, shared by the
generated code (``fmu_src.codegen``) and the monolithic reference (``cosim.master.reference``),
so that the two agree bit for bit:

.. math::

    k_1 &= f(t, x), \\quad k_2 = f(t + \\tfrac{dt}{2}, x + \\tfrac{dt}{2} k_1), \\quad
    k_3 = f(t + \\tfrac{dt}{2}, x + \\tfrac{dt}{2} k_2), \\quad k_4 = f(t + dt, x + dt\\, k_3) \\\\
    x^+ &= x + \\tfrac{dt}{6} (((k_1 + 2 k_2) + 2 k_3) + k_4)

(:func:`staged`; ``half = dt/2`` and ``sixth = dt/6`` are computed once by the caller).

**Closed form for adaptation laws** (:func:`affine`).  The weight laws of the ARNN (38) and of
the RBFNN baseline have, with the inputs held, one scalar affine equation per weight,

.. math::

    \\dot x_i = a_i(t)\\, x_i + b_i(t), \\qquad b_i(t) = H_i\\, T_i(t),

where ``a_i = -eta k ||z2(t)||`` (the e-modification) is shared by a whole block of weights and
``b_i`` is the gradient term, a product of factors that depend only on the held inputs and the
parameters (``H_i = k Xi_l``, the gain times an RBF basis value) and factors that also depend on
time through the reference trajectory (``T_i = alpha1'_j(t) z2_k(t)``, shared by the ``m``
weights of one row).  RK4 applied to such an equation is linear in ``x_i`` and in ``b_i`` at the
three stage times, so the step is exactly

.. math::

    x_i^+ = x_i + (D_i\\, x_i + H_i\\, ((w_{1,i} T_i(t) + w_{2,i} T_i(t + \\tfrac{dt}{2})) + w_{3,i} T_i(t + dt))),

where ``1 + D, w_1, w_2, w_3`` are the coefficients of ``x, b(t), b(t + dt/2), b(t + dt)`` in the
staged formula above applied to the scalar equation (:func:`affine_coefficients`; for a constant
``a``, ``1 + D`` is the RK4 stability polynomial ``1 + z + z^2/2 + z^3/6 + z^4/24`` of ``z = a dt``).
They depend on ``a`` alone, so they are computed once per block, and the inner parenthesis once
per row: 4 operations per weight instead of about 27 for the four stages.  The result is the
same RK4 step, to round-off (the sums are associated differently), not a different rule: the
tests compare it with :func:`staged` for the models that use it.

:func:`step_function` chooses: the closed form when ``f`` is affine in ``x`` with a diagonal
Jacobian that does not depend on ``x``, the staged rule otherwise (the plant, the servo variant
of the ARNN, whose projection makes the weight law nonlinear).
"""

from __future__ import annotations

import casadi


def staged(ode, t, x, k1, u, p, dt, half, sixth):
    """One classical RK4 step with the first stage ``k1 = f(t, x, u, p)`` given (module docstring)."""
    k2 = ode(t + half, x + half * k1, u, p)
    k3 = ode(t + half, x + half * k2, u, p)
    k4 = ode(t + dt, x + dt * k3, u, p)
    return x + sixth * (((k1 + 2.0 * k2) + 2.0 * k3) + k4)


def affine_coefficients(a1, a2, a3, dt, half, sixth):
    """``(D, w1, w2, w3)``: RK4 on ``x' = a(t) x + b(t)`` is ``x + (D x + w1 b(t) + w2 b(t + dt/2) + w3 b(t + dt))``.

    ``a1, a2, a3`` are ``a`` at ``t, t + dt/2, t + dt``.  The coefficients are those of the staged
    formula of :func:`staged`, carried through it as linear forms in ``(x, b1, b2, b3)``; ``D = P - 1``
    is kept apart from the ``1`` so that the increment is computed to its own relative precision and
    added to ``x`` last, as in the staged formula.
    """
    def stage(a, X, s):  # k = a X + b_s
        k = [a * c for c in X]
        k[s] = k[s] + 1.0
        return k

    def plus(scale, k):  # x + scale k
        return [(1.0 if i == 0 else 0.0) + scale * c for i, c in enumerate(k)]

    k1 = stage(a1, [1.0, 0.0, 0.0, 0.0], 1)
    k2 = stage(a2, plus(half, k1), 2)
    k3 = stage(a2, plus(half, k2), 2)
    k4 = stage(a3, plus(dt, k3), 3)
    total = [((c1 + 2.0 * c2) + 2.0 * c3) + c4 for c1, c2, c3, c4 in zip(k1, k2, k3, k4)]
    return tuple(sixth * c for c in total)


def _factors(e) -> list:
    """The operands of the product tree ``e`` (``e`` itself when it is not a product)."""
    if e.is_op(casadi.OP_MUL):
        return _factors(e.dep(0)) + _factors(e.dep(1))
    return [e]


def _product(factors):
    out = None
    for f in factors:
        out = f if out is None else out * f
    return casadi.SX(1.0) if out is None else out


def _split(b, t) -> tuple:
    """``b = H T``: the product of the factors of ``b`` free of ``t``, and of the others."""
    held, timed = [], []
    for f in _factors(b):
        (timed if casadi.depends_on(f, t) else held).append(f)
    return _product(held), _product(timed)


def is_affine_diagonal(ode: casadi.Function) -> bool:
    """Whether ``f(t, x, u, p)`` is ``a(t, u, p) * x + b(t, u, p)`` entry by entry (SX only)."""
    if not ode.is_a("SXFunction") or ode.size1_in(1) == 0:
        return False
    t, x, u, p = (casadi.SX.sym(name, ode.size1_in(i)) for i, name in enumerate("txup"))
    J = casadi.jacobian(ode(t, x, u, p), x)
    rows, cols = J.sparsity().get_triplet()
    return all(r == c for r, c in zip(rows, cols)) and not casadi.depends_on(J, x)


def affine(ode: casadi.Function, t, x, u, p, dt, half, sixth):
    """The closed-form RK4 step of an affine-diagonal ``ode`` on SX symbols (module docstring)."""
    x_next, stage1, _ = affine_first_stage(ode, t, x, u, p, dt, half, sixth)
    return x_next


def affine_first_stage(ode: casadi.Function, t, x, u, p, dt, half, sixth):
    """The closed-form step, what it takes from the first stage, and the step with that given.

    Returns ``(x_next, stage1, given)``: :func:`affine`'s ``x_next``; ``stage1``, the ``2 n_x``
    values of time ``t`` it uses, ``a_i(t)`` then ``T_i(t)`` (they do not depend on ``x``); and
    ``given(values)``, the same ``x_next`` with ``values`` in place of ``stage1``.  An output
    evaluation at the communication point computes most of ``stage1`` anyway (the reference
    trajectory and the errors at ``t``), so it can hand them to the step, as ``k1`` is handed
    to the staged rule; with the values it computed, ``given`` is ``x_next`` bit for bit.
    """
    nx = ode.size1_in(1)
    xs = casadi.SX.sym("xs", nx)
    rate = casadi.Function("rate", [t, xs, u, p], [casadi.diag(casadi.jacobian(ode(t, xs, u, p), xs))])
    zero = casadi.SX.zeros(nx, 1)
    times = (t, t + half, t + dt)
    a = [rate(tau, zero, u, p) for tau in times]
    b = [ode(tau, zero, u, p) for tau in times]
    a1, T1 = casadi.SX.sym("a1", nx), casadi.SX.sym("T1", nx)  # placeholders of stage1
    x_next, T1_values = [], []
    for i in range(nx):
        D, w1, w2, w3 = affine_coefficients(a1[i], a[1][i], a[2][i], dt, half, sixth)
        H, T1_i = _split(b[0][i], t)
        T2 = _split(b[1][i], t)[1]
        T3 = _split(b[2][i], t)[1]
        T1_values.append(T1_i)
        x_next.append(x[i] + (D * x[i] + H * ((w1 * T1[i] + w2 * T2) + w3 * T3)))
    placeholders = casadi.vertcat(a1, T1)
    with_placeholders = casadi.vertcat(*x_next)

    def given(values):
        return casadi.substitute(with_placeholders, placeholders, casadi.densify(values))

    stage1 = casadi.densify(casadi.vertcat(a[0], *T1_values))  # a rate may be a structural 0
    return given(stage1), stage1, given


def step_function(ode: casadi.Function, name: str = "rk4_step") -> tuple[casadi.Function, bool]:
    """``(t, x, u, p, dt, half, sixth) -> x_next``: one RK4 step, and whether it is the closed form.

    The closed form (:func:`affine`) when :func:`is_affine_diagonal`, else :func:`staged` with
    ``k1 = f(t, x, u, p)``.
    """
    closed = is_affine_diagonal(ode)
    kind = casadi.SX if ode.is_a("SXFunction") else casadi.MX
    t, dt, half, sixth = (kind.sym(s) for s in ("t", "dt", "half", "sixth"))
    x, u, p = (kind.sym(s, ode.size1_in(i + 1)) for i, s in enumerate("xup"))
    if closed:
        x_next = affine(ode, t, x, u, p, dt, half, sixth)
    else:
        x_next = staged(ode, t, x, ode(t, x, u, p), u, p, dt, half, sixth)
    return (casadi.Function(name, [t, x, u, p, dt, half, sixth], [x_next],
                            ["t", "x", "u", "p", "dt", "half", "sixth"], ["x_next"]), closed)
