"""Exact evaluation of a CasADi SX graph in a sympy polynomial ring (the Property 2 proof engine).

CasADi cannot prove trigonometric identities, so the proof that
``N + N^T = 0`` (Property 2, eq. (3)) is done in computer algebra: the SX graph
of a :class:`casadi.Function` is replayed instruction by instruction in the
polynomial ring

.. math::

    \\mathbb{Q}[\\text{inputs},\\ \\sin a_1, \\cos a_1,\\ \\sin a_2, \\cos a_2, \\dots]

(``sympy.polys.rings``), where every distinct trigonometric argument ``a_i``
(itself a polynomial in the inputs, identified exactly) gives two new
independent indeterminates, and every floating-point constant enters as the
exact rational it represents.  Arithmetic in this ring is exact and its zero
test is decisive.  If an output reduces to the zero polynomial with
``sin a_i, cos a_i`` treated as *independent* indeterminates, it is zero for
every value of them, in particular for the true sines and cosines: a proof
that the expression vanishes identically, for all inputs (parameters
included).  The converse does not hold (an expression that is zero only via
``sin^2 + cos^2 = 1`` stays nonzero here), so a nonzero result proves
nothing by itself; the callers then look for a numerical counterexample.
"""

from __future__ import annotations

from fractions import Fraction

import casadi
from sympy import QQ
from sympy.polys.rings import ring

from plant.errors import PlantError

_OPS = {getattr(casadi, k): k for k in dir(casadi) if k.startswith("OP_")}
_TRIG = ("OP_SIN", "OP_COS")


class NotPolynomialError(PlantError):
    """The graph has an operation outside the ring (sign, sqrt, division by a variable, nested trig)."""


def _binary(op: str, a, b):
    if op == "OP_ADD":
        return a + b
    if op == "OP_SUB":
        return a - b
    if op == "OP_MUL":
        return a * b
    raise KeyError(op)


def _replay(f: casadi.Function, R, inputs, trig):
    """Replay ``f`` in ring ``R``.

    ``inputs[i][k]`` is the ring element of nonzero ``k`` of input ``i``;
    ``trig(k, op, arg)`` returns the value of trig instruction ``k``, or ``None``.
    A ``None`` operand propagates (pass 1 uses it to skip what depends on trig).
    Returns the outputs as lists of ring elements (``None`` where poisoned).
    """
    w: dict[int, object] = {}
    out: list[list[object]] = [[R.zero] * f.nnz_out(i) for i in range(f.n_out())]
    for k in range(f.n_instructions()):
        op = _OPS[f.instruction_id(k)]
        a = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == "OP_INPUT":
            w[o[0]] = inputs[a[0]][a[1]]
            continue
        if op == "OP_OUTPUT":
            out[o[0]][o[1]] = w[a[0]]
            continue
        if op == "OP_CONST":
            try:
                c = Fraction(f.instruction_constant(k))  # the exact value of the double
            except (OverflowError, ValueError):
                raise NotPolynomialError(f"{f.name()}: non-finite constant {f.instruction_constant(k)}") from None
            w[o[0]] = R(QQ(c.numerator, c.denominator))
            continue
        args = [w[i] for i in a]
        if op in _TRIG:
            w[o[0]] = trig(k, op, args[0])
            continue
        if any(x is None for x in args):
            w[o[0]] = None
            continue
        if op in ("OP_ADD", "OP_SUB", "OP_MUL"):
            w[o[0]] = _binary(op, args[0], args[1])
        elif op == "OP_NEG":
            w[o[0]] = -args[0]
        elif op == "OP_TWICE":
            w[o[0]] = 2 * args[0]
        elif op == "OP_SQ":
            w[o[0]] = args[0] ** 2
        elif op in ("OP_DIV", "OP_INV"):
            num, den = (args[0], args[1]) if op == "OP_DIV" else (R.one, args[0])
            if not den.is_ground or den == 0:
                raise NotPolynomialError(f"{f.name()}: division by a non-constant expression")
            w[o[0]] = num * R(1 / den.LC)
        elif op in ("OP_CONSTPOW", "OP_POW"):
            e = args[1]
            if not e.is_ground or e.LC.denominator != 1 or e.LC < 0:
                raise NotPolynomialError(f"{f.name()}: power with a non-integer exponent")
            w[o[0]] = args[0] ** int(e.LC)
        else:
            raise NotPolynomialError(f"{f.name()}: operation {op} is not polynomial")
    return out


def polynomial_outputs(f: casadi.Function):
    """Evaluate ``f`` exactly in a polynomial ring.

    Returns
    -------
    (R, outputs, atoms)
        The sympy ring, ``outputs[i][k]`` the ring element of nonzero ``k`` of
        output ``i``, and ``atoms``: the trig arguments, as polynomials in the
        inputs, in the order of the generators ``s0, c0, s1, c1, ...``.

    Raises
    ------
    NotPolynomialError
        If ``f`` uses an operation outside the ring.
    """
    if not f.is_a("SXFunction"):
        f = f.expand()
    names = [f"x{i}_{k}" for i in range(f.n_in()) for k in range(f.nnz_in(i))]

    def split(gens):
        it = iter(gens)
        return [[next(it) for _ in range(f.nnz_in(i))] for i in range(f.n_in())]

    # pass 1: the trig arguments as exact polynomials of the inputs (trig values poisoned)
    R1, *g1 = ring(",".join(names), QQ)
    gens1 = list(g1[0]) if len(g1) == 1 and isinstance(g1[0], tuple) else list(g1)
    keys: dict[tuple, int] = {}
    atom_of: dict[int, str] = {}
    atoms: list[object] = []

    def trig1(k, op, arg):
        if arg is None:
            raise NotPolynomialError(f"{f.name()}: a trigonometric function of a trigonometric function")
        key = tuple(sorted(arg.items()))
        if key not in keys:
            keys[key] = len(keys)
            atoms.append(arg)
        atom_of[k] = f"{'s' if op == 'OP_SIN' else 'c'}{keys[key]}"
        return None

    _replay(f, R1, split(gens1), trig1)

    # pass 2: sin/cos of each distinct argument are independent indeterminates
    atom_names = [f"{sc}{i}" for i in range(len(keys)) for sc in ("s", "c")]
    R2, *g2 = ring(",".join(names + atom_names), QQ)
    gens2 = list(g2[0]) if len(g2) == 1 and isinstance(g2[0], tuple) else list(g2)
    by_name = dict(zip(names + atom_names, gens2))

    def trig2(k, op, arg):
        return by_name[atom_of[k]]

    outputs = _replay(f, R2, split(gens2[: len(names)]), trig2)
    return R2, outputs, atoms


def vanishes_identically(f: casadi.Function, pythagorean: bool = False) -> tuple[bool, int]:
    """Whether every output entry of ``f`` is the zero polynomial; also the number of nonzero entries.

    ``True`` is a proof that the outputs are zero for all inputs (module
    docstring).  With ``pythagorean=True`` each entry is first reduced modulo
    ``sin^2 a + cos^2 a = 1`` (:func:`reduce_pythagorean`), still exact and
    still a proof, and able to see a little more.
    """
    R, outputs, _ = polynomial_outputs(f)
    entries = [e for out in outputs for e in out]
    if pythagorean:
        entries = [reduce_pythagorean(R, e) for e in entries]
    nonzero = sum(1 for e in entries if e != 0)
    return nonzero == 0, nonzero


def pythagorean_basis(R) -> list:
    """The ideal ``(s_i^2 + c_i^2 - 1)`` of every atom pair in ``R``, as a list of ring elements.

    In the ring's lex order the leading terms ``s_i^2`` are pairwise coprime,
    so the list is a Groebner basis and remainder on division by it is the
    unique normal form modulo ``sin^2 + cos^2 = 1``.
    """
    names = [str(s) for s in R.symbols]
    gens = dict(zip(names, R.gens))
    out = []
    i = 0
    while f"s{i}" in gens:
        out.append(gens[f"s{i}"] ** 2 + gens[f"c{i}"] ** 2 - 1)
        i += 1
    return out


def reduce_pythagorean(R, poly):
    """``poly`` in normal form modulo ``sin^2 a + cos^2 a = 1`` (exact; equal as a function)."""
    basis = pythagorean_basis(R)
    return poly.rem(basis) if basis else poly
