"""The switching points of a model for Model Exchange: every ``sign(z)`` of its right-hand side.

A Model Exchange importer integrates ``x' = f(t, x, u, p)`` with its own (variable-step) solver,
which needs ``f`` smooth between events.  The plant's Coulomb friction ``F_c sign(qd)`` (eq. (1),
``F(qd) = F_c sign(qd) + F_v qd``) is not: it jumps where a joint velocity crosses zero.  The
packager therefore finds every ``sign(z_j)`` node of the CasADi graph of ``f`` and ``g`` whose
argument depends on the time, the states or the inputs (a sign of parameters alone is a constant
of the run and stays), and builds the Model Exchange functions with a symbol ``s_j`` in its place:

.. math::

    \\dot x = f_{ME}(t, x, u, p, s), \\qquad y = g_{ME}(t, x, u, p, s), \\qquad
    z = z(t, x, u, p), \\qquad \\dot z = \\frac{\\partial z}{\\partial t}
        + \\frac{\\partial z}{\\partial x} f_{ME}(t, x, u, p, s),

with ``f_ME(t, x, u, p, sign(z)) = f(t, x, u, p)`` exactly.  The runtime (``c/fmu_runtime.c``)
holds ``s_j`` between events: the mode ``+1`` or ``-1`` while ``z_j`` keeps its sign (the event
indicator ``z_j`` tells the solver where it crosses zero), or, when ``z_j`` is at rest and
neither sign is consistent (a joint stuck by friction), the value in ``[-1, 1]`` that keeps
``dz_j/dt = 0``: Filippov's sliding mode, in which the friction balances the other torques.
Co-Simulation is unchanged: its RK4 stages evaluate ``sign`` itself.

Found by replaying the instructions of the expanded (SX) function with ``casadi.SX.unary`` and
``casadi.SX.binary``, so every other operation is the same node type on the same operands:
``f_ME`` with ``s = sign(z)`` is ``f`` bit for bit.  Two ``sign`` nodes of the same argument
node share one ``s_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi


@dataclass(frozen=True)
class Switching:
    """The Model Exchange form of a model (see the module docstring).

    ``z`` are the switching points' arguments, ``s`` their symbols; ``f`` and ``y`` the right-hand
    side and the outputs in terms of ``(t, x, u, p, s)``; ``z_state[j]`` the index of the state
    ``z_j`` is (``-1``: another expression).
    """

    t: casadi.SX
    x: casadi.SX
    u: casadi.SX
    p: casadi.SX
    s: casadi.SX
    f: casadi.SX
    y: casadi.SX
    z: casadi.SX
    z_state: tuple[int, ...]

    @property
    def n_z(self) -> int:
        return self.z.numel()

    def zdot(self) -> casadi.SX:
        """``dz/dt = dz/dt|partial + dz/dx f(t, x, u, p, s)`` (forward mode)."""
        tx = casadi.vertcat(self.t, self.x)
        return casadi.densify(casadi.jtimes(self.z, tx, casadi.vertcat(casadi.SX(1), self.f)))


def _replay(fun: casadi.Function, inputs: list[casadi.SX], varying: casadi.SX,
            points: dict[int, int], z: list[casadi.SX], s: list[casadi.SX]) -> list[casadi.SX]:
    """The outputs of ``fun`` rebuilt on ``inputs``, each ``sign`` of an argument that depends on
    ``varying`` replaced by a shared symbol (``points``: argument node hash -> index into ``z``
    and ``s``, filled here)."""
    work: dict[int, casadi.SX] = {}
    outs = [[casadi.SX(0)] * fun.nnz_out(i) for i in range(fun.n_out())]
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        ins = fun.instruction_input(k)
        out = fun.instruction_output(k)
        if op == casadi.OP_INPUT:
            work[out[0]] = inputs[ins[0]][ins[1]]
        elif op == casadi.OP_OUTPUT:
            outs[out[0]][out[1]] = work[ins[0]]
        elif op == casadi.OP_CONST:
            work[out[0]] = casadi.SX(fun.instruction_constant(k))
        elif op == casadi.OP_SIGN and casadi.depends_on(work[ins[0]], varying):
            arg = work[ins[0]]
            key = arg.element_hash()
            if key not in points:
                points[key] = len(z)
                z.append(arg)
                s.append(casadi.SX.sym(f"s_{len(s)}"))
            work[out[0]] = s[points[key]]
        elif len(ins) == 1:
            work[out[0]] = casadi.SX.unary(op, work[ins[0]])
        else:
            work[out[0]] = casadi.SX.binary(op, work[ins[0]], work[ins[1]])
    return [casadi.densify(casadi.SX(fun.sparsity_out(i), casadi.vertcat(*col) if col else casadi.SX(0, 1)))
            for i, col in enumerate(outs)]


def switching(ode: casadi.Function, output: casadi.Function) -> Switching:
    """The Model Exchange form of ``ode`` ``(t, x, u, p) -> xdot`` and ``output`` ``(t, x, u, p) -> y``.

    Both must be SX functions (``Function.expand()`` of an MX one).
    """
    nx, nu, np_ = ode.size1_in(1), ode.size1_in(2), ode.size1_in(3)
    t, x = casadi.SX.sym("t"), casadi.SX.sym("x", nx)
    u, p = casadi.SX.sym("u", nu), casadi.SX.sym("p", np_)
    varying = casadi.vertcat(t, x, u)
    points: dict[int, int] = {}
    z: list[casadi.SX] = []
    s: list[casadi.SX] = []
    f = _replay(ode, [t, x, u, p], varying, points, z, s)[0]
    y = _replay(output, [t, x, u, p], varying, points, z, s)[0]
    z_state = []
    for e in z:
        index = -1
        if e.is_symbolic():
            index = next((i for i in range(nx) if casadi.is_equal(e, x[i])), -1)
        z_state.append(index)
    return Switching(t=t, x=x, u=u, p=p, s=casadi.vertcat(*s) if s else casadi.SX(0, 1), f=f, y=y,
                     z=casadi.vertcat(*z) if z else casadi.SX(0, 1), z_state=tuple(z_state))
