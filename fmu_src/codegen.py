"""CasADi functions of a :class:`ModelSpec` → one C file, plus the sparsity the XML needs.

Only generation lives here (symbolic → C); the glue that binds the generated functions to the
runtime is ``model_c.py``.  Every generated function is renamed ``<model_identifier>_<role>`` and
the CasADi helpers get the prefix ``<model_identifier>_`` (CodeGenerator option ``prefix``), so
two FMUs never share a C symbol name even when their code is compiled together; on top of that the
glue includes the generated file inside ``#pragma GCC visibility push(hidden)``.

Generated functions (all take ``(t, x, u, p)`` unless noted):

* ``<id>_ode``  → ``xdot = f(t, x, u, p)``
* ``<id>_output`` → ``y = g(t, x, u, p)``
* ``<id>_x0(p)`` → ``x0(p)``
* ``<id>_fwd(t, x, u, p, dx, du, dp)`` → ``(dxdot, dy)``, the forward directional derivatives
  ``J_f [dx; du; dp]`` and ``J_g [dx; du; dp]`` (``casadi.jtimes``, forward mode: a few times
  the cost of f and g, where dense Jacobians would grow with the number of knowns; for the 6-link
  arm they are 37 times larger than f)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi
import numpy as np

from fmu_src.spec import ModelSpec

ROLES = ("ode", "output", "x0", "fwd")


@dataclass(frozen=True)
class Generated:
    """What generation produced.

    ``work`` holds the maximum ``(sz_arg, sz_res, sz_iw, sz_w)`` over the functions.
    The sparsity matrices are boolean: ``dfdx[i, j]`` is True when ``xdot[i]`` depends on ``x[j]``;
    ``init_*`` are the dependencies at initialisation, where ``x = x0(p)``.
    """

    c_file: Path
    function_names: dict[str, str]
    work: tuple[int, int, int, int]
    dfdx: np.ndarray
    dfdu: np.ndarray
    dgdx: np.ndarray
    dgdu: np.ndarray
    init_x_up: np.ndarray   # x0 w.r.t. [u; p]
    init_f_up: np.ndarray   # xdot at initialisation w.r.t. [u; p]
    init_g_up: np.ndarray   # y at initialisation w.r.t. [u; p]


def _expanded(fun: casadi.Function) -> casadi.Function:
    """SX form of ``fun`` when possible (faster generated code), else ``fun`` itself."""
    if fun.is_a("SXFunction"):
        return fun
    try:
        return fun.expand()
    except RuntimeError:
        return fun


def _symbols(fun: casadi.Function) -> list:
    return fun.sx_in() if fun.is_a("SXFunction") else fun.mx_in()


def _pattern(expr, wrt) -> np.ndarray:
    """Boolean structural sparsity of d expr / d wrt."""
    sp = casadi.jacobian_sparsity(expr, wrt) if hasattr(casadi, "jacobian_sparsity") else \
        casadi.jacobian(expr, wrt).sparsity()
    dense = np.zeros((sp.size1(), sp.size2()), dtype=bool)
    rows, cols = sp.get_triplet()
    dense[rows, cols] = True
    return dense


def build_functions(spec: ModelSpec) -> tuple[dict[str, casadi.Function], dict[str, np.ndarray]]:
    """The four prefixed functions to generate, and the sparsity patterns."""
    mid = spec.model_identifier
    ode = _expanded(spec.ode)
    out = _expanded(spec.output)
    x0f = _expanded(spec.initial_state)
    sym_kind = casadi.SX if (ode.is_a("SXFunction") and out.is_a("SXFunction")
                             and x0f.is_a("SXFunction")) else casadi.MX
    nx, nu, np_ = spec.ode.size1_in(1), spec.ode.size1_in(2), spec.ode.size1_in(3)
    t = sym_kind.sym("t")
    x = sym_kind.sym("x", nx)
    u = sym_kind.sym("u", nu)
    p = sym_kind.sym("p", np_)
    xdot = ode(t, x, u, p)
    y = out(t, x, u, p)
    x0 = x0f(p)
    dx = sym_kind.sym("dx", nx)
    du = sym_kind.sym("du", nu)
    dp = sym_kind.sym("dp", np_)
    z = casadi.vertcat(x, u, p)
    dz = casadi.vertcat(dx, du, dp)
    names = ["t", "x", "u", "p"]
    funs = {
        "ode": casadi.Function(f"{mid}_ode", [t, x, u, p], [xdot], names, ["xdot"]),
        "output": casadi.Function(f"{mid}_output", [t, x, u, p], [y], names, ["y"]),
        "x0": casadi.Function(f"{mid}_x0", [p], [x0], ["p"], ["x0"]),
        "fwd": casadi.Function(
            f"{mid}_fwd",
            [t, x, u, p, dx, du, dp],
            [casadi.densify(casadi.jtimes(e, z, dz)) for e in (xdot, y)],
            [*names, "dx", "du", "dp"],
            ["dxdot", "dy"],
        ),
    }
    up = casadi.vertcat(u, p)
    xdot0 = casadi.substitute(xdot, x, x0)
    y0 = casadi.substitute(y, x, x0)
    patterns = {
        "dfdx": _pattern(xdot, x),
        "dfdu": _pattern(xdot, u),
        "dgdx": _pattern(y, x),
        "dgdu": _pattern(y, u),
        "init_x_up": _pattern(x0, up),
        "init_f_up": _pattern(xdot0, up),
        "init_g_up": _pattern(y0, up),
    }
    return funs, patterns


def generate(spec: ModelSpec, out_dir: Path) -> Generated:
    """Write ``<out_dir>/<id>_casadi.c`` and return what the glue and the XML need."""
    mid = spec.model_identifier
    funs, patterns = build_functions(spec)
    file_name = f"{mid}_casadi.c"
    cg = casadi.CodeGenerator(
        file_name,
        {
            "prefix": f"{mid}_",
            "with_header": False,
            "with_export": False,
            "casadi_int": "long long int",
            "casadi_real": "double",
        },
    )
    for role in ROLES:
        cg.add(funs[role])
    out_dir.mkdir(parents=True, exist_ok=True)
    cg.generate(str(out_dir) + "/")
    work = tuple(
        max(int(getattr(f, attr)()) for f in funs.values())
        for attr in ("sz_arg", "sz_res", "sz_iw", "sz_w")
    )
    return Generated(
        c_file=out_dir / file_name,
        function_names={role: funs[role].name() for role in ROLES},
        work=work,  # type: ignore[arg-type]
        **patterns,
    )
