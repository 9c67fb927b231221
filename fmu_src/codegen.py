"""CasADi functions of a :class:`~fmu_src.spec.ModelSpec` → one C file, plus the sparsity the XML needs.

Only generation lives here (symbolic → C); the glue that binds the generated functions to the
runtime is ``model_c.py``.  Every generated function is renamed ``<model_identifier>_<role>`` and
the CasADi helpers get the prefix ``<model_identifier>_`` (CodeGenerator option ``prefix``), so
two FMUs never share a C symbol name even when their code is compiled together; on top of that the
glue includes the generated file inside ``#pragma GCC visibility push(hidden)``.

Functions for the FMI queries (all take ``(t, x, u, p)`` unless noted):

* ``<id>_ode``  → ``xdot = f(t, x, u, p)`` and ``<id>_output`` → ``y = g(t, x, u, p)``, as the
  spec gives them (the runtime uses the functions below; these serve C code that calls the model
  directly, such as ``benchmarks/cosim_speed.py``)
* ``<id>_x0(p)`` → ``x0(p)``
* ``<id>_fwd(t, x, u, p, dx, du, dp)`` → ``(dxdot, dy)``, the forward directional derivatives
  ``J_f [dx; du; dp]`` and ``J_g [dx; du; dp]`` (``casadi.jtimes``, forward mode: a few times
  the cost of f and g, where dense Jacobians would grow with the number of knowns; for the 6-link
  arm they are 37 times larger than f)

Functions of the communication step.  Inside a step ``u`` and ``p`` are held, so every
subexpression of the model that depends on ``(u, p)`` alone (the RBF bases of held ``q, qd``)
has one value for the whole step, and every subexpression of ``p`` alone (products of
parameters, such as the plant's inertia coefficients) one value until a parameter changes.
``casadi.extract_parametric`` cuts these subexpressions out of all the functions below at once,
the parameter-only ones first; they become the vector ``c = (c_p, c_u)`` computed by

* ``<id>_param(p)`` → ``c_p``, evaluated once after a parameter changes (not after an input);
* ``<id>_hold(u, p, c_p)`` → ``c_u``, evaluated once after the inputs or parameters change.
  A model without states has no ``c_u``: its outputs are evaluated once per input anyway, and a
  separate call would only add its cost.

The others take ``c`` as an extra input and are generated with common subexpression elimination
(``Function(..., {"cse": True})``), so within one function what several RK4 stages or outputs
share (the trigonometry of ``t + dt/2`` in stages 2 and 3, the errors ``z1, z2`` in ``tau`` and
in ``k1``) is computed once:

* ``<id>_out(t, x, u, p, c)`` → ``(y_out, k1)``: the outputs of causality ``output`` that are
  not simply a state or an input (those the runtime copies) and, for a model with states, what
  the step takes from time ``t`` and shares with ``y_out``: the first RK4 stage
  ``k1 = f(t, x, u, p)`` of the staged rule, or for the closed form its distinct time-``t``
  values (``stage1``: a rate per block of weights, an error product per row, computed from the
  reference trajectory and errors at ``t`` that ``y_out`` needs anyway); the runtime keeps it
  for the step that follows the read;
* ``<id>_loc(t, x, u, p, c)`` → ``y_loc``: the local outputs (observables), only when read;
* ``<id>_f(t, x, u, p, c)`` → ``xdot`` (the derivatives ``der(x)``, explicit Euler steps);
* ``<id>_rk4(t, x, u, p, c, dt, half, sixth)`` → ``x_next``: one classical RK4 step of ``dt``
  (``half = 0.5 dt``, ``sixth = dt / 6``, computed by the runtime), the step of
  :func:`fmu_src.rk4.step_function`: for a model whose derivatives are affine in the states with a
  diagonal Jacobian (the adaptation laws of the ARNN and the RBFNN baseline) the step's closed
  form; otherwise the four stages in one
  function, ``x + half k1``, ..., ``x + sixth (((k1 + 2 k2) + 2 k3) + k4)``: the operation
  order of the runtime's former stage-by-stage loop and of ``cosim.reference``;
* ``<id>_rk4k(t, x, u, p, c, k1, dt, half, sixth)`` → ``x_next``: the same with ``k1`` (or
  ``stage1``) given, bit for bit the same step when it is the one ``out`` computed.

Why one function per RK4 step and not per communication step: the number of internal steps
``N = ceil(h / max_internal_step)`` is a runtime value, so the runtime loops over ``N`` such
steps, and what depends on the held inputs alone is still computed once per communication step
(in ``hold``).  None of this changes a floating-point operation: CSE shares nodes that compute the
same operation on the same operands, and ``extract_parametric`` moves whole subexpressions, so
every value is bit for bit the one ``ode``/``output`` (and, for the step,
:func:`fmu_src.rk4.step_function`, which the monolithic reference evaluates too) give.

The generated C is post-processed in one respect: CasADi guards every access to an input or
output array by a NULL test (``arg[0]? arg[0][3] : 0``, ``if (res[0]!=0) ...``), for callers that
omit arguments.  The glue always passes every array, so the tests are removed (``_unguard``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import casadi
import numpy as np

from fmu_src import rk4
from fmu_src.spec import ModelSpec
from fmu_src.switching import switching

#: Generated functions, in the order of the C file.
ROLES = ("ode", "output", "x0", "fwd", "param", "hold", "out", "loc", "f", "rk4", "rk4k")
#: The Model Exchange functions (:mod:`fmu_src.switching`), generated for a model with states.
ME_ROLES = ("me_f", "me_y", "me_z", "me_zdot")

#: Where an output value comes from (``Generated.output_source``): a state, an input, an entry
#: of ``y_out`` or an entry of ``y_loc``.
SOURCES = ("state", "input", "out", "loc")


@dataclass(frozen=True)
class Generated:
    """What generation produced.

    ``work`` holds the maximum ``(sz_arg, sz_res, sz_iw, sz_w)`` over the functions.
    ``output_source[i] = (source, index)`` says where ``y[i]`` comes from (:data:`SOURCES`);
    ``n_hold``, ``n_out``, ``n_loc`` are the lengths of ``c``, ``y_out`` and ``y_loc``, ``n_k1`` that
    of what ``out`` gives the step with ``y_out`` (0: nothing), ``k1_is_xdot`` whether that is the
    derivative ``f`` (the staged rule) rather than a closed-form step's ``stage1``;
    ``n_param`` that of ``c_p``, the first part of ``c``.
    ``model_exchange``: the Model Exchange functions were generated (a model with states);
    ``n_z`` its switching points, ``z_state`` the state each one is (``-1``: an expression).
    The sparsity matrices are boolean: ``dfdx[i, j]`` is True when ``xdot[i]`` depends on ``x[j]``;
    ``init_*`` are the dependencies at initialisation, where ``x = x0(p)``.
    """

    c_file: Path
    function_names: dict[str, str]
    work: tuple[int, int, int, int]
    output_source: tuple[tuple[str, int], ...]
    n_hold: int
    n_param: int
    n_out: int
    n_k1: int
    k1_is_xdot: bool
    n_loc: int
    model_exchange: bool
    n_z: int
    z_state: tuple[int, ...]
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


def _pattern(expr, wrt) -> np.ndarray:
    """Boolean structural sparsity of d expr / d wrt."""
    sp = casadi.jacobian_sparsity(expr, wrt) if hasattr(casadi, "jacobian_sparsity") else \
        casadi.jacobian(expr, wrt).sparsity()
    dense = np.zeros((sp.size1(), sp.size2()), dtype=bool)
    rows, cols = sp.get_triplet()
    dense[rows, cols] = True
    return dense


def _copied_from(entry, vectors) -> tuple[str, int] | None:
    """``(name, j)`` if the SX scalar ``entry`` is the symbol ``vectors[name][j]`` itself."""
    if not isinstance(entry, casadi.SX) or not entry.is_symbolic():
        return None
    for name, vec in vectors.items():
        for j in range(vec.numel()):
            if casadi.is_equal(entry, vec[j]):
                return name, j
    return None


def _first_stage(stage1, given):
    """``(k1, k1_in, x_next_k)`` of the closed form: the distinct values of ``stage1`` (the rate
    of a block and the error product of a row are shared by many weights), a symbol for them, and
    the step that takes them from that symbol."""
    stage1 = casadi.cse(stage1)
    first: dict[int, int] = {}
    unique, index = [], []
    for i in range(stage1.numel()):
        e = stage1[i]
        key = e.element_hash()
        if key not in first:
            first[key] = len(unique)
            unique.append(e)
        index.append(first[key])
    k1_in = casadi.SX.sym("k1", len(unique))
    return _vertcat(casadi.SX, unique), k1_in, given(casadi.vertcat(*[k1_in[j] for j in index]))


def _vertcat(kind, entries):
    return casadi.vertcat(*entries) if entries else kind(0, 1)


@dataclass(frozen=True)
class _Symbols:
    """The symbols of the generated functions and the model's expressions in them."""

    kind: type
    t: object
    x: object
    u: object
    p: object
    xdot: object
    y: object
    x0: object


def _symbols(spec: ModelSpec, ode: casadi.Function, out: casadi.Function,
             x0f: casadi.Function) -> _Symbols:
    """Symbols ``t, x, u, p`` (SX when the three functions are SX, else MX) and ``xdot = f``,
    ``y = g`` and ``x0(p)`` of them."""
    kind = casadi.SX if (ode.is_a("SXFunction") and out.is_a("SXFunction")
                         and x0f.is_a("SXFunction")) else casadi.MX
    nx, nu, np_ = spec.ode.size1_in(1), spec.ode.size1_in(2), spec.ode.size1_in(3)
    t = kind.sym("t")
    x = kind.sym("x", nx)
    u = kind.sym("u", nu)
    p = kind.sym("p", np_)
    return _Symbols(kind, t, x, u, p, ode(t, x, u, p), out(t, x, u, p), x0f(p))


def _output_sources(spec: ModelSpec, s: _Symbols):
    """Where each output comes from (a copy of a state or an input, or ``y_out`` / ``y_loc``),
    and the expressions of ``y_out`` and ``y_loc``."""
    sources: list[tuple[str, int]] = []
    y_out, y_loc = [], []
    for i, v in enumerate(spec.outputs):
        copied = _copied_from(s.y[i], {"state": s.x, "input": s.u}) if s.kind is casadi.SX else None
        if copied is not None:
            sources.append(copied)
        elif v.name in spec.local_outputs:
            sources.append(("loc", len(y_loc)))
            y_loc.append(s.y[i])
        else:
            sources.append(("out", len(y_out)))
            y_out.append(s.y[i])
    return sources, _vertcat(s.kind, y_out), _vertcat(s.kind, y_loc)


def _step(spec: ModelSpec, ode: casadi.Function, s: _Symbols, step_in, has_y_out: bool):
    """``(k1_out, k1_in, x_next, x_next_k, k1_name)`` of the step (:mod:`fmu_src.rk4`): the
    closed form of an affine-diagonal law, from scratch and from its time-t values, or the four
    stages in the runtime's operation order, with and without ``k1``."""
    kind, t, x, u, p, xdot = s.kind, s.t, s.x, s.u, s.p, s.xdot
    dt, half, sixth = step_in
    nx = x.numel()
    closed = spec.loop is None and rk4.is_affine_diagonal(ode)  # as rk4.step_function decides
    if spec.loop is not None:
        # a closed loop's step is one control period, the generated C of fmu_src.closed_loop over
        # the plant's and the controller's own steps: no RK4 of ode, nothing handed on
        k1_out, k1_in, x_next = kind(0, 1), kind.sym("k1", 0), kind(0, 1)
        x_next_k = x_next
    elif closed and kind is casadi.SX:
        # the closed form's first-stage values, each distinct one once, are what out hands on
        x_next, stage1, given = rk4.affine_first_stage(ode, t, x, u, p, dt, half, sixth)
        k1_out, k1_in, x_next_k = _first_stage(stage1, given)
    elif closed:  # an SX law beside MX outputs: the same step, called, with nothing handed on
        x_next = rk4.step_function(ode, f"{spec.model_identifier}_step")[0](t, x, u, p, dt, half, sixth)
        k1_out, k1_in, x_next_k = kind(0, 1), kind.sym("k1", 0), x_next
    else:
        k1_in = kind.sym("k1", nx)
        k1_out = xdot
        x_next = rk4.staged(ode, t, x, xdot, u, p, dt, half, sixth)
        x_next_k = rk4.staged(ode, t, x, k1_in, u, p, dt, half, sixth)
    if not (nx > 0 and has_y_out):  # out is evaluated only for outputs: no first stage to hand on
        k1_out, k1_in, x_next_k = kind(0, 1), kind.sym("k1", 0), x_next
    k1_name = "stage1" if closed else "k1"  # what out hands to rk4k (k1: the derivative f)
    return k1_out, k1_in, x_next, x_next_k, k1_name


def _held(pieces: list, s: _Symbols):
    """``(pieces, c_p, c_u, c)``: the pieces with every subexpression of ``p`` alone and then of
    ``(u, p, c_p)`` alone cut out (``casadi.extract_parametric``), as symbols ``c = (c_p, c_u)``,
    and the expressions ``c_p`` and ``c_u`` of them."""
    pieces = casadi.cse(pieces)  # one node per distinct subexpression, so c has no duplicates
    cp_syms, cp_exprs, cu_syms, cu_exprs = [], [], [], []
    if s.p.numel() > 0:
        pieces, cp_syms, cp_exprs = casadi.extract_parametric(pieces, s.p)
    cp = _vertcat(s.kind, cp_syms)
    if s.x.numel() > 0 and s.u.numel() > 0:
        pieces, cu_syms, cu_exprs = casadi.extract_parametric(pieces, casadi.vertcat(s.u, s.p, cp))
    c = _vertcat(s.kind, [*cp_syms, *cu_syms])
    return pieces, (cp, _vertcat(s.kind, cp_exprs)), _vertcat(s.kind, cu_exprs), c


def _step_functions(mid: str, s: _Symbols, pieces: list, c, step_in, k1_in,
                    k1_name: str) -> dict[str, casadi.Function]:
    """The functions of the communication step that take ``c``: ``out``, ``loc``, ``f``,
    ``rk4``, ``rk4k`` (generated with common subexpression elimination)."""
    t, x, u, p = s.t, s.x, s.u, s.p
    names = ["t", "x", "u", "p"]
    y_out_c, k1_c, y_loc_c, xdot_c, rk4_c, rk4k_c = pieces
    cse = {"cse": True}
    step_names = ["dt", "half", "sixth"]
    return {
        "out": casadi.Function(f"{mid}_out", [t, x, u, p, c], [y_out_c, k1_c], [*names, "c"],
                               ["y_out", k1_name], cse),
        "loc": casadi.Function(f"{mid}_loc", [t, x, u, p, c], [y_loc_c], [*names, "c"], ["y_loc"],
                               cse),
        "f": casadi.Function(f"{mid}_f", [t, x, u, p, c], [xdot_c], [*names, "c"], ["xdot"], cse),
        "rk4": casadi.Function(f"{mid}_rk4", [t, x, u, p, c, *step_in], [rk4_c],
                               [*names, "c", *step_names], ["x_next"], cse),
        "rk4k": casadi.Function(f"{mid}_rk4k", [t, x, u, p, c, k1_in, *step_in], [rk4k_c],
                                [*names, "c", k1_name, *step_names], ["x_next"], cse),
    }


def _model_functions(mid: str, s: _Symbols, cp, cp_expr, cu_expr) -> dict[str, casadi.Function]:
    """``ode``, ``output``, ``x0``, ``fwd`` (forward directional derivatives), ``param`` and
    ``hold`` (see the module docstring)."""
    t, x, u, p, kind = s.t, s.x, s.u, s.p, s.kind
    names = ["t", "x", "u", "p"]
    dx = kind.sym("dx", x.numel())
    du = kind.sym("du", u.numel())
    dp = kind.sym("dp", p.numel())
    z = casadi.vertcat(x, u, p)
    dz = casadi.vertcat(dx, du, dp)
    cse = {"cse": True}
    return {
        "ode": casadi.Function(f"{mid}_ode", [t, x, u, p], [s.xdot], names, ["xdot"]),
        "output": casadi.Function(f"{mid}_output", [t, x, u, p], [s.y], names, ["y"]),
        "x0": casadi.Function(f"{mid}_x0", [p], [s.x0], ["p"], ["x0"]),
        "fwd": casadi.Function(
            f"{mid}_fwd",
            [t, x, u, p, dx, du, dp],
            [casadi.densify(casadi.jtimes(e, z, dz)) for e in (s.xdot, s.y)],
            [*names, "dx", "du", "dp"],
            ["dxdot", "dy"],
        ),
        "param": casadi.Function(f"{mid}_param", [p], [cp_expr], ["p"], ["c_p"], cse),
        "hold": casadi.Function(f"{mid}_hold", [u, p, cp], [cu_expr], ["u", "p", "c_p"], ["c_u"],
                                cse),
    }


def _patterns(s: _Symbols) -> dict[str, np.ndarray]:
    """The structural sparsity the XML needs (:class:`Generated`)."""
    x, u, xdot, y, x0 = s.x, s.u, s.xdot, s.y, s.x0
    up = casadi.vertcat(u, s.p)
    xdot0 = casadi.substitute(xdot, x, x0)
    y0 = casadi.substitute(y, x, x0)
    return {
        "dfdx": _pattern(xdot, x),
        "dfdu": _pattern(xdot, u),
        "dgdx": _pattern(y, x),
        "dgdu": _pattern(y, u),
        "init_x_up": _pattern(x0, up),
        "init_f_up": _pattern(xdot0, up),
        "init_g_up": _pattern(y0, up),
    }


def build_functions(spec: ModelSpec) -> tuple[dict[str, casadi.Function], dict[str, np.ndarray],
                                               tuple[tuple[str, int], ...]]:
    """The prefixed functions to generate (:data:`ROLES`), the sparsity patterns and where each
    output comes from (see the module docstring)."""
    mid = spec.model_identifier
    ode = _expanded(spec.ode)
    out = _expanded(spec.output)
    s = _symbols(spec, ode, out, _expanded(spec.initial_state))
    sources, y_out_e, y_loc_e = _output_sources(spec, s)
    step_in = [s.kind.sym("dt"), s.kind.sym("half"), s.kind.sym("sixth")]
    k1_out, k1_in, x_next, x_next_k, k1_name = _step(spec, ode, s, step_in,
                                                     y_out_e.numel() > 0)
    pieces = [y_out_e, k1_out, y_loc_e, s.xdot, x_next, x_next_k]
    pieces, (cp, cp_expr), cu_expr, c = _held(pieces, s)
    funs = {**_model_functions(mid, s, cp, cp_expr, cu_expr),
            **_step_functions(mid, s, pieces, c, step_in, k1_in, k1_name)}
    funs = {role: funs[role] for role in ROLES}
    if s.x.numel() > 0 and spec.loop is None:  # a sampled closed loop is Co-Simulation only
        funs.update(model_exchange_functions(spec, ode, out))
    return funs, _patterns(s), tuple(sources)


def model_exchange_functions(spec: ModelSpec, ode: casadi.Function,
                             out: casadi.Function) -> dict[str, casadi.Function]:
    """``<id>_me_f(t, x, u, p, s) -> xdot``, ``<id>_me_y(t, x, u, p, s) -> y``,
    ``<id>_me_z(t, x, u, p) -> z`` and ``<id>_me_zdot(t, x, u, p, s) -> zdot``: the model with its
    switching points held (:mod:`fmu_src.switching`).  An MX model (not expandable) gets no
    switching points: its Model Exchange functions are ``f`` and ``g`` themselves."""
    mid = spec.model_identifier
    names = ["t", "x", "u", "p", "s"]
    if ode.is_a("SXFunction") and out.is_a("SXFunction"):
        sw = switching(ode, out)
        t, x, u, p, s = sw.t, sw.x, sw.u, sw.p, sw.s
        f, y, z, zdot = sw.f, sw.y, sw.z, sw.zdot()
    else:
        nx, nu, np_ = ode.size1_in(1), ode.size1_in(2), ode.size1_in(3)
        t, x, u, p = (casadi.MX.sym("t"), casadi.MX.sym("x", nx), casadi.MX.sym("u", nu),
                      casadi.MX.sym("p", np_))
        s = casadi.MX.sym("s", 0)
        f, y = ode(t, x, u, p), out(t, x, u, p)
        z = zdot = casadi.MX(0, 1)
    cse = {"cse": True}
    return {
        "me_f": casadi.Function(f"{mid}_me_f", [t, x, u, p, s], [f], names, ["xdot"], cse),
        "me_y": casadi.Function(f"{mid}_me_y", [t, x, u, p, s], [y], names, ["y"], cse),
        "me_z": casadi.Function(f"{mid}_me_z", [t, x, u, p], [z], names[:4], ["z"], cse),
        "me_zdot": casadi.Function(f"{mid}_me_zdot", [t, x, u, p, s], [zdot], names, ["zdot"], cse),
    }


def _z_state(funs: dict[str, casadi.Function]) -> tuple[int, ...]:
    """For each switching point, the index of the state its argument ``z_j`` is (``-1``: an
    expression), read from ``me_z`` evaluated on symbols."""
    fz = funs.get("me_z")
    if fz is None or fz.size1_out(0) == 0 or not fz.is_a("SXFunction"):
        return ()
    args = [casadi.SX.sym(f"a{i}", fz.size1_in(i)) for i in range(4)]
    z, x = fz(*args), args[1]
    return tuple(next((i for i in range(x.numel()) if z[j].is_symbolic() and casadi.is_equal(z[j], x[i])), -1)
                 for j in range(z.numel()))


_ARG_GUARD = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES_GUARD = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]")


def _unguard(code: str) -> str:
    """CasADi's generated C without the NULL tests on argument and result arrays (the glue in
    ``model_c.py`` always passes every array)."""
    return _RES_GUARD.sub(r"res[\1]", _ARG_GUARD.sub(r"arg[\1][\2]", code))


def generate(spec: ModelSpec, out_dir: Path) -> Generated:
    """Write ``<out_dir>/<id>_casadi.c`` and return what the glue and the XML need."""
    mid = spec.model_identifier
    funs, patterns, sources = build_functions(spec)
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
    roles = [*ROLES, *(r for r in ME_ROLES if r in funs)]
    for role in roles:
        cg.add(funs[role])
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / file_name).write_text(_unguard(cg.dump()))
    work = tuple(
        max(int(getattr(f, attr)()) for f in funs.values())
        for attr in ("sz_arg", "sz_res", "sz_iw", "sz_w")
    )
    return Generated(
        c_file=out_dir / file_name,
        function_names={role: funs[role].name() for role in roles},
        work=work,  # type: ignore[arg-type]
        output_source=sources,
        n_hold=funs["param"].size1_out(0) + funs["hold"].size1_out(0),
        n_param=funs["param"].size1_out(0),
        n_out=funs["out"].size1_out(0),
        n_k1=funs["out"].size1_out(1),
        k1_is_xdot=funs["out"].name_out(1) == "k1" and funs["out"].size1_out(1) > 0,
        n_loc=funs["loc"].size1_out(0),
        model_exchange="me_f" in funs,
        n_z=funs["me_z"].size1_out(0) if "me_z" in funs else 0,
        z_state=_z_state(funs),
        **patterns,
    )
