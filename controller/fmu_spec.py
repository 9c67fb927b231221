"""The four controllers as :class:`fmu_src.spec.ModelSpec` objects, ready for the packager.

Every controller FMU has the same interface:

* inputs ``q[1..n]`` (rad), ``qd[1..n]`` (rad/s), the measured joint state;
* output ``tau[1..n]`` (N.m), direct feedthrough: the runtime computes it
  from ``(t, x, u, p)`` at the communication point, from the inputs just set;
* local observables (``q_d``, ``z1``, ``z2``, and per controller ``y_hat``,
  ``tau_smc``, weight norms);
* parameters from :mod:`controller.parameters` (all ``fixed``: set them
  before initialisation), with lower bounds the runtime enforces;
* states: the adaptive weights (ARNN: ``W_M[k,j,l]``, ``W_C[k,j,l]``,
  ``W_G[k,l]``, ``W_F[k,l]``, then the command filter's ``alpha1_c[i]``,
  ``alpha1_c_dot[i]``, ``chi1[i]``, order in :mod:`controller.arnn`; RBFNN:
  ``W[k,l]``), starting at 0 (the ARNN's node ``l`` at ``W0[l]``, 0 by default).
  Backstepping and PD have no state (a zero-length state vector).

Held-input integration.  Inside ``doStep(t, h)`` the runtime integrates the
weights ``W' = f(t, W, u, p)`` by classic RK4 with ``u = (q, qd)`` held at the
values sampled at ``t`` and ``t`` itself advancing, so ``q_d(t)`` and its
derivatives (known analytically to the controller) are exact inside the step.
That is the sampled-data reading of the continuous law: the controller has no
measurement between communication points, so it evaluates its law on the
zero-order-held sample, exactly as the plant sees the zero-order-held torque;
only information the controller really has (the reference) varies in the step.
"""

from __future__ import annotations

from fmu_src.spec import ModelSpec, Variable

from controller import arnn, backstepping, pd, rbfnn
from controller.errors import DimensionError, ParameterError
from controller.parameters import ParameterSet, table
from controller.symbolic import ControllerFunctions

#: The DefaultExperiment of every controller FMU (s): the paper's scenarios' step and stop time, at
#: which each default closed loop with the plant is stable (the ARNN's limit is about 36 us, the
#: baselines' about 0.9 ms).
DEFAULT_EXPERIMENT = (1e-5, 10.0)
#: Default RK4 sub-step for the weights (s), and why.
MAX_INTERNAL_STEP = 1e-3
MAX_INTERNAL_STEP_REASON = (
    "RK4 sub-step for the adaptive weights. With inputs held the weight ODE is linear in W with "
    "leakage rate eta k ||z2||; RK4 is stable for rate*dt < 2.78, i.e. ||z2|| < 220 rad/s at "
    "dt = 1 ms with the paper's gains, and a communication step of 1 ms or less takes one sub-step."
)

_DESCRIPTIONS = {
    "ARNNController": "ARNN: adaptive robust RBF neural-network backstepping controller "
                      "(Vu Thi Yen 2022, eqs. (33)-(38)), partitioned networks for M, C, G, F.",
    "RBFNNController": "RBFNN baseline (the paper's reference [3]) in the Lewis form: one RBF "
                       "network over a lattice in the scaled positions, tau = W Xi(s) + K_v r + z1 + v.",
    "BacksteppingController": "Model-based backstepping, law (18), with the true plant model "
                              "M, C, G, F.",
    "PDController": "PD baseline tau = L2 z2 + z1 (law (33) without network and robust term).",
    "ARNNServoController": "ARNN with the servo-rate techniques compiled in (command filter, smooth "
                           "projection, saturation with conditional adaptation), each switched by a "
                           "parameter; all off by default, giving the paper's law.",
    "BacksteppingServoController": "Model-based backstepping, law (18), with per-joint torque saturation "
                                   "compiled in (switched by a parameter).",
    "PDServoController": "PD baseline tau = L2 z2 + z1 with per-joint torque saturation compiled in "
                         "(switched by a parameter).",
}


#: Descriptions of the ARNN's command-filter states (controller.techniques.command_filter_rhs).
_STATE_DESCRIPTIONS = {
    "alpha1_c": "Command filter: filtered virtual control alpha1_c (starts at q_d'(0); inert with "
                "command_filter = 0).",
    "alpha1_c_dot": "Command filter: derivative alpha1_c' (starts at q_d''(0); inert with "
                    "command_filter = 0).",
    "chi1": "Command filter: compensation chi1 of the filter error (starts at 0; inert with "
            "command_filter = 0).",
}


def _parameter_variables(params: ParameterSet) -> tuple[Variable, ...]:
    values = params.flat()
    out = []
    for d in table(params.controller):
        for name in d.fmu_names(params.n, params.m):
            out.append(Variable(name, start=values[name], unit=d.unit, description=d.description,
                                lower=d.lower, upper=d.upper, lower_strict=d.lower_strict,
                                variability="fixed", type=d.type))
    return tuple(out)


def _input_variables(n: int) -> tuple[Variable, ...]:
    q = [Variable(f"q[{i}]", start=0.0, unit="rad", variability="continuous",
                  description=f"Measured position of joint {i}.") for i in range(1, n + 1)]
    qd = [Variable(f"qd[{i}]", start=0.0, unit="rad/s", variability="continuous",
                   description=f"Measured velocity of joint {i}.") for i in range(1, n + 1)]
    return tuple(q + qd)


def _spec(functions: ControllerFunctions, params: ParameterSet, arm_name: str | None = None) -> ModelSpec:
    if params.controller != functions.model_identifier or params.n != functions.n or (
            params.m != functions.m):
        raise ParameterError(
            f"parameter set for {params.controller} (n={params.n}, m={params.m}) does not fit "
            f"{functions.model_identifier} (n={functions.n}, m={functions.m}); build it with "
            f"ParameterSet.default({functions.model_identifier!r}, n, m)"
        )
    n = functions.n
    outputs = []
    for s in functions.signals:
        for name in s.fmu_names(n):
            outputs.append(Variable(name, unit=s.unit, description=s.description,
                                    variability="continuous"))
    states = tuple(Variable(name, start=0.0, variability="continuous",
                            description=_STATE_DESCRIPTIONS.get(name.split("[")[0],
                                                                "Adaptive RBF weight (starts at 0, the ARNN's at W0[l])."))
                   for name in functions.states)
    description = _DESCRIPTIONS[functions.model_identifier]
    if arm_name is not None:
        description += f" For {arm_name} ({n} joints)."
    return ModelSpec(
        model_identifier=functions.model_identifier,
        description=description,
        parameters=_parameter_variables(params),
        inputs=_input_variables(n),
        outputs=tuple(outputs),
        states=states,
        ode=functions.ode,
        output=functions.output,
        initial_state=functions.initial_state,
        local_outputs=frozenset(v.name for v in outputs if not v.name.startswith("tau[")),
        default_max_internal_step=MAX_INTERNAL_STEP,
        max_internal_step_reason=MAX_INTERNAL_STEP_REASON,
        default_step=DEFAULT_EXPERIMENT[0],
        default_stop_time=DEFAULT_EXPERIMENT[1],
    )


def _arm_name(arm) -> str | None:
    return None if arm is None else str(getattr(arm, "name", arm))


def _joints(arm, n: int | None) -> int:
    """``n``: given, or the number of joints of ``arm``, or the paper's 3 (a mismatch is refused)."""
    if arm is None:
        return 3 if n is None else n
    if n is not None and n != arm.n:
        raise DimensionError(f"n = {n} joints, but the arm {_arm_name(arm)!r} has {arm.n}; leave n out")
    return arm.n


def arnn_spec(n: int | None = None, m: int = 5, params: ParameterSet | None = None, servo: bool = False,
              arm=None) -> ModelSpec:
    """The ARNN controller FMU ``ARNNController`` for ``n`` joints and ``m`` RBF nodes.

    Parameters
    ----------
    n, m
        Joints and RBF nodes; ``2 m n (n + 1)`` weights (120 for the defaults, 420 for
        ``n = 6``, 560 for ``n = 7``).
    params
        Start values of the parameters (default: the paper's,
        ``ParameterSet.default("ARNNController", n, m)``).
    servo
        ``ARNNServoController`` instead: the servo-rate techniques compiled in
        (:mod:`controller.arnn`).
    arm
        The arm it is built for (a :class:`plant.SerialChain` or a derived model): ``n`` is
        its number of joints and its name goes into the FMU's description.  The law needs no
        model; the arm's data enter through ``params``
        (:func:`controller.robot_tracking.tracking_scenario` designs them).
    """
    n = _joints(arm, n)
    ident = arnn.SERVO_IDENTIFIER if servo else arnn.MODEL_IDENTIFIER
    params = params or ParameterSet.default(ident, n, m)
    return _spec(arnn.arnn_functions(n, m, servo=servo), params, _arm_name(arm))


def arnn_servo_spec() -> ModelSpec:
    """``ARNNServoController`` with the defaults (every technique off): :func:`~controller.fmu_spec.arnn_spec` ``servo=True``."""
    return arnn_spec(servo=True)


def pd_servo_spec() -> ModelSpec:
    """``PDServoController`` with the defaults (saturation off): :func:`~controller.fmu_spec.pd_spec` ``servo=True``."""
    return pd_spec(servo=True)


def backstepping_servo_spec() -> ModelSpec:
    """``BacksteppingServoController`` with the defaults: :func:`~controller.fmu_spec.backstepping_spec` ``servo=True``."""
    return backstepping_spec(servo=True)


def rbfnn_spec(n: int | None = None, m: int = 5, params: ParameterSet | None = None, order: int | None | str = "default",
               arm=None) -> ModelSpec:
    """The RBFNN baseline FMU ``RBFNNController`` (``m`` lattice levels; ``order``: the lattice,
    :func:`controller.rbfnn.rbfnn_functions`: in full up to ``n = 5``, ``n m^n`` weights, truncated
    to two-joint interactions beyond); ``arm`` as for :func:`~controller.fmu_spec.arnn_spec`."""
    n = _joints(arm, n)
    params = params or ParameterSet.default("RBFNNController", n, m)
    return _spec(rbfnn.rbfnn_functions(n, m, order), params, _arm_name(arm))


def backstepping_spec(arm=None, params: ParameterSet | None = None, servo: bool = False) -> ModelSpec:
    """The model-based backstepping FMU ``BacksteppingController`` for ``arm``
    (``servo``: ``BacksteppingServoController``, the saturation compiled in).

    ``arm`` defaults to ``plant.paper_arm()``; a :class:`plant.SerialChain` (``plant.robot("ur5")``)
    or a planar :class:`plant.Manipulator` is derived first.  Its ``M, C, G, F`` functions are
    generated into the FMU.
    """
    functions = backstepping.backstepping_functions(arm, servo=servo)
    params = params or ParameterSet.default(functions.model_identifier, functions.n, 1)
    return _spec(functions, params, _arm_name(arm))


def pd_spec(n: int | None = None, params: ParameterSet | None = None, servo: bool = False, arm=None) -> ModelSpec:
    """The PD baseline FMU ``PDController`` (``servo``: ``PDServoController``, the saturation compiled in);
    ``arm`` as for :func:`~controller.fmu_spec.arnn_spec`."""
    n = _joints(arm, n)
    ident = pd.SERVO_IDENTIFIER if servo else pd.MODEL_IDENTIFIER
    params = params or ParameterSet.default(ident, n, 1)
    return _spec(pd.pd_functions(n, servo=servo), params, _arm_name(arm))


def controller_spec(model_identifier: str, n: int | None = None, params: ParameterSet | None = None,
                    arm=None) -> ModelSpec:
    """The spec of a controller by its model identifier, for ``n`` joints (default 3; ``m = 5`` nodes).

    ``arm`` (a :class:`plant.SerialChain`, a :class:`plant.Manipulator` or a derived model)
    sets ``n`` to its joints and is the model of the backstepping.  Without it,
    ``"BacksteppingController"`` uses the paper's arm, so it needs ``n = 3``.
    """
    servo = model_identifier.endswith("ServoController")
    if model_identifier in ("ARNNController", "ARNNServoController"):
        return arnn_spec(n, params=params, servo=servo, arm=arm)
    if model_identifier == "RBFNNController":
        return rbfnn_spec(n, params=params, arm=arm)
    if model_identifier in ("PDController", "PDServoController"):
        return pd_spec(n, params=params, servo=servo, arm=arm)
    if model_identifier in ("BacksteppingController", "BacksteppingServoController"):
        if arm is not None:
            return backstepping_spec(arm, params=params, servo=servo)
        if n not in (None, 3):
            raise DimensionError(
                f"{model_identifier} with the paper arm has n = 3 joints, not {n}; call "
                "controller_spec(..., arm=...) or backstepping_spec(arm=...) with an arm of the size you need"
            )
        return backstepping_spec(params=params, servo=servo)
    raise ParameterError(
        f"unknown controller {model_identifier!r}: use one of {sorted(_DESCRIPTIONS)}"
    )
