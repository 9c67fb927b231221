"""A Model Exchange member of a co-simulation: the master integrates the FMU itself.

Many tools prefer a plant as Model Exchange: they integrate its ``x' = f(t, x, u, p)`` with their
own variable-step solver.  :class:`ModelExchangeMember` does that inside this master, so a study
can compare the plant's internal fixed-step RK4 (Co-Simulation, ``max_internal_step``) with an
error-controlled integration of the same model.  It has the interface of a Co-Simulation member
(:class:`cosim.master.fmu.FMUInstance`): the master sets its inputs and reads its outputs at each
communication point, and its ``do_step(t, h)`` integrates from ``t`` to ``t + h`` with the inputs
held (the zero-order hold of the Co-Simulation FMUs):

1. an event iteration at ``t`` (the inputs just changed, a discontinuity of ``f``): enter Event
   Mode, update the discrete states (the FMU chooses the modes of its switching points anew,
   :mod:`fmu_src.switching`), enter Continuous-Time Mode, restart the solver at ``t``;
2. the solver steps to ``t + h``; at each state event it reports (an event indicator crossed
   zero: a joint velocity of the plant, where its Coulomb friction switches), the same event
   iteration, then on.

Solvers (:class:`ModelExchangeOptions`):

``"cvode"`` (default)
    SUNDIALS CVODE (BDF, dense Newton) through FMPy's bindings (``fmpy.sundials.CVodeSolver``),
    with its root finding on the event indicators; relative tolerance ``rtol``, absolute
    tolerance ``rtol`` times each state's nominal value (as FMPy's own Model Exchange simulation).
``"scipy"``
    ``scipy.integrate.solve_ivp`` (``method``, default ``"DOP853"``) with each event indicator as a
    terminal event, relative tolerance ``rtol`` and the same absolute tolerances.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from cosim.errors import CosimError
from cosim.master.fmi_api import MODEL_EXCHANGE
from cosim.master.fmu import FMUFile, FMUInstance

SOLVERS = ("cvode", "scipy")


@dataclass(frozen=True)
class ModelExchangeOptions:
    """How a :class:`ModelExchangeMember` integrates.

    Parameters
    ----------
    solver
        ``"cvode"`` or ``"scipy"`` (module docstring).
    rtol
        Relative tolerance; the absolute tolerance of each state is ``rtol`` times its nominal
        value.  Default 1e-8: the plant's states are O(1) rad and rad/s, so 1e-8 rad is far below
        what a communication step of 1e-5 s to 1e-3 s resolves.
    max_step
        Largest solver step (s); ``inf``: the solver's choice.
    method
        The ``solve_ivp`` method of the ``"scipy"`` solver.
    max_steps
        CVODE's limit on its internal steps per communication step.
    max_events
        The limit on state events per communication step: more means the modes chatter (a
        Zeno behaviour the model should not have) and the step fails rather than loop.
    """

    solver: str = "cvode"
    rtol: float = 1e-8
    max_step: float = math.inf
    method: str = "DOP853"
    max_steps: int = 100000
    max_events: int = 1000

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise CosimError(f"Model Exchange solver must be one of {SOLVERS}, not {self.solver!r}")
        if not (self.rtol > 0 and math.isfinite(self.rtol)):
            raise CosimError(f"Model Exchange rtol must be a positive finite number, not {self.rtol!r}")
        if not self.max_step > 0:
            raise CosimError(f"Model Exchange max_step must be > 0, not {self.max_step!r}")


class _NoInputs:
    """FMPy's solver applies input signals at each root evaluation; the master sets the inputs."""

    def apply(self, t, **kwargs) -> None:  # noqa: ARG002
        pass


class _Call:
    """An exchange function of the stepping loop, named for its messages (Python loop only)."""

    def __init__(self, fn, name: str) -> None:
        self._fn = fn
        self.__name__ = name

    def __call__(self, component, *args):  # noqa: ARG002 (the loop's signature)
        return self._fn(*args)


class _Exchange:
    def __init__(self, member: ModelExchangeMember) -> None:
        b = member.binding
        self.component = ctypes.c_void_p(b.component)
        self.get_real = _Call(b.get_reals, b.CALLS["get_reals"])
        self.set_real = _Call(b.set_reals, b.CALLS["set_reals"])
        self.do_step = _Call(member.do_step, f"{member.options.solver} integration of {b.CALLS['get_derivatives']}")


class ModelExchangeMember(FMUInstance):
    """An FMU's Model Exchange interface as a member of a co-simulation (module docstring).

    Parameters
    ----------
    fmu
        The loaded file; it must offer Model Exchange.
    name
        Instance name.
    options
        The solver and its tolerances.
    debug_logging
        ``loggingOn`` and every log category (``logEvents`` traces the modes at each event).
    """

    def __init__(self, fmu: FMUFile, name: str, options: ModelExchangeOptions | None = None,
                 debug_logging: bool = False, log_size: int = 50) -> None:
        if not fmu.has_model_exchange:
            raise CosimError(f"{fmu.path} has no Model Exchange interface (a Co-Simulation FMU only: its "
                             "model has no continuous states); run it as Co-Simulation")
        self.options = options or ModelExchangeOptions()
        super().__init__(fmu, name, debug_logging, log_size, interface=MODEL_EXCHANGE)
        self.exchange = _Exchange(self)
        self.n_events = 0
        self._solver = None

    def exit_initialization_mode(self) -> None:
        super().exit_initialization_mode()
        md = self.fmu.description
        self.nx = len(md.derivatives) if self.fmu.version == 2 else \
            sum(1 for v in md.modelVariables if v.name.startswith("der("))
        self.nz = self._number_of_event_indicators()
        self._t = self._start_time
        self._event_iteration()

    def setup_experiment(self, t0: float, t_stop: float | None) -> None:
        self._start_time = float(t0)
        super().setup_experiment(t0, t_stop)

    def _number_of_event_indicators(self) -> int:
        md = self.fmu.description
        if self.fmu.version == 2:
            return int(md.numberOfEventIndicators or 0)
        raw = md.fmi3
        sizes = {v.valueReference: v for v in raw.modelVariables}
        n = 0
        for u in raw.eventIndicators:
            v = sizes[u.variable.valueReference]
            count = 1
            for d in v.dimensions or []:
                count *= int(d.start)
            n += count
        return n

    def _check(self, operation: str, status: int) -> int:
        return super()._check(operation, status)

    def _event_iteration(self) -> None:
        """Event Mode at the current time: the modes chosen anew, back to Continuous-Time Mode,
        the solver restarted."""
        b = self.binding
        if self._solver is not None:
            self._check("enter_event_mode", b.enter_event_mode())
        status, _ = b.update_discrete_states()
        self._check("update_discrete_states", status)
        self._check("enter_continuous_time_mode", b.enter_continuous_time_mode())
        self._restart()

    # -- the solver callbacks ---------------------------------------------------------------

    def _set_time(self, t) -> None:
        self._check("set_time", self.binding.set_time(float(t)))

    def _get_x(self, x, n) -> None:
        self._check("get_continuous_states", self.binding.get_continuous_states(x, n))

    def _set_x(self, x, n) -> None:
        self._check("set_continuous_states", self.binding.set_continuous_states(x, n))

    def _get_dx(self, dx, n) -> None:
        self._check("get_derivatives", self.binding.get_derivatives(dx, n))

    def _get_z(self, z, n) -> None:
        self._check("get_event_indicators", self.binding.get_event_indicators(z, n))

    def _get_nominals(self, x, n) -> None:
        self._check("get_nominals", self.binding.get_nominals(x, n))

    def _restart(self) -> None:
        if self.options.solver == "cvode":
            if self._solver is None:
                from fmpy.sundials import CVodeSolver

                self._solver = CVodeSolver(
                    nx=self.nx, nz=self.nz, get_x=self._get_x, set_x=self._set_x, get_dx=self._get_dx,
                    get_z=self._get_z, get_nominals=self._get_nominals, set_time=self._set_time,
                    input=_NoInputs(), startTime=self._t, maxStep=self.options.max_step,
                    relativeTolerance=self.options.rtol, maxNumSteps=self.options.max_steps)
            else:
                self._solver.reset(self._t)
        else:
            self._solver = "scipy"

    # -- the step ---------------------------------------------------------------------------

    def do_step(self, t, h, no_set_prior=None) -> int:  # noqa: ARG002 (the loop's signature)
        """Integrate from ``t`` to ``t + h`` with the inputs held (module docstring); the status
        (3 with the solver's message in the log when it fails)."""
        t0 = float(getattr(t, "value", t))
        t_end = t0 + float(getattr(h, "value", h))
        try:
            self._t = t0
            self._event_iteration()  # the inputs were set at t0
            if self.options.solver == "cvode":
                self._cvode(t_end)
            else:
                self._scipy(t_end)
            self._set_time(t_end)
            status, _ = self.binding.completed_integrator_step()
            return status
        except Exception as e:  # a solver failure or an FMU error status: the step fails
            self.log.append((3, "logStatusError", f"{self.exchange.do_step.__name__} from t = {t0!r}: {e}"))
            return 3

    def _cvode(self, t_end: float) -> None:
        t = self._t
        events_here = 0
        while t < t_end:
            state_event, _, t = self._solver.step(t, t_end)
            self._t = t
            if state_event:
                self.n_events += 1
                events_here += 1
                self._chatter(events_here, t)
                self._set_time(t)
                self._event_iteration()

    def _chatter(self, events_here: int, t: float) -> None:
        if events_here > self.options.max_events:
            raise CosimError(f"more than {self.options.max_events} state events in one communication step "
                             f"(t = {t!r}): the modes chatter; raise max_events or shorten the step")

    def _scipy(self, t_end: float) -> None:
        """``solve_ivp`` from event to event.  An indicator exactly at zero where an integration
        starts (a joint at rest at t = 0, just set slipping) is on its boundary, not across it:
        ``solve_ivp`` would report that crossing at the start again and again.  Such indicators
        sit out a first segment of ``1e-9`` of the rest of the step (the solver's first step
        covers it; the indicator leaves zero by ``dz/dt`` times that), as CVODE's root finding
        does with a root at its initial time."""
        from scipy.integrate import solve_ivp

        nx, nz = self.nx, self.nz
        x = (ctypes.c_double * max(nx, 1))()
        dx = (ctypes.c_double * max(nx, 1))()
        z = (ctypes.c_double * max(nz, 1))()
        nominal = (ctypes.c_double * max(nx, 1))()
        self._get_nominals(nominal, nx)
        atol = self.options.rtol * np.array(nominal[:nx])

        def rhs(t, y):
            self._set_time(t)
            x[:nx] = y
            self._set_x(x, nx)
            self._get_dx(dx, nx)
            return np.array(dx[:nx])

        def indicator(j):
            def event(t, y):
                self._set_time(t)
                x[:nx] = y
                self._set_x(x, nx)
                self._get_z(z, nz)
                return z[j]
            event.terminal = True
            return event

        events = [indicator(j) for j in range(nz)]
        t = self._t
        events_here = 0
        while t < t_end:
            self._get_x(x, nx)
            self._get_z(z, nz)
            active = [events[j] for j in range(nz) if z[j] != 0.0]
            stop = t_end if len(active) == nz else min(t_end, t + 1e-9 * (t_end - t))
            sol = solve_ivp(rhs, (t, stop), np.array(x[:nx]), method=self.options.method, rtol=self.options.rtol,
                            atol=atol, events=active or None, max_step=self.options.max_step)
            if not sol.success:
                raise CosimError(f"solve_ivp ({self.options.method}) failed at t = {sol.t[-1]!r}: {sol.message}")
            t = float(sol.t[-1])
            x[:nx] = sol.y[:, -1]
            self._set_time(t)
            self._set_x(x, nx)
            self._t = t
            if sol.status == 1:  # an event indicator crossed zero
                self.n_events += 1
                events_here += 1
                self._chatter(events_here, t)
                self._event_iteration()
