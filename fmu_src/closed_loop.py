"""A plant and a controller as one Co-Simulation FMU: the sampled closed loop a master runs.

:func:`closed_loop_spec` turns the :class:`~fmu_src.spec.ModelSpec` of a plant and that of a
controller into the spec of one FMU, which the packager builds like any other (same runtime, same
variable table, same ``modelDescription.xml`` writer, FMI 2.0 or 3.0).  Inside, every internal step
of the runtime is one control period ``h_control`` (the runtime parameter that is
``max_internal_step`` in the other FMUs), so a ``doStep`` of ``k * h_control`` takes ``k``
periods; a step that is not a multiple is refused.  One period from ``t``, in the order a
Gauss-Seidel master exchanges and steps the two FMUs (``cosim.master.plan``):

1. the controller's measured inputs are sampled from the plant's states at ``t`` (``q``, ``qd``;
   the controller's other inputs, such as a desired trajectory, are inputs of this FMU);
2. the controller's outputs at ``t`` (``tau``, direct feedthrough) from that sample;
3. the plant takes its own RK4 sub-steps over the period with ``tau`` held
   (``N = ceil(h_control / plant.max_internal_step)``, as its own FMU would), the controller its
   sub-steps with the sample held.

Jacobi (``scheme="jacobi"``) is the other exchange of a master: every output is read before any
input is set, so the torque of step 2 comes from the sample of the period before (one period of
delay); the FMU holds that sample as states ``held.q[i]``, ``held.qd[i]`` (starting at the initial
state), so FMU state snapshots keep it.

The C of a period calls the plant's and the controller's own generated functions (their
``hold``, ``out``, ``rk4`` and ``rk4k``, :mod:`fmu_src.codegen`, compiled from the same generated
C as their FMUs, in their own compilation units), with the same arguments in the same order as
the runtime of their FMUs under a master: so its run equals the master's run of the two FMUs bit
for bit (a test checks it).  What the runtime evaluates at a communication point (the outputs,
``der(x)``, the directional derivatives, the initial state) comes from CasADi functions of the
whole loop built here: ``x = (x_plant, x_controller[, held])``, ``der(x)`` the two models'
derivatives with the torque and the sample held (0 for the held states), the outputs
``q``, ``qd``, ``tau`` and every other output of the two under ``plant.<name>`` and
``controller.<name>``.  The parameters are the two models' under ``plant.<name>`` and
``controller.<name>``, plus ``plant.max_internal_step`` and ``controller.max_internal_step``,
their sub-steps.  The plant's and the controller's parameter-only values (their ``param``) are
kept in the instance's work array beyond what the CasADi functions use, computed whenever the
runtime evaluates the loop's own ``param`` (after any change of a parameter or of the whole
state); the per-period values (``hold``, the sample, the torque, the sub-steps' states) live
there too.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import casadi

from fmu_src.errors import BuildError, SpecError
from fmu_src.spec import ModelSpec, Variable

#: The coupling schemes of the loop inside (a master's, ``cosim.master.options.SCHEMES``).
SCHEMES = ("gauss-seidel", "jacobi")
#: Names of the sub-step parameters: the two models' own ``max_internal_step``.
SUB_STEP = "max_internal_step"


@dataclass(frozen=True)
class ClosedLoop:
    """What a closed loop is made of (``ModelSpec.loop``).

    Attributes
    ----------
    plant, controller
        The two specs.
    scheme
        ``"gauss-seidel"`` or ``"jacobi"``.
    controller_inputs
        Per controller input: ``("plant", j)`` (plant state ``j``, the plant's output of that
        name) or ``("input", k)`` (input ``k`` of the loop).
    plant_inputs
        Per plant input: ``("controller", i)`` (controller output ``i``) or ``("input", k)``.
    held
        For Jacobi, per held sample the controller input it holds (index into
        ``controller_inputs``); empty for Gauss-Seidel.
    """

    plant: ModelSpec
    controller: ModelSpec
    scheme: str
    controller_inputs: tuple[tuple[str, int], ...]
    plant_inputs: tuple[tuple[str, int], ...]
    held: tuple[int, ...]


def _state_copies(spec: ModelSpec) -> dict[str, int]:
    """Output name -> state index, for the outputs that are a state itself (``q``, ``qd``)."""
    fun = spec.output.expand() if not spec.output.is_a("SXFunction") else spec.output
    t = casadi.SX.sym("t")
    x = casadi.SX.sym("x", fun.size1_in(1))
    u = casadi.SX.sym("u", fun.size1_in(2))
    p = casadi.SX.sym("p", fun.size1_in(3))
    y = fun(t, x, u, p)
    out = {}
    for i, v in enumerate(spec.outputs):
        if y[i].is_symbolic():
            j = next((j for j in range(x.numel()) if casadi.is_equal(y[i], x[j])), None)
            if j is not None:
                out[v.name] = j
    return out


def _sx(fun: casadi.Function) -> casadi.Function:
    if fun.is_a("SXFunction"):
        return fun
    try:
        return fun.expand()
    except RuntimeError as exc:
        raise SpecError(f"{fun.name()}: a closed loop needs functions that expand to SX ({exc})") from None


def _qualified(prefix: str, v: Variable, **changes) -> Variable:
    return replace(v, name=f"{prefix}.{v.name}", **changes)


def closed_loop_spec(plant: ModelSpec, controller: ModelSpec, scheme: str = "gauss-seidel",
                     model_identifier: str | None = None, description: str | None = None,
                     input_limits: Mapping[str, tuple[float, float]] | None = None) -> ModelSpec:
    """The spec of the FMU of ``plant`` controlled by ``controller`` (module docstring).

    Parameters
    ----------
    plant, controller
        The two models.  Every controller input named like a plant output is fed by it (the
        plant's ``q[i]``, ``qd[i]``, which must be states of the plant); every plant input named
        like a controller output is fed by it (``tau[i]``); the other inputs of either become
        inputs of the loop (the controller's desired trajectory, when it has those inputs).
    scheme
        ``"gauss-seidel"`` (default) or ``"jacobi"``.
    model_identifier
        Default ``<controller><plant>Loop``, e.g. ``ARNNControllerManipulatorPlantLoop``
        (``...LoopJacobi`` for Jacobi).
    description
        Default: the two descriptions.
    input_limits
        Input name -> ``(lower, upper)``: the range of that input of the loop (for example the
        joint limits of the arm for the desired positions ``q_d[i]``); the FMU refuses a value
        outside it with an error naming the input and the range, so a trajectory beyond the
        limits is reported, never followed.

    Raises
    ------
    SpecError
        An unknown scheme, a controller input fed by a plant output that is not a plant state,
        a plant input that no controller output and no loop input can feed (never: it becomes an
        input), or clashing names.
    """
    if scheme not in SCHEMES:
        raise SpecError(f"scheme {scheme!r}: use one of {SCHEMES}")
    if plant.loop is not None or controller.loop is not None:
        raise SpecError("a closed loop is made of two models, not of a closed loop")
    mid = model_identifier or (f"{controller.model_identifier}{plant.model_identifier}Loop"
                               + ("Jacobi" if scheme == "jacobi" else ""))
    loop, inputs = _wiring(plant, controller, scheme, mid)
    inputs = _limited(inputs, input_limits, mid)
    functions, outputs, local, held_states = _functions(loop, len(inputs), mid)
    return ModelSpec(
        model_identifier=mid,
        description=description or (
            f"Closed loop ({scheme}, the controller sampled every h_control) of the plant: "
            f"{plant.description} With the controller: {controller.description}"),
        parameters=(*(_qualified("plant", v) for v in plant.parameters),
                    *(_qualified("controller", v) for v in controller.parameters), *_sub_steps(plant, controller)),
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        states=(*(_qualified("plant", v) for v in plant.states),
                *(_qualified("controller", v) for v in controller.states), *held_states),
        ode=functions[0],
        output=functions[1],
        initial_state=functions[2],
        local_outputs=local,
        default_max_internal_step=controller.default_step,
        max_internal_step_reason=(
            f"{controller.default_step:g} s, the controller's default communication step (the period "
            "its FMU is run with)"),
        default_step=controller.default_step,
        default_stop_time=max(plant.default_stop_time, controller.default_stop_time),
        loop=loop,
    )


def _wiring(plant: ModelSpec, controller: ModelSpec, scheme: str, mid: str) -> tuple[ClosedLoop, list[Variable]]:
    """Who feeds which input (:class:`ClosedLoop`), and the inputs left to the loop's user."""
    copies = _state_copies(plant)
    plant_outputs = [v.name for v in plant.outputs]
    controller_outputs = [v.name for v in controller.outputs]
    inputs: list[Variable] = []
    controller_inputs: list[tuple[str, int]] = []
    for v in controller.inputs:
        if v.name in plant_outputs:
            if v.name not in copies:
                raise SpecError(
                    f"{mid}: the controller's input {v.name!r} is the plant's output {v.name!r}, which "
                    "is not a state of the plant; the loop samples the controller's measurements from "
                    "the plant's states")
            controller_inputs.append(("plant", copies[v.name]))
        else:
            controller_inputs.append(("input", len(inputs)))
            inputs.append(v)
    plant_inputs: list[tuple[str, int]] = []
    for v in plant.inputs:
        if v.name in controller_outputs:
            plant_inputs.append(("controller", controller_outputs.index(v.name)))
        else:
            plant_inputs.append(("input", len(inputs)))
            inputs.append(v)
    if not any(kind == "controller" for kind, _ in plant_inputs):
        raise SpecError(f"{mid}: no controller output feeds a plant input (names such as 'tau[1]' "
                        "must match)")
    held = tuple(i for i, (kind, _) in enumerate(controller_inputs) if kind == "plant") \
        if scheme == "jacobi" else ()
    return ClosedLoop(plant, controller, scheme, tuple(controller_inputs), tuple(plant_inputs), held), inputs


def _limited(inputs: list[Variable], input_limits, mid: str) -> list[Variable]:
    """The loop's inputs with the ranges of ``input_limits`` (names checked)."""
    limits = dict(input_limits or {})
    unknown = sorted(set(limits) - {v.name for v in inputs})
    if unknown:
        raise SpecError(f"{mid}: input_limits names {unknown}, which are not inputs of the loop "
                        f"({[v.name for v in inputs]})")
    return [replace(v, lower=float(limits[v.name][0]), upper=float(limits[v.name][1]),
                    description=f"{v.description} Limited to [{limits[v.name][0]:g}, {limits[v.name][1]:g}].")
            if v.name in limits else v for v in inputs]


def _functions(loop: ClosedLoop, n_inputs: int, mid: str):
    """The loop's CasADi ``ode``, ``output`` and ``initial_state`` of ``x = (x_plant, x_controller[,
    held])`` (module docstring), its outputs with their names, the local ones, and the held states."""
    plant, controller, held = loop.plant, loop.controller, loop.held
    ode_p, out_p, x0_p = _sx(plant.ode), _sx(plant.output), _sx(plant.initial_state)
    ode_c, out_c, x0_c = _sx(controller.ode), _sx(controller.output), _sx(controller.initial_state)
    t = casadi.SX.sym("t")
    xp, xc = casadi.SX.sym("xp", len(plant.states)), casadi.SX.sym("xc", len(controller.states))
    xh, u = casadi.SX.sym("xh", len(held)), casadi.SX.sym("u", n_inputs)
    pp, pc = casadi.SX.sym("pp", len(plant.parameters)), casadi.SX.sym("pc", len(controller.parameters))
    psub = casadi.SX.sym("psub", 2)

    def sample(source_of_plant):
        return casadi.vertcat(*[source_of_plant(i, j) if kind == "plant" else u[j]
                                for i, (kind, j) in enumerate(loop.controller_inputs)])

    uc = sample(lambda i, j: xp[j])
    uc_tau = uc if loop.scheme == "gauss-seidel" else sample(lambda i, j: xh[held.index(i)])
    yc = out_c(t, xc, uc_tau, pc)
    up = casadi.vertcat(*[yc[j] if kind == "controller" else u[j] for kind, j in loop.plant_inputs])
    yp = out_p(t, xp, up, pp)
    xdot = casadi.vertcat(ode_p(t, xp, up, pp), ode_c(t, xc, uc, pc), casadi.SX.zeros(len(held), 1))
    outputs, local = _outputs(loop)
    y = [yp[i] for i in range(len(plant.outputs))] + [yc[i] for i in range(len(controller.outputs))]
    x0p = x0_p(pp)
    x0 = casadi.vertcat(x0p, x0_c(pc), *[x0p[loop.controller_inputs[i][1]] for i in held])
    x, p, names = casadi.vertcat(xp, xc, xh), casadi.vertcat(pp, pc, psub), ["t", "x", "u", "p"]
    functions = (
        casadi.Function(f"{mid}_ode", [t, x, u, p], [casadi.densify(xdot)], names, ["xdot"]),
        casadi.Function(f"{mid}_output", [t, x, u, p], [casadi.densify(casadi.vertcat(*y))], names, ["y"]),
        casadi.Function(f"{mid}_initial_state", [p], [casadi.densify(x0)], ["p"], ["x0"]),
    )
    held_states = tuple(
        replace(controller.inputs[i], name=f"held.{controller.inputs[i].name}", start=None,
                description=f"Jacobi: the sample of {controller.inputs[i].name} the controller's "
                            "output uses, taken one control period before")
        for i in held)
    return functions, outputs, local, held_states


def _outputs(loop: ClosedLoop) -> tuple[list[Variable], frozenset[str]]:
    """The loop's outputs, the plant's then the controller's: the signals the two exchange
    (``q``, ``qd``, ``tau``) under their own names, the rest qualified; and the local ones (the
    rest)."""
    plant, controller = loop.plant, loop.controller
    fed_plant = {controller.inputs[i].name for i, (kind, _) in enumerate(loop.controller_inputs) if kind == "plant"}
    fed_controller = {plant.inputs[i].name for i, (kind, _) in enumerate(loop.plant_inputs) if kind == "controller"}
    outputs = [v if v.name in fed_plant else _qualified("plant", v) for v in plant.outputs]
    outputs += [v if v.name in fed_controller else _qualified("controller", v) for v in controller.outputs]
    local = frozenset(v.name for v in outputs if not (v.name in fed_plant or v.name in fed_controller))
    return outputs, local


def _sub_steps(plant: ModelSpec, controller: ModelSpec) -> tuple[Variable, Variable]:
    """The parameters ``plant.max_internal_step``, ``controller.max_internal_step``: the two
    models' RK4 sub-steps inside a control period."""
    return (
        Variable(f"plant.{SUB_STEP}", start=plant.default_max_internal_step, unit="s", lower=0.0,
                 lower_strict=True, variability="tunable",
                 description="Largest internal RK4 step of the plant inside a control period: "
                             "N = ceil(h_control / plant.max_internal_step) steps of h_control / N. "
                             f"Default: {plant.max_internal_step_reason or 'the plant FMU default'}"),
        Variable(f"controller.{SUB_STEP}", start=controller.default_max_internal_step, unit="s", lower=0.0,
                 lower_strict=True, variability="tunable",
                 description="Largest internal RK4 step of the controller's states inside a control "
                             "period, as for the plant. Default: "
                             f"{controller.max_internal_step_reason or 'the controller FMU default'}"),
    )


# --------------------------------------------------------------------------------------------
# The C of a control period
# --------------------------------------------------------------------------------------------

#: What the period calls of each model (roles of :data:`fmu_src.codegen.ROLES`).
_ROLES = {"plant": ("param", "hold", "rk4"), "controller": ("param", "hold", "out", "rk4", "rk4k")}

_UNIT = """\
/*
 * {unit} -- generated by fmu_src/closed_loop.py; do not edit.
 *
 * The {what}'s CasADi-generated functions ({casadi}), compiled in their own unit (each generated
 * file defines its own helper macros) and hidden, for the control period in {mid}_model.c.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#include "{casadi}"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#pragma GCC visibility pop
#endif
"""

_STEP = """
/* ---- the control period of the closed loop (fmu_src/closed_loop.py) ---------------------- */

#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#endif
typedef int (*cl_function)(const double **arg, double **res, long long int *iw, double *w, int mem);
{prototypes}
#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

#define CL_NXP {nxp}
#define CL_NXC {nxc}
#define CL_NUC {nuc}
#define CL_NUP {nup}
#define CL_PC {pc}            /* the controller's parameters in p */
#define CL_SUB {sub}          /* plant.max_internal_step, then controller.max_internal_step, in p */
#define CL_HELD {held_at}     /* the held samples in x (Jacobi) */
#define CL_NC_P {nc_p}        /* the plant's c = (c_p, c_u) */
#define CL_NCP_P {ncp_p}
#define CL_NC_C {nc_c}        /* the controller's c */
#define CL_NCP_C {ncp_c}
#define CL_NK1_C {nk1_c}      /* what the controller's out hands on to its rk4k */
#define CL_JACOBI {jacobi}
#define CL_W0 {w0}            /* the work array: the CasADi functions' part, then the loop's */

/* the controller's inputs: from plant state (1) or from this FMU's input (0), and which */
static const int UC_PLANT[{nuc_table}] = {{{uc_plant}}};
static const int UC_INDEX[{nuc_table}] = {{{uc_index}}};
#if CL_JACOBI
/* the held sample of each controller input (-1: not held) */
static const int UC_HELD[{nuc_table}] = {{{uc_held}}};
#endif
/* the plant's inputs: from the controller's y_out (1) or from this FMU's input (0), and which */
static const int UP_CONTROLLER[{nup_table}] = {{{up_controller}}};
static const int UP_INDEX[{nup_table}] = {{{up_index}}};

/* The loop's part of the work array: the plant's and the controller's c (c_p kept from
   cl_param, c_u per period), the sample, the torque sample's inputs (Jacobi), the plant's
   inputs, the controller's y_out and k1, and two state buffers per model for the sub-steps. */
#define CL_CPL 0
#define CL_CCT (CL_CPL + CL_NC_P)
#define CL_UC (CL_CCT + CL_NC_C)
#define CL_UT (CL_UC + CL_NUC)
#define CL_UP (CL_UT + CL_NUC)
#define CL_YC (CL_UP + CL_NUP)
#define CL_K1 (CL_YC + {nyo_c})
#define CL_XPA (CL_K1 + {nk1_table})
#define CL_XPB (CL_XPA + CL_NXP)
#define CL_XCA (CL_XPB + CL_NXP)
#define CL_XCB (CL_XCA + CL_NXC)
#define CL_SCRATCH (CL_XCB + CL_NXC)

/* The plant's and the controller's parameter-only values c_p from p (with the loop's own). */
static int cl_param(const double *p, const fmu_work *work)
{{
    double *s = work->w + CL_W0;
    const double **in = work->arg;
    double **out = work->res;
    in[0] = p;
    out[0] = s + CL_CPL;
    if ({plant_param}(in, out, work->iw, work->w, 0)) return 1;
    in[0] = p + CL_PC;
    out[0] = s + CL_CCT;
    return {controller_param}(in, out, work->iw, work->w, 0);
}}

/* N internal RK4 steps of one model over [t, t + dt] with u held, the rule of fmu_runtime.c:
   N = ceil(dt / max_step (1 - 1e-9)), steps of dt / N at t + j dt / N; the first from k1 when it
   is given (what the model's out computed at t).  The last step writes x_next. */
static int cl_substeps(cl_function rk4, cl_function rk4k, const double *k1, double t,
                       const double *x, size_t nx, const double *u, const double *p,
                       const double *c, double dt, double max_step, double *x_next, double *xa,
                       double *xb, const fmu_work *work)
{{
    const double ratio = dt / max_step;
    const double **in = work->arg;
    double **out = work->res;
    const double *xc = x;
    double h, half, sixth;
    long long N, j;
    if (nx == 0) return 0;
    if (!(ratio <= 100000000.0)) return 1;
    N = (long long)ceil(ratio * (1.0 - 1e-9));
    if (N < 1) N = 1;
    h = dt / (double)N;
    half = 0.5 * h;
    sixth = h / 6.0;
    for (j = 0; j < N; j++) {{
        double tj = t + (double)j * h;
        double *xn = j == N - 1 ? x_next : ((j & 1) ? xb : xa);
        int fail;
        in[0] = &tj; in[1] = xc; in[2] = u; in[3] = p; in[4] = c;
        out[0] = xn;
        if (j == 0 && k1 != NULL) {{
            in[5] = k1; in[6] = &h; in[7] = &half; in[8] = &sixth;
            fail = rk4k(in, out, work->iw, work->w, 0);
        }} else {{
            in[5] = &h; in[6] = &half; in[7] = &sixth;
            fail = rk4(in, out, work->iw, work->w, 0);
        }}
        if (fail) return 1;
        xc = xn;
    }}
    return 0;
}}

/* One control period of dt from t (fmu_src/closed_loop.py): the sample, the controller's output,
   the plant's and the controller's sub-steps, each model's functions called as its own FMU's
   runtime calls them under a master. */
static int cl_period(double t, const double *x, const double *u, const double *p, double dt,
                     double *x_next, const fmu_work *work)
{{
    double *s = work->w + CL_W0;
    double *cpl = s + CL_CPL, *cct = s + CL_CCT, *uc = s + CL_UC, *up = s + CL_UP;
    double *yc = s + CL_YC, *k1 = s + CL_K1;
    const double *xp = x, *xc = x + CL_NXP, *pp = p, *pc = p + CL_PC;
    const double *ut = uc;
    const double **in = work->arg;
    double **out = work->res;
    size_t i;
    for (i = 0; i < CL_NUC; i++) uc[i] = UC_PLANT[i] ? xp[UC_INDEX[i]] : u[UC_INDEX[i]];
#if CL_JACOBI
    /* Jacobi: the torque comes from the sample of the period before */
    ut = s + CL_UT;
    for (i = 0; i < CL_NUC; i++) s[CL_UT + i] = UC_HELD[i] >= 0 ? x[CL_HELD + UC_HELD[i]] : uc[i];
#endif
    if (CL_NC_C > CL_NCP_C) {{
        in[0] = ut; in[1] = pc; in[2] = cct;
        out[0] = cct + CL_NCP_C;
        if ({controller_hold}(in, out, work->iw, work->w, 0)) return 1;
    }}
    in[0] = &t; in[1] = xc; in[2] = ut; in[3] = pc; in[4] = cct;
    out[0] = yc; out[1] = k1;
    if ({controller_out}(in, out, work->iw, work->w, 0)) return 1;
    for (i = 0; i < CL_NUP; i++) up[i] = UP_CONTROLLER[i] ? yc[UP_INDEX[i]] : u[UP_INDEX[i]];
    if (CL_NC_P > CL_NCP_P) {{
        in[0] = up; in[1] = pp; in[2] = cpl;
        out[0] = cpl + CL_NCP_P;
        if ({plant_hold}(in, out, work->iw, work->w, 0)) return 1;
    }}
    if (cl_substeps({plant_rk4}, {plant_rk4}, NULL, t, xp, CL_NXP, up, pp, cpl, dt, p[CL_SUB],
                    x_next, s + CL_XPA, s + CL_XPB, work)) {{
        return 1;
    }}
#if CL_JACOBI
    /* the controller steps with the new sample: its c_u anew, no k1 (out saw the old sample) */
    if (CL_NC_C > CL_NCP_C) {{
        in[0] = uc; in[1] = pc; in[2] = cct;
        out[0] = cct + CL_NCP_C;
        if ({controller_hold}(in, out, work->iw, work->w, 0)) return 1;
    }}
    for (i = 0; i < CL_NUC; i++) {{
        if (UC_HELD[i] >= 0) x_next[CL_HELD + UC_HELD[i]] = uc[i];
    }}
    return cl_substeps({controller_rk4}, {controller_rk4k}, NULL, t, xc, CL_NXC, uc, pc, cct, dt,
                       p[CL_SUB + 1], x_next + CL_NXP, s + CL_XCA, s + CL_XCB, work);
#else
    (void)ut;
    return cl_substeps({controller_rk4}, {controller_rk4k}, CL_NK1_C > 0 ? k1 : NULL, t, xc, CL_NXC,
                       uc, pc, cct, dt, p[CL_SUB + 1], x_next + CL_NXP, s + CL_XCA, s + CL_XCB,
                       work);
#endif
}}
"""


@dataclass(frozen=True)
class LoopGlue:
    """What ``model_c.py`` needs of a closed loop: the C of the period (before the wrappers), the
    extra compilation units, and the work sizes of all functions with the loop's part."""

    step_c: str
    units: tuple[str, ...]
    work: tuple[int, int, int, int]


def write_parts(spec: ModelSpec, src: Path, generated) -> LoopGlue:
    """Generate the plant's and the controller's CasADi C into ``src`` (each in its own unit) and
    the C of the control period of ``spec`` (a closed loop), whose own functions are
    ``generated`` (:func:`fmu_src.codegen.generate`)."""
    from fmu_src import codegen  # generation, not needed to describe a loop

    loop: ClosedLoop = spec.loop
    parts, units = {}, []
    for what, sub in (("plant", loop.plant), ("controller", loop.controller)):
        gen = codegen.generate(sub, src)
        unit = f"{spec.model_identifier}_{what}.c"
        (src / unit).write_text(_UNIT.format(unit=unit, what=what, casadi=gen.c_file.name,
                                             mid=spec.model_identifier))
        parts[what] = gen
        units.append(unit)
    plant, controller = parts["plant"], parts["controller"]
    up_controller, up_index = [], []
    for kind, j in loop.plant_inputs:
        if kind == "controller":
            source, index = controller.output_source[j]
            if source != "out":
                raise BuildError(
                    f"{spec.model_identifier}: the controller's output {loop.controller.outputs[j].name!r} "
                    f"feeds the plant but is a {source} value, not an output the controller computes")
            up_controller.append(1)
            up_index.append(index)
        else:
            up_controller.append(0)
            up_index.append(j)
    uc_plant = [1 if kind == "plant" else 0 for kind, _ in loop.controller_inputs]
    uc_index = [j for _, j in loop.controller_inputs]
    uc_held = [loop.held.index(i) if i in loop.held else -1 for i in range(len(loop.controller_inputs))]
    names = {f"{what}_{role}": parts[what].function_names[role]
             for what, roles in _ROLES.items() for role in roles}
    prototypes = "\n".join(
        f"int {name}(const double **arg, double **res, long long int *iw, double *w, int mem);"
        for name in sorted(set(names.values())))
    nxp, nxc = len(loop.plant.states), len(loop.controller.states)
    nuc, nup = len(loop.controller_inputs), len(loop.plant_inputs)
    w0 = max(g.work[3] for g in (generated, plant, controller))
    scratch = (plant.n_hold + controller.n_hold + 2 * nuc + nup + max(controller.n_out, 1)
               + max(controller.n_k1, 1) + 2 * nxp + 2 * nxc)
    step_c = _STEP.format(
        prototypes=prototypes, nxp=nxp, nxc=nxc, nuc=nuc, nup=nup,
        pc=len(loop.plant.parameters), sub=len(loop.plant.parameters) + len(loop.controller.parameters),
        held_at=nxp + nxc, nc_p=plant.n_hold, ncp_p=plant.n_param, nc_c=controller.n_hold,
        ncp_c=controller.n_param, nk1_c=controller.n_k1, jacobi=int(loop.scheme == "jacobi"), w0=w0,
        nuc_table=max(nuc, 1), uc_plant=", ".join(map(str, uc_plant)) or "0",
        uc_index=", ".join(map(str, uc_index)) or "0", uc_held=", ".join(map(str, uc_held)) or "-1",
        nup_table=max(nup, 1), up_controller=", ".join(map(str, up_controller)) or "0",
        up_index=", ".join(map(str, up_index)) or "0", nyo_c=max(controller.n_out, 1),
        nk1_table=max(controller.n_k1, 1), **names)
    work = tuple(max(g.work[k] for g in (generated, plant, controller)) for k in range(3))
    return LoopGlue(step_c, tuple(units), (max(work[0], 9), max(work[1], 2), work[2], w0 + scratch))
