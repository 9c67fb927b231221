"""The plant as Modelica source, and its round trip through pymoca back into CasADi.

:func:`modelica_source` writes a derived model as a Modelica ``model``:
parameters with units, ranges and descriptions (from
:meth:`plant.arm.Manipulator.parameters`), the input ``tau``, the outputs
``q``, ``qd`` with start values ``q0``, ``qd0`` (``fixed = true``), and the
scalar equations of eq. (1)

.. math::

    \\dot q = q_d, \\qquad
    \\sum_j M_{ij}(q)\\, \\dot q_{d,j} + (C(q, q_d) q_d)_i + G_i(q) + F_i(q_d) + \\tau_{d,i}(t) = \\tau_i .

``M``, ``C qd`` and ``G`` are printed from the CasADi derivation as exact
polynomials in the parameters, the velocities and ``sin``/``cos`` of the
absolute link angles (:mod:`plant.exact_algebra`; every coefficient is an
exactly representable double, printed with ``repr``), reduced modulo
``sin^2 + cos^2 = 1`` (an exact normal form, equal as a function), so the text
*is* the derived model, with nothing re-derived by hand.  ``F`` uses Modelica's
``sign()`` and ``tau_d`` its ``time``; pymoca's CasADi backend supports both
(``sign(0) = 0``, as in CasADi).

:func:`load_modelica_dynamics` reads the text back with pymoca
(``pymoca.backends.casadi.api.transfer_model``, protected variables
eliminated) and solves the DAE residual ``r(t, x, der(x), u, p) = 0``, which is
linear in ``der(x)``, for ``qdd``.  pymoca's compile time grows steeply with
the length of the expressions: about 2 s for n = 3 and 90 s for n = 6 on the
development machine, so the tests round-trip n = 2 and 3 only.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import casadi

from plant.arm import PARAMETER_KINDS, parameter_names
from plant.chain import SerialChain
from plant.errors import ConfigurationError, ModelicaError
from plant.exact_algebra import polynomial_outputs, reduce_pythagorean
from plant.symbolic_model import SymbolicModel


def _number(c: Fraction | float) -> str:
    x = float(c)
    if Fraction(x) != Fraction(c):
        raise ModelicaError(f"coefficient {c} is not an exactly representable double")
    return repr(x)


def _sum_text(terms: list[str]) -> str:
    """``t1 + t2 + ...`` as a balanced tree of parenthesised groups of at most 16 terms.

    pymoca builds a nested object per binary operator and recurses over it, so
    one flat sum of a thousand terms (n = 6) exceeds Python's recursion
    limit; grouping keeps the nesting depth logarithmic.
    """
    if len(terms) <= _GROUP:
        text = " ".join(terms).strip()
        return text[2:] if text.startswith("+ ") else "-" + text[2:]
    size = -(-len(terms) // _GROUP)
    groups = [terms[i:i + size] for i in range(0, len(terms), size)]
    return " + ".join(f"({_sum_text(g)})" for g in groups)


_GROUP = 16


def _poly_text(poly, names: list[str]) -> str:
    """A ring element as a Modelica expression; ``names[i]`` is generator ``i``'s text."""
    if poly == 0:
        return "0"
    parts: list[str] = []
    for monom, coeff in poly.terms():
        factors = [n if e == 1 else f"{n}^{e}" for n, e in zip(names, monom) if e]
        c = Fraction(int(coeff.numerator), int(coeff.denominator))
        sign = "-" if c < 0 else "+"
        c = abs(c)
        if not factors:
            body = _number(c)
        elif c == 1:
            body = "*".join(factors)
        else:
            body = _number(c) + "*" + "*".join(factors)
        parts.append(f"{sign} {body}")
    return _sum_text(parts)


def _modelica_array(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def modelica_source(model: SymbolicModel, model_name: str = "ManipulatorPlant") -> str:
    """The Modelica text of a derived model (module docstring).

    Raises
    ------
    ConfigurationError
        ``model`` is not derived from a :class:`plant.Manipulator` (the printed
        model has no declarations), or ``model_name`` is not an identifier.
    """
    if not isinstance(model, SymbolicModel) or model.manipulator is None:
        raise ConfigurationError("modelica_source needs a derived model (plant.paper_arm(), plant.derive_model(...))")
    if isinstance(model.manipulator, SerialChain):
        from plant.modelica_spatial import spatial_modelica_source

        return spatial_modelica_source(model, model_name)
    if not model_name.isidentifier():
        raise ConfigurationError(f"model_name {model_name!r} is not a Modelica identifier")
    n = model.n
    arm = model.manipulator
    f = casadi.Function("plant_terms", [model.q, model.qd, model.p],
                        [model.M_expr, casadi.mtimes(model.C_expr, model.qd), model.G_expr])
    R, outputs, atoms = polynomial_outputs(f)
    # normal form modulo sin^2 + cos^2 = 1: exact, equal as a function, and shorter
    M_nz, Cqd_nz, G_nz = ([reduce_pythagorean(R, e) for e in out] for out in outputs)
    input_names = ([f"q[{k}]" for k in range(1, n + 1)] + [f"qd[{k}]" for k in range(1, n + 1)]
                   + list(parameter_names(n)))
    atom_text = [_poly_text(a, input_names) for a in atoms]
    gen_names = input_names + [f"{fn}({a})" for a in atom_text for fn in ("sin", "cos")]

    M_sp = model.M_expr.sparsity()
    M_text = {}
    for k, (i, j) in enumerate(zip(*M_sp.get_triplet())):
        M_text[(i, j)] = _poly_text(M_nz[k], gen_names)

    def vec_text(expr, nz):
        rows = expr.sparsity().row()
        out = ["0"] * n
        for k, i in enumerate(rows):
            out[i] = _poly_text(nz[k], gen_names)
        return out

    Cqd_text = vec_text(casadi.mtimes(model.C_expr, model.qd), Cqd_nz)
    G_text = vec_text(model.G_expr, G_nz)

    decl = {pd.name: pd for pd in arm.parameters()}
    lines = [
        f"model {model_name}",
        f'  "{n}-link planar manipulator in a vertical plane ({model.name}): '
        'M(q) der(qd) + C(q, qd) qd + G(q) + F(qd) + tau_d(t) = tau, eq. (1) of Vu Thi Yen (2022), '
        'M, C, G derived from the Lagrangian (generated by plant.modelica)"',
    ]
    for kind in PARAMETER_KINDS:
        symbol, unit, desc, lower, strict = kind.name, kind.unit, kind.description, kind.lower, kind.lower_strict
        if kind.per_joint:
            names = [f"{symbol}[{k}]" for k in range(1, n + 1)]
            attrs = [f'each unit="{unit}"'] + ([f"each min={lower!r}"] if lower is not None else [])
            text = desc.format(k="k", k1="k+1", km="link k-1 (the vertical for k = 1)")
            value = _modelica_array(decl[nm].start for nm in names)
            lines.append(f"  parameter Real {symbol}[{n}]({', '.join(attrs)}) = {value}\n"
                         f'    "{text}, k = 1..{n}{" (> 0)" if strict else ""}";')
        else:
            attrs = [f'unit="{unit}"'] + ([f"min={lower!r}"] if lower is not None else [])
            lines.append(f"  parameter Real {symbol}({', '.join(attrs)}) = {decl[symbol].start!r}\n"
                         f'    "{desc}";')
    unit = {sg.name.split("[")[0]: sg.unit for sg in arm.signals()}
    lines += [
        f'  input Real tau[{n}](each unit="{unit["tau"]}") "joint torques";',
        f'  output Real q[{n}](each unit="{unit["q"]}", start=q0, each fixed=true) "joint angles";',
        f'  output Real qd[{n}](each unit="{unit["qd"]}", start=qd0, each fixed=true) "joint angular velocities";',
        "protected",
        f'  Real M[{n},{n}] "inertia matrix M(q)";',
        f'  Real Cqd[{n}](each unit="N.m") "Coriolis and centripetal torques C(q, qd) qd";',
        f'  Real G[{n}](each unit="N.m") "gravity torques G(q)";',
        f'  Real F[{n}](each unit="N.m") "friction torques F(qd) = F_c sign(qd) + F_v qd";',
        f'  Real tau_d[{n}](each unit="N.m") "disturbance torques d_amp sin(d_omega t)";',
        "equation",
        "  der(q) = qd;",
    ]
    for i in range(n):
        for j in range(n):
            lines.append(f"  M[{i + 1},{j + 1}] = {M_text.get((i, j), '0')};")
    for i in range(n):
        lines.append(f"  Cqd[{i + 1}] = {Cqd_text[i]};")
    for i in range(n):
        lines.append(f"  G[{i + 1}] = {G_text[i]};")
    lines += motion_equations(n, ("Cqd", "G"))
    lines.append(f"end {model_name};")
    return "\n".join(lines) + "\n"


def motion_equations(n: int, terms: tuple[str, ...]) -> list[str]:
    """The friction, disturbance and eq. (1) lines of a plant's source,
    ``sum_j M[i,j]*der(qd[j]) + <terms>[i] + F[i] + tau_d[i] = tau[i]``."""
    lines = [f"  F[{k}] = F_c[{k}]*sign(qd[{k}]) + F_v[{k}]*qd[{k}];" for k in range(1, n + 1)]
    lines += [f"  tau_d[{k}] = d_amp[{k}]*sin(d_omega*time);" for k in range(1, n + 1)]
    for i in range(1, n + 1):
        acc = " + ".join(f"M[{i},{j}]*der(qd[{j}])" for j in range(1, n + 1))
        extra = "".join(f" + {term}[{i}]" for term in terms)
        lines.append(f"  {acc}{extra} + F[{i}] + tau_d[{i}] = tau[{i}];")
    return lines


def write_modelica(model: SymbolicModel, folder: str | Path, model_name: str = "ManipulatorPlant") -> Path:
    """Write ``<folder>/<model_name>.mo`` and return its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{model_name}.mo"
    path.write_text(modelica_source(model, model_name))
    return path


def load_modelica_dynamics(folder: str | Path, model_name: str, n: int,
                           names: Sequence[str] | None = None) -> casadi.Function:
    """Read ``<folder>/<model_name>.mo`` with pymoca and return ``qdd(t, q, qd, tau, p)``.

    ``p`` is ordered as ``names`` (matched by name): default :func:`plant.arm.parameter_names`, a
    spatial model's ``p_names`` for its source (:mod:`plant.modelica_spatial`).

    Raises
    ------
    ModelicaError
        pymoca cannot read the model, or its variables are not those of the plant.
    """
    try:
        from pymoca.backends.casadi.api import transfer_model
    except ImportError as exc:  # pragma: no cover - pymoca is a declared dependency
        raise ModelicaError(f"pymoca is not installed ({exc}); pip install pymoca") from None
    try:
        dae = transfer_model(
            str(folder), model_name,
            {"replace_constant_values": True, "expand_mx": True, "expand_vectors": True,
             "eliminable_variable_expression": r"(M|Cqd|G|F|tau_d|b|w)\[.*"},
        )
    except Exception as exc:  # pymoca raises many kinds; report them as one
        raise ModelicaError(f"pymoca could not read {model_name} in {folder}: {exc}") from exc
    if dae.alg_states:
        raise ModelicaError(f"{model_name}: algebraic variables left after elimination: {dae.alg_states}")
    f = dae.dae_residual_function
    state_names = [v.symbol.name() for v in dae.states]
    param_names = [v.symbol.name() for v in dae.parameters]
    input_names = [v.symbol.name() for v in dae.inputs]
    q_names = [f"q[{k}]" for k in range(1, n + 1)]
    qd_names = [f"qd[{k}]" for k in range(1, n + 1)]
    ours = list(parameter_names(n) if names is None else names)
    if sorted(state_names) != sorted(q_names + qd_names) or sorted(param_names) != sorted(ours) \
            or sorted(input_names) != sorted(f"tau[{k}]" for k in range(1, n + 1)):
        raise ModelicaError(f"{model_name}: unexpected variables: states {state_names}, inputs {input_names}, "
                            f"parameters {param_names}")
    t = casadi.SX.sym("t")
    q = casadi.SX.sym("q", n)
    qd = casadi.SX.sym("qd", n)
    tau = casadi.SX.sym("tau", n)
    p = casadi.SX.sym("p", len(ours))
    xdot = casadi.SX.sym("xdot", 2 * n)
    by_name = {**{nm: q[i] for i, nm in enumerate(q_names)}, **{nm: qd[i] for i, nm in enumerate(qd_names)}}
    x_in = casadi.vertcat(*[by_name[nm] for nm in state_names])
    u_in = casadi.vertcat(*[tau[int(nm[4:-1]) - 1] for nm in input_names])
    p_in = casadi.vertcat(*[p[ours.index(nm)] for nm in param_names])
    empty = casadi.SX(0, 1)
    r = f(t, x_in, xdot, empty, u_in, empty, p_in)
    A = casadi.jacobian(r, xdot)
    b = casadi.substitute(r, xdot, casadi.SX.zeros(2 * n))
    sol = -casadi.solve(A, b)  # residual is linear in der(x): A der(x) + b = 0
    order = {nm: i for i, nm in enumerate(state_names)}
    qdd = casadi.vertcat(*[sol[order[nm]] for nm in qd_names])
    return casadi.Function(f"{model_name}_modelica_qdd", [t, q, qd, tau, p], [qdd], ["t", "q", "qd", "tau", "p"], ["qdd"])


def modelica_declarations(folder: str | Path, model_name: str) -> dict[str, dict[str, object]]:
    """What pymoca reads from the declarations: per parameter ``value``, ``min``; per state ``start``, ``fixed``.

    (pymoca's CasADi backend does not keep units; the units are checked in the text.)
    """
    from pymoca.backends.casadi.api import transfer_model

    try:
        dae = transfer_model(str(folder), model_name, {"expand_vectors": True, "expand_mx": True})
    except Exception as exc:
        raise ModelicaError(f"pymoca could not read {model_name} in {folder}: {exc}") from exc
    out: dict[str, dict[str, object]] = {}
    for v in dae.parameters:
        out[v.symbol.name()] = {"value": v.value, "min": v.min}
    for v in dae.states:
        out[v.symbol.name()] = {"start": str(v.start), "fixed": bool(v.fixed)}
    for v in dae.inputs:
        out[v.symbol.name()] = {"input": True}
    for name in dae.outputs:
        out.setdefault(name, {})["output"] = True
    return out


#: The paper arm's Modelica source shipped with the package (tip links); a test
#: keeps it equal to ``modelica_source(plant.paper_arm())``.
PAPER_MODELICA = Path(__file__).with_name("ManipulatorPlant.mo")
