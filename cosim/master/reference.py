"""References for the co-simulation: the same closed loop without FMUs.

Both references take the models' :class:`fmu_src.spec.ModelSpec` (the very
CasADi functions the FMUs are generated from: ``ode``, ``output``,
``initial_state``) and the same connections and parameter values as the
master, so they differ from a co-simulation only in what they are meant to
differ in.  The sampled one records what the master records: a connected output is the value
its destination received in that step (:mod:`cosim.master.plan`).

:class:`SampledReference` (monolithic, sampled)
    One process, one CasADi function per communication step that does what
    the master and the FMU runtime do: at ``t_k = t0 + k h`` the exchange in
    Gauss-Seidel (or Jacobi) order with inputs held over the step (zero-order
    hold), then for each model ``N = ceil(h / max_internal_step)`` classical
    RK4 steps of ``h / N`` with internal times ``t_k + j h/N``, written in the
    same floating-point operation order as ``fmu_src/c/fmu_runtime.c``
    (``x + 0.5*dt*k1``, ..., ``x + dt/6*(k1 + 2 k2 + 2 k3 + k4)``).  The
    initialisation is the master's: inputs at their start values, then two
    dependency-order exchanges at ``t0`` (one in initialisation mode, one
    after it).  A Gauss-Seidel co-simulation therefore reproduces it to
    round-off, and a Jacobi co-simulation differs from it by O(h).
    ``mapaccum`` rolls ``chunk`` steps into one call; with ``jit=True`` (the
    default) CasADi compiles that loop with the system C compiler, which
    makes a 10 s run at ``h = 1e-5`` (a million steps) take seconds.

:class:`ContinuousReference` (continuous time)
    The controller evaluated inside the integrator: one ODE for the stacked
    state of all models, the connections resolved at every evaluation in
    dependency order (no hold, no delay), integrated by
    :func:`scipy.integrate.solve_ivp` with an adaptive step.  This is the
    limit ``h -> 0`` of the sampled loop.  The robust terms ``sgn(z2)`` and
    ``z2/||z2||`` (37) and the Coulomb friction ``sign(qd)`` are
    discontinuous: an adaptive solver then crawls (or chatters) along the
    sliding surface, so for this reference set the controller's
    ``boundary_layer`` parameter (for example 1e-3 rad/s, which replaces the
    discontinuities by ``sat(z2/phi)`` and ``z2/max(||z2||, phi)``) and
    compare with co-simulations run with the same value.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fmu_src import rk4

from cosim.master.connections import Connection, as_connections
from cosim.errors import ConnectionConfigError, CosimError, ParameterError
from cosim.master.options import DEFAULT_BOUND, SCHEMES
from cosim.master.run_result import package_versions
from cosim.results.result import Divergence, SimulationResult, qualified, split_qualified

MAX_STEP_NAME = "max_internal_step"
#: The linearised step (:meth:`SampledReference.tangent_function`) unrolls at most this many internal steps.
UNROLLED = 16
#: The FMUs' runtime parameter choosing the internal rule: 0 = RK4 (default), 1 = explicit Euler.
INTEGRATOR_NAME = "integrator"


def internal_steps(h: float, max_internal_step: float) -> int:
    """``N = ceil(h / max_internal_step (1 - 1e-9))``: the runtime's relative guard
    (``FMU_STEP_GUARD`` in fmu_runtime.c), so an h a few ulp above a multiple of the internal step
    takes that multiple."""
    return max(1, int(math.ceil((h / max_internal_step) * (1.0 - 1e-9))))


@dataclass
class _Model:
    name: str
    spec: object
    p: np.ndarray
    max_internal_step: float
    integrator: int
    inputs: list[str]
    outputs: list[str]
    states: list[str]


def _models(specs: Mapping[str, object], parameters: Mapping[str, Mapping[str, float]] | None) -> list[_Model]:
    parameters = parameters or {}
    unknown = set(parameters) - set(specs)
    if unknown:
        raise ParameterError(f"parameters given for unknown instances {sorted(unknown)}; instances: {list(specs)}")
    out = []
    for name, spec in specs.items():
        values = dict(parameters.get(name, {}))
        mis = float(values.pop(MAX_STEP_NAME, spec.default_max_internal_step))
        integrator = values.pop(INTEGRATOR_NAME, 0.0)
        integrator = {"rk4": 0, "euler": 1}.get(str(integrator).lower(), integrator)
        if integrator not in (0, 1):
            raise ParameterError(f"{name}.{INTEGRATOR_NAME} = {integrator!r} is not rk4 (0) or euler (1)")
        pnames = [v.name for v in spec.parameters]
        bad = set(values) - set(pnames)
        if bad:
            raise ParameterError(f"{name}: unknown parameters {sorted(bad)}")
        p = np.array([float(values.get(v.name, v.start)) for v in spec.parameters])
        for v, x in zip(spec.parameters, p):
            if not v.accepts(x):
                raise ParameterError(f"{name}.{v.name} = {x!r} is not {v.range_text()}")
        out.append(_Model(name, spec, p, mis, int(integrator), [v.name for v in spec.inputs],
                          [v.name for v in spec.outputs], [v.name for v in spec.states]))
    return out


def _wiring(models: list[_Model], connections: list[Connection]) -> dict[tuple[str, str], tuple[str, int]]:
    """(dst, input name) -> (src, index into src's y)."""
    by = {m.name: m for m in models}
    wires = {}
    for c in connections:
        if c.src not in by or c.dst not in by:
            raise ConnectionConfigError(f"connection '{c}' names an unknown instance; instances: {list(by)}")
        if c.src_var not in by[c.src].outputs:
            raise ConnectionConfigError(f"connection '{c}': {c.src} has no output {c.src_var!r}")
        if c.dst_var not in by[c.dst].inputs:
            raise ConnectionConfigError(f"connection '{c}': {c.dst} has no input {c.dst_var!r}")
        wires[(c.dst, c.dst_var)] = (c.src, by[c.src].outputs.index(c.src_var))
    for m in models:
        for u in m.inputs:
            if (m.name, u) not in wires:
                raise ConnectionConfigError(f"input {m.name}.{u} is not connected")
    return wires


def _order(models: list[_Model], wires) -> list[_Model]:
    """Dependency order: a model comes after the models feeding inputs its *connected* outputs depend on.

    The structural Jacobian of ``output`` with respect to ``u`` says which
    outputs are direct feedthrough (the plant's ``qdd`` is, but it is not
    connected; the controller's ``tau`` is).  On an algebraic loop the
    declared order is kept, as in :func:`cosim.master.connections.step_order`.
    """
    by = {m.name: m for m in models}
    used = {m.name: sorted({idx for (_, _), (src, idx) in wires.items() if src == m.name}) for m in models}
    after: dict[str, set[str]] = {m.name: set() for m in models}
    for m in models:
        if not m.inputs or not used[m.name]:
            continue
        jac = m.spec.output.sparsity_jac(2, 0)  # rows: y entries, columns: u entries
        feeds = {int(c) for r, c in zip(*jac.get_triplet()) if r in used[m.name]}
        for k in feeds:
            src, _ = wires[(m.name, m.inputs[k])]
            if src != m.name:
                after[m.name].add(src)
    order, remaining = [], [m.name for m in models]
    while remaining:
        ready = [n for n in remaining if after[n] <= set(order)]
        if not ready:
            return list(models)
        order.append(ready[0])
        remaining.remove(ready[0])
    return [by[n] for n in order]


class SampledReference:
    """The monolithic sampled closed loop (see the module docstring).

    Parameters
    ----------
    specs
        Instance name -> :class:`fmu_src.spec.ModelSpec`, the same names the
        co-simulation uses (``"plant"``, ``"controller"``).
    connections
        As for :class:`cosim.master.cosimulation.CoSimulation`.
    parameters
        Instance -> {parameter name -> value}; ``max_internal_step`` is
        accepted as for the FMUs.
    jit
        Compile the stepping loop with CasADi's JIT (system C compiler).
    chunk
        Communication steps per compiled call.
    """

    def __init__(
        self,
        specs: Mapping[str, object],
        connections: Iterable[Connection | str],
        parameters: Mapping[str, Mapping[str, float]] | None = None,
        jit: bool = True,
        chunk: int = 2000,
    ) -> None:
        self.models = _models(specs, parameters)
        self.connections = as_connections(connections)
        self.wires = _wiring(self.models, self.connections)
        self.ordered = _order(self.models, self.wires)
        self.jit = jit
        self.chunk = int(chunk)
        self._cache: dict = {}
        self._rk4_steps: dict = {}

    # -- symbolic construction ---------------------------------------------

    def _exchange(self, t, xs: dict, us: dict, scheme: str) -> dict:
        """The inputs after one exchange at ``t``: Gauss-Seidel in order, or Jacobi."""
        import casadi

        us = dict(us)
        ys_prev = {}
        if scheme == "jacobi":
            for m in self.ordered:
                ys_prev[m.name] = m.spec.output(t, xs[m.name], us[m.name], m.p)
        for m in self.ordered:
            if scheme == "gauss-seidel":
                y = m.spec.output(t, xs[m.name], us[m.name], m.p)
            else:
                y = ys_prev[m.name]
            for dst in self.ordered:
                entries = []
                changed = False
                for k, uname in enumerate(dst.inputs):
                    src, idx = self.wires[(dst.name, uname)]
                    if src == m.name:
                        entries.append(y[idx])
                        changed = True
                    else:
                        entries.append(us[dst.name][k])
                if changed:
                    us[dst.name] = casadi.vertcat(*entries)
        return us

    def _initial(self, t0: float):
        import casadi

        xs = {m.name: casadi.DM(m.spec.initial_state(m.p)) for m in self.models}
        us = {m.name: casadi.DM([float(v.start) if v.start is not None else 0.0 for v in m.spec.inputs])
              for m in self.models}
        for _ in range(2):  # in initialisation mode, then after exiting it (as the master)
            us = {k: casadi.DM(v) for k, v in self._exchange(casadi.DM(t0), xs, us, "gauss-seidel").items()}
        return xs, us

    def _step_function(self, h: float, scheme: str, record: tuple[str, ...], states: bool = False):
        import casadi

        key = (h, scheme, record, states)
        if key in self._cache:
            return self._cache[key]
        t = casadi.MX.sym("t")
        xs = {m.name: casadi.MX.sym(f"x_{m.name}", len(m.states)) for m in self.models}
        us = {m.name: casadi.MX.sym(f"u_{m.name}", len(m.inputs)) for m in self.models}
        un = self._exchange(t, xs, us, scheme)
        ys = {m.name: m.spec.output(t, xs[m.name], un[m.name], m.p) for m in self.models}
        xn = {}
        for m in self.models:
            n_internal = internal_steps(h, m.max_internal_step)
            if m.integrator == 1:
                xn[m.name] = _euler(m.spec.ode, t, xs[m.name], un[m.name], m.p, h, n_internal)
            else:
                xn[m.name] = _rk4(t, xs[m.name], un[m.name], m.p, h, n_internal, self._rk4_step(m))
        rec = []
        by = {m.name: m for m in self.models}
        applied = self._applied(un)
        for name in record:
            inst, var = split_qualified(name)
            m = by[inst]
            if (inst, var) in applied:  # a connected output: the value its destination received
                rec.append(applied[(inst, var)])
            elif var in m.outputs:
                rec.append(ys[inst][m.outputs.index(var)])
            elif var in m.states:
                rec.append(xs[inst][m.states.index(var)])
            elif var in m.inputs:
                rec.append(un[inst][m.inputs.index(var)])
            else:
                raise ConnectionConfigError(f"record: {inst} has no output, state or input {var!r}")
        X = casadi.vertcat(*[xs[m.name] for m in self.models], *[us[m.name] for m in self.models])
        Xn = casadi.vertcat(*[xn[m.name] for m in self.models], *[un[m.name] for m in self.models])
        if states:  # the loop's state at the step's start, and the inputs this exchange set
            rec = [*[xs[m.name] for m in self.models], *[un[m.name] for m in self.models], *rec]
        R = casadi.vertcat(*rec) if rec else casadi.MX(0, 1)
        step = casadi.Function("cosim_reference_step", [X, t], [Xn, R], ["X", "t"], ["X_next", "record"])
        opts = {}
        if self.jit:
            # jit_cleanup off: the scratch folder goes as a whole with this object (_jit_dir), and
            # CasADi's own cleanup, running when its functions die, found the files gone and warned
            opts = {"jit": True, "compiler": "shell", "jit_name": "cosim_reference", "jit_cleanup": False,
                    "jit_options": {"flags": ["-O2"], "verbose": False, "cleanup": False,
                                    "directory": self._jit_dir()}}
        loop = step.mapaccum("cosim_reference_loop", self.chunk, [0], [0], opts)
        self._cache[key] = (step, loop)
        return self._cache[key]

    def _applied(self, un: dict) -> dict:
        """``(instance, output) -> value`` of every connected output: what its destination received
        in this exchange (the co-simulation records the same, :mod:`cosim.master.plan`)."""
        by = {m.name: m for m in self.models}
        out = {}
        for (dst, uname), (src, idx) in self.wires.items():
            out.setdefault((src, by[src].outputs[idx]), un[dst][by[dst].inputs.index(uname)])
        return out

    def _internal_steps_rolled(self, m: _Model, t, x, u, h, n: int):
        """``n`` internal steps of ``m`` over ``h`` (symbolic): the same steps as :func:`_rk4` /
        :func:`_euler`, at the internal times ``t + j h / n``; beyond :data:`UNROLLED` steps as one
        rolled-up call (``mapaccum``), so that the graph, and its compiled code, stop growing
        with ``n`` (unrolled, a short loop evaluates about twice as fast)."""
        import casadi

        if x.size1() == 0:
            return x
        if n <= UNROLLED:
            if m.integrator == 1:
                return _euler(m.spec.ode, t, x, u, m.p, h, n)
            return _rk4(t, x, u, m.p, h, n, self._rk4_step(m))
        xs, ts, us, dts = (casadi.MX.sym(name, size) for name, size in
                           (("x", x.size1()), ("t", 1), ("u", u.size1()), ("dt", 1)))
        if m.integrator == 1:
            nxt = xs + dts * m.spec.ode(ts, xs, us, m.p)
        else:
            nxt = self._rk4_step(m)(ts, xs, us, m.p, dts, 0.5 * dts, dts / 6.0)
        sub = casadi.Function(f"{m.name}_internal_step", [xs, ts, us, dts], [nxt])
        dt = h / float(n)
        times = t + dt * casadi.DM(list(map(float, range(n)))).T
        rolled = sub.mapaccum(f"{m.name}_internal_steps", n)
        return rolled(x, times, casadi.repmat(u, 1, n), casadi.repmat(dt, 1, n))[:, n - 1]

    def _rk4_step(self, m: _Model):
        """The RK4 step function of ``m`` (:func:`fmu_src.rk4.step_function`), built once."""
        if m.name not in self._rk4_steps:
            self._rk4_steps[m.name] = rk4.step_function(m.spec.ode)[0]
        return self._rk4_steps[m.name]

    def _jit_dir(self) -> str:
        """A private scratch folder for CasADi's JIT files (never the working directory), removed with the object."""
        if getattr(self, "_scratch", None) is None:
            import shutil
            import tempfile
            import weakref

            self._scratch = tempfile.mkdtemp(prefix="cosim_reference_jit_")
            weakref.finalize(self, shutil.rmtree, self._scratch, True)
        return self._scratch

    # -- running ------------------------------------------------------------

    def default_record(self) -> list[str]:
        return [qualified(m.name, y) for m in self.models for y in m.outputs]

    def run(
        self,
        h: float,
        t_stop: float,
        scheme: str = "gauss-seidel",
        t0: float = 0.0,
        record: Sequence[str] | None = None,
        record_every: int = 1,
        bound: float = DEFAULT_BOUND,
    ) -> SimulationResult:
        """Run the sampled loop; same arguments and result type as :meth:`cosim.master.cosimulation.CoSimulation.run`."""
        if scheme not in SCHEMES:
            raise CosimError(f"scheme must be one of {SCHEMES}, not {scheme!r}")
        span = t_stop - t0
        n_steps = round(span / h)
        if n_steps < 1 or abs(n_steps * h - span) > 1e-9 * max(1.0, abs(span)):
            raise CosimError(f"t_stop - t0 = {span!r} s is not an integer multiple of h = {h!r} s")
        record = tuple(record) if record is not None else tuple(self.default_record())
        wall0 = _time.perf_counter()
        step, loop = self._step_function(float(h), scheme, record)
        time, data, divergence = self._roll(loop, t0, h, n_steps, int(record_every), record, bound)
        every = int(record_every)
        units = {}
        by = {m.name: m for m in self.models}
        for name in record:
            inst, var = split_qualified(name)
            table = {v.name: v for v in (*by[inst].spec.outputs, *by[inst].spec.states, *by[inst].spec.inputs)}
            units[name] = table[var].unit
        meta = {
            "reference": "monolithic sampled",
            "parameters": {m.name: dict(zip([v.name for v in m.spec.parameters], m.p.tolist())) for m in self.models},
            "max_internal_step": {m.name: m.max_internal_step for m in self.models},
            "connections": [str(c) for c in self.connections],
            "order": [m.name for m in self.ordered],
            "h": h, "t0": t0, "t_stop": t_stop, "n_steps": n_steps, "scheme": scheme,
            "record_every": every, "bound": bound, "jit": self.jit,
            "wall_time_s": _time.perf_counter() - wall0, "versions": package_versions(),
        }
        return SimulationResult(time=time, signals={n: data[i].copy() for i, n in enumerate(record)},
                                units=units, divergence=divergence, metadata=meta)

    def _roll(self, loop, t0: float, h: float, n_steps: int, every: int, names: Sequence[str], bound: float):
        """Run ``loop`` (:meth:`_step_function`'s) from the initialisation: the times and rows of
        every ``every``-th step and the last, and the divergence (``names`` label the rows)."""
        xs, us = self._initial(t0)
        X = np.concatenate([np.asarray(xs[m.name]).ravel() for m in self.models]
                           + [np.asarray(us[m.name]).ravel() for m in self.models])
        times, rows = [], []
        divergence = None
        k = 0
        K = self.chunk
        while k <= n_steps and divergence is None:
            ks = np.arange(k, k + K)
            tk = t0 + ks * h  # t_k = t0 + k h from the integer count
            Xn, R = loop(X, tk.reshape(1, -1))
            R = np.asarray(R).reshape(len(names), K) if len(names) else np.zeros((0, K))
            valid = ks <= n_steps
            Rv = R[:, valid]
            bad = ~np.all(np.abs(Rv) < bound, axis=0)
            if np.any(bad):
                j = int(np.argmax(bad))
                col = Rv[:, j]
                i = int(np.argmax(~(np.abs(col) < bound)))
                inst, var = split_qualified(names[i])
                v = float(col[i])
                divergence = Divergence(float(tk[j]), int(ks[j]), inst, var, v,
                                        "non-finite" if not math.isfinite(v) else "bound",
                                        "monolithic sampled reference")
                valid = ks < ks[j]
            sel = valid & ((ks % every == 0) | (ks == n_steps))
            times.append(tk[sel])
            rows.append(R[:, sel])
            X = np.asarray(Xn)[:, -1]
            k += K
        return np.concatenate(times), np.concatenate(rows, axis=1), divergence

    # -- linearisation --------------------------------------------------------

    def state_layout(self) -> list[str]:
        """The entries of the loop's state ``X`` over one communication step: every model's states,
        then every model's inputs as held from the previous exchange (qualified names)."""
        return ([qualified(m.name, x) for m in self.models for x in m.states]
                + [qualified(m.name, u) for m in self.models for u in m.inputs])

    def trajectory(self, h: float, t_stop: float, scheme: str = "gauss-seidel", every: int = 1,
                   bound: float = DEFAULT_BOUND) -> tuple[np.ndarray, np.ndarray, Divergence | None]:
        """The loop's trajectory: ``(times, S, divergence)``, ``S[:, j]`` at ``times[j]`` (every
        ``every``-th step from 0 and the last) holding every model's states at the step's start, then
        the inputs the step's exchange set (:meth:`state_layout`'s order; the inputs a step *holds*
        under Jacobi are those set at the previous step)."""
        n_steps = round(t_stop / h)
        if n_steps < 1 or abs(n_steps * h - t_stop) > 1e-9 * max(1.0, t_stop):
            raise CosimError(f"t_stop = {t_stop!r} s is not an integer multiple of h = {h!r} s")
        _, loop = self._step_function(float(h), scheme, (), states=True)
        return self._roll(loop, 0.0, h, n_steps, int(every), self.state_layout(), bound)

    def tangent_function(self, scheme: str, n_internal: Sequence[int], n_dirs: int, chunk: int):
        """The linearised step, rolled over ``chunk`` steps: a CasADi function
        ``(V, X, t, h) -> (V_next, log_norms)``.

        One communication step maps ``X_k`` to ``X_{k+1} = F(X_k, t_k; h)`` (the exchange and the
        models' internal steps of ``_step_function``, ``h`` symbolic); its Jacobian ``J_k``
        (exact, by CasADi's forward mode) acts on ``n_dirs`` directions ``V``.  Rolled over
        ``chunk`` steps with the points ``X_k, t_k`` given (columns of ``X`` and ``t``) and ``h``
        repeated: ``V <- J_k V``, each column then divided by its norm, whose logarithm is the
        output (``n_dirs x chunk``).  ``n_internal`` is each model's internal step count (it fixes
        the graph, so one function serves every ``h`` with those counts).
        """
        import casadi

        key = ("tangent", scheme, tuple(n_internal), n_dirs, chunk)
        if key in self._cache:
            return self._cache[key]
        t, h = casadi.MX.sym("t"), casadi.MX.sym("h")
        sizes = [len(m.states) for m in self.models] + [len(m.inputs) for m in self.models]
        X = casadi.MX.sym("X", sum(sizes))
        V = casadi.MX.sym("V", sum(sizes), n_dirs)
        parts = casadi.vertsplit(X, [int(x) for x in np.cumsum([0, *sizes])])
        xs = {m.name: parts[i] for i, m in enumerate(self.models)}
        us = {m.name: parts[len(self.models) + i] for i, m in enumerate(self.models)}
        un = self._exchange(t, xs, us, scheme)
        xn = {m.name: self._internal_steps_rolled(m, t, xs[m.name], un[m.name], h, n)
              for m, n in zip(self.models, n_internal)}
        Xn = casadi.vertcat(*[xn[m.name] for m in self.models], *[un[m.name] for m in self.models])
        JV = casadi.jtimes(Xn, X, V)
        norms = casadi.sqrt(casadi.sum1(JV * JV))
        step = casadi.Function("cosim_tangent_step", [V, X, t, h],
                               [JV / casadi.repmat(norms, JV.size1(), 1), casadi.log(norms).T])
        opts = {}
        if self.jit:  # -O1: a third faster to compile than -O2 for a loop evaluated a few times
            opts = {"jit": True, "compiler": "shell", "jit_name": "cosim_tangent", "jit_cleanup": False,
                    "jit_options": {"flags": ["-O1"], "verbose": False, "cleanup": False,
                                    "directory": self._jit_dir()}}
        self._cache[key] = step.mapaccum("cosim_tangent_loop", chunk, [0], [0], opts)
        return self._cache[key]


def _rk4(t, x, u, p, h: float, n_internal: int, step):
    """``n_internal`` classical RK4 steps of ``h / n_internal``, each the FMU's: ``step`` is
    :func:`fmu_src.rk4.step_function`'s (the closed form of an affine-diagonal law, else the four
    stages in fmu_runtime.c's operation order)."""
    dt = h / float(n_internal)
    half, sixth = 0.5 * dt, dt / 6.0
    xc = x
    for j in range(n_internal):
        xc = step(t + float(j) * dt, xc, u, p, dt, half, sixth)
    return xc


def _euler(ode, t, x, u, p, h: float, n_internal: int):
    """``n_internal`` explicit Euler steps ``x + dt f(t_j, x, u, p)`` of ``dt = h / n_internal``
    (the runtime's ``integrator = 1``)."""
    dt = h / float(n_internal)
    xc = x
    for j in range(n_internal):
        xc = xc + dt * ode(t + float(j) * dt, xc, u, p)
    return xc


class ContinuousReference:
    """The continuous-time closed loop, solved with an adaptive step (see the module docstring).

    Parameters
    ----------
    specs, connections, parameters
        As for :class:`SampledReference` (``max_internal_step`` is ignored).
    """

    def __init__(
        self,
        specs: Mapping[str, object],
        connections: Iterable[Connection | str],
        parameters: Mapping[str, Mapping[str, float]] | None = None,
    ) -> None:
        self.models = _models(specs, parameters)
        self.connections = as_connections(connections)
        self.wires = _wiring(self.models, self.connections)
        self.ordered = _order(self.models, self.wires)
        self._functions = None

    def _loop_free(self) -> bool:
        """Whether the dependency order resolves every connected feedthrough output."""
        names = [m.name for m in self.ordered]
        for pos, m in enumerate(self.ordered):
            if not m.inputs:
                continue
            used = sorted({idx for (_, _), (src, idx) in self.wires.items() if src == m.name})
            jac = m.spec.output.sparsity_jac(2, 0)
            for r, c in zip(*jac.get_triplet()):
                if r in used:
                    src, _ = self.wires[(m.name, m.inputs[c])]
                    if names.index(src) >= pos:
                        return False
        return True

    def _build(self):
        import casadi

        t = casadi.SX.sym("t")
        sizes = [len(m.states) for m in self.models]
        Z = casadi.SX.sym("Z", sum(sizes))
        xs, off = {}, 0
        for m, s in zip(self.models, sizes):
            xs[m.name] = Z[off:off + s]
            off += s
        # Inputs resolved continuously, in dependency order: a model's connected outputs are
        # evaluated once the models they depend on are known; inputs fed by models later in
        # the order are placeholders (zeros), which is exact because the order guarantees the
        # connected outputs do not depend on them (the plant's q, qd do not depend on tau).
        ys: dict = {}
        for m in self.ordered:
            entries = []
            for uname in m.inputs:
                src, idx = self.wires[(m.name, uname)]
                entries.append(ys[src][idx] if src in ys else casadi.SX(0))
            u_m = casadi.vertcat(*entries) if entries else casadi.SX(0, 1)
            ys[m.name] = m.spec.output(t, xs[m.name], u_m, m.p)
        us = {}
        for m in self.models:
            entries = [ys[src][idx] for src, idx in (self.wires[(m.name, u)] for u in m.inputs)]
            us[m.name] = casadi.vertcat(*entries) if entries else casadi.SX(0, 1)
        ys = {m.name: m.spec.output(t, xs[m.name], us[m.name], m.p) for m in self.models}
        if not self._loop_free():
            raise CosimError("ContinuousReference: the connected outputs form an algebraic loop; not supported")
        dZ = casadi.vertcat(*[m.spec.ode(t, xs[m.name], us[m.name], m.p) for m in self.models])
        Y = casadi.vertcat(*[ys[m.name] for m in self.models])
        f = casadi.Function("continuous_rhs", [t, Z], [dZ])
        g = casadi.Function("continuous_out", [t, Z], [Y])
        self._functions = (f, g)
        return f, g

    def run(
        self,
        t_stop: float,
        t0: float = 0.0,
        sample: float = 1e-3,
        record: Sequence[str] | None = None,
        method: str = "RK45",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        max_step: float = np.inf,
    ) -> SimulationResult:
        """Integrate from ``t0`` to ``t_stop``; sample the outputs every ``sample`` seconds.

        Returns a :class:`~cosim.results.result.SimulationResult` with the same
        qualified output names as a co-simulation (``"plant.q[1]"``, ...).
        """
        from scipy.integrate import solve_ivp

        f, g = self._functions or self._build()
        x0 = np.concatenate([np.asarray(m.spec.initial_state(m.p)).ravel() for m in self.models])
        n = int(round((t_stop - t0) / sample))
        t_eval = t0 + np.arange(n + 1) * sample
        wall0 = _time.perf_counter()
        sol = solve_ivp(lambda t, z: np.asarray(f(t, z)).ravel(), (t0, t_stop), x0, method=method,
                        t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step)
        names = [qualified(m.name, y) for m in self.models for y in m.outputs]
        units = {qualified(m.name, v.name): v.unit for m in self.models for v in m.spec.outputs}
        Y = np.column_stack([np.asarray(g(t, z)).ravel() for t, z in zip(sol.t, sol.y.T)]) if sol.t.size else \
            np.zeros((len(names), 0))
        finite = np.all(np.isfinite(Y), axis=0)
        divergence = None
        if not sol.success or not np.all(finite):
            j = int(np.argmin(finite)) if not np.all(finite) else sol.t.size
            divergence = Divergence(float(sol.t[j - 1]) if j else t0, j, self.models[0].name, "", None,
                                    "fmi-status", f"solve_ivp: {sol.message}")
            Y, ts = Y[:, :j], sol.t[:j]
        else:
            ts = sol.t
        wanted = list(record) if record is not None else names
        signals = {nm: Y[names.index(nm)].copy() for nm in wanted}
        meta = {
            "reference": "continuous", "method": method, "rtol": rtol, "atol": atol, "sample": sample,
            "t0": t0, "t_stop": t_stop, "n_rhs": int(sol.nfev), "wall_time_s": _time.perf_counter() - wall0,
            "parameters": {m.name: dict(zip([v.name for v in m.spec.parameters], m.p.tolist())) for m in self.models},
            "versions": package_versions(),
        }
        return SimulationResult(time=ts, signals=signals, units={k: units[k] for k in wanted},
                                divergence=divergence, metadata=meta)
