"""A toy model for the runtime tests: a forced, damped Duffing oscillator.

.. math::

    \\dot x_1 = x_2, \\qquad \\dot x_2 = -k x_1 - c x_2 - \\epsilon x_1^3 + b u,

outputs ``pos = x_1`` and ``force = c x_2 + d u`` (direct feedthrough of ``u`` through ``d``),
local output ``energy = (x_2^2 + k x_1^2) / 2``, initial state ``(x1_0, x2_0)`` from parameters.
The cubic term makes a huge input overflow the state, which exercises the non-finite step path.
"""

from __future__ import annotations

import casadi

from fmu_src.spec import ModelSpec, Variable

PARAMS = (
    Variable("k", 4.0, "N/m", "stiffness per unit mass", lower=0.0, lower_strict=True),
    Variable("c", 0.3, "1/s", "damping", lower=0.0, upper=10.0, variability="tunable"),
    Variable("epsilon", 0.1, "1/(m2.s2)", "cubic stiffness", lower=0.0),
    Variable("b", 1.0, "", "input gain", variability="tunable"),
    Variable("d", 0.5, "", "feedthrough gain of u in force"),
    Variable("x1_0", 1.0, "m", "initial position"),
    Variable("x2_0", 0.0, "m/s", "initial velocity"),
)


def toy_spec(model_identifier: str = "ToyDuffing") -> ModelSpec:
    """The toy model as a :class:`ModelSpec`."""
    t = casadi.SX.sym("t")
    x = casadi.SX.sym("x", 2)
    u = casadi.SX.sym("u", 1)
    p = casadi.SX.sym("p", len(PARAMS))
    k, c, eps, b, d, x10, x20 = (p[i] for i in range(len(PARAMS)))
    xdot = casadi.vertcat(x[1], -k * x[0] - c * x[1] - eps * x[0] ** 3 + b * u[0])
    y = casadi.vertcat(x[0], c * x[1] + d * u[0], 0.5 * (x[1] ** 2 + k * x[0] ** 2))
    names = ["t", "x", "u", "p"]
    return ModelSpec(
        model_identifier=model_identifier,
        description="Forced damped Duffing oscillator (runtime test model)",
        parameters=PARAMS,
        inputs=(Variable("u", 0.0, "m/s2", "forcing"),),
        outputs=(
            Variable("pos", unit="m", description="position x1"),
            Variable("force", unit="m/s2", description="c x2 + d u"),
            Variable("energy", unit="m2/s2", description="(x2^2 + k x1^2) / 2"),
        ),
        states=(
            Variable("x[1]", unit="m", description="position", variability="continuous"),
            Variable("x[2]", unit="m/s", description="velocity", variability="continuous"),
        ),
        ode=casadi.Function("ode", [t, x, u, p], [xdot], names, ["xdot"]),
        output=casadi.Function("output", [t, x, u, p], [y], names, ["y"]),
        initial_state=casadi.Function("x0", [p], [casadi.vertcat(x10, x20)], ["p"], ["x0"]),
        local_outputs=frozenset({"energy"}),
        default_max_internal_step=1e-3,
        max_internal_step_reason="1 ms resolves the 1 rad/s-scale oscillation to RK4 error ~1e-12",
    )
