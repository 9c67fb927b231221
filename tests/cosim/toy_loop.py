"""A tiny closed loop as ModelSpecs (no trigonometry): a mass with friction and a PD controller.

Plant ``ToyMass``: ``x = (q, qd)``, ``u = tau``, ``qdd = (tau - c qd) / m``,
outputs ``q``, ``qd`` (no feedthrough) and the local ``qdd`` (feedthrough).
Controller ``ToyPD``: no state... except an integrator state ``s' = q_ref - q``
so that both FMUs have a state to integrate; ``tau = kp (q_ref - q) - kd qd + ki s``
(direct feedthrough).  Used to test the master independently of the paper's models.

Imported as ``tests.cosim.toy_loop`` everywhere (one module, one name).
"""

from __future__ import annotations

import casadi

from fmu_src.spec import ModelSpec, Variable


def toy_plant(model_identifier: str = "ToyMass") -> ModelSpec:
    t, x, u = casadi.SX.sym("t"), casadi.SX.sym("x", 2), casadi.SX.sym("u", 1)
    p = casadi.SX.sym("p", 4)  # m, c, q0, qd0
    qdd = (u[0] - p[1] * x[1]) / p[0]
    ode = casadi.Function(f"{model_identifier}_ode", [t, x, u, p], [casadi.vertcat(x[1], qdd)], ["t", "x", "u", "p"], ["xdot"])
    out = casadi.Function(f"{model_identifier}_output", [t, x, u, p], [casadi.vertcat(x[0], x[1], qdd)], ["t", "x", "u", "p"], ["y"])
    x0 = casadi.Function(f"{model_identifier}_initial_state", [p], [casadi.vertcat(p[2], p[3])], ["p"], ["x0"])
    return ModelSpec(
        model_identifier=model_identifier, description="toy mass with viscous friction",
        parameters=(Variable("m", 2.0, "kg", "mass", lower=0.0, lower_strict=True),
                    Variable("c", 0.5, "N.s/m", "viscous friction"),
                    Variable("q0", 1.0, "m", "initial position"),
                    Variable("qd0", 0.0, "m/s", "initial velocity")),
        inputs=(Variable("tau[1]", 0.0, "N", "force", variability="continuous"),),
        outputs=(Variable("q[1]", unit="m", description="position", variability="continuous"),
                 Variable("qd[1]", unit="m/s", description="velocity", variability="continuous"),
                 Variable("qdd[1]", unit="m/s2", description="acceleration", variability="continuous")),
        states=(Variable("x[1]", unit="m", variability="continuous"), Variable("x[2]", unit="m/s", variability="continuous")),
        ode=ode, output=out, initial_state=x0, local_outputs=frozenset({"qdd[1]"}),
        default_max_internal_step=1e-3,
    )


def toy_controller(model_identifier: str = "ToyPID") -> ModelSpec:
    t, x, u = casadi.SX.sym("t"), casadi.SX.sym("x", 1), casadi.SX.sym("u", 2)
    p = casadi.SX.sym("p", 4)  # kp, kd, ki, q_ref
    e = p[3] - u[0]
    tau = p[0] * e - p[1] * u[1] + p[2] * x[0]
    ode = casadi.Function(f"{model_identifier}_ode", [t, x, u, p], [e], ["t", "x", "u", "p"], ["xdot"])
    out = casadi.Function(f"{model_identifier}_output", [t, x, u, p], [casadi.vertcat(tau, e)], ["t", "x", "u", "p"], ["y"])
    x0 = casadi.Function(f"{model_identifier}_initial_state", [p], [casadi.DM.zeros(1)], ["p"], ["x0"])
    return ModelSpec(
        model_identifier=model_identifier, description="toy PID position controller",
        parameters=(Variable("kp", 40.0, "N/m", "proportional gain"), Variable("kd", 6.0, "N.s/m", "derivative gain"),
                    Variable("ki", 5.0, "N/(m.s)", "integral gain"), Variable("q_ref", 0.0, "m", "set point")),
        inputs=(Variable("q[1]", 0.0, "m", "measured position", variability="continuous"),
                Variable("qd[1]", 0.0, "m/s", "measured velocity", variability="continuous")),
        outputs=(Variable("tau[1]", unit="N", description="force command", variability="continuous"),
                 Variable("z1[1]", unit="m", description="error q_ref - q", variability="continuous")),
        states=(Variable("x[1]", unit="m.s", variability="continuous"),),
        ode=ode, output=out, initial_state=x0, local_outputs=frozenset({"z1[1]"}),
        default_max_internal_step=1e-3,
    )


CONNECTIONS = ["plant.q[1] -> controller.q[1]", "plant.qd[1] -> controller.qd[1]", "controller.tau[1] -> plant.tau[1]"]
