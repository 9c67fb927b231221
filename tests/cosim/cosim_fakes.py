"""Fake FMU model descriptions (FMPy's own data model, no binaries) for connection checks."""

from __future__ import annotations

from fmpy.model_description import ModelDescription, ScalarVariable, Unknown


def description(variables, feedthrough=None):
    """``variables``: (name, causality, type, unit); ``feedthrough``: output -> inputs it depends on."""
    md = ModelDescription()
    md.fmiVersion = "2.0"
    for vr, (name, causality, typ, unit) in enumerate(variables):
        v = ScalarVariable(name=name, valueReference=vr, type=typ, causality=causality,
                           variability="continuous" if causality != "parameter" else "fixed")
        v.unit = unit
        md.modelVariables.append(v)
    by = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        if v.causality == "output":
            deps = None if feedthrough is None else [by[d] for d in feedthrough.get(v.name, [])]
            md.outputs.append(Unknown(index=md.modelVariables.index(v) + 1, variable=v, dependencies=deps))
    return md


def plant_and_controller(n: int = 2):
    """A plant (tau -> q, qd, no feedthrough) and a controller (q, qd -> tau, feedthrough)."""
    plant = description(
        [(f"tau[{i}]", "input", "Real", "N.m") for i in range(1, n + 1)]
        + [(f"q[{i}]", "output", "Real", "rad") for i in range(1, n + 1)]
        + [(f"qd[{i}]", "output", "Real", "rad/s") for i in range(1, n + 1)]
        + [("m", "parameter", "Real", "kg"), ("energy", "local", "Real", "J"), ("mode", "output", "Integer", "")],
        feedthrough={},
    )
    controller = description(
        [(f"q[{i}]", "input", "Real", "rad") for i in range(1, n + 1)]
        + [(f"qd[{i}]", "input", "Real", "rad/s") for i in range(1, n + 1)]
        + [(f"tau[{i}]", "output", "Real", "N.m") for i in range(1, n + 1)]
        + [("L1", "parameter", "Real", "1/s")],
        feedthrough={f"tau[{i}]": [f"q[{j}]" for j in range(1, n + 1)] for i in range(1, n + 1)},
    )
    return {"plant": plant, "controller": controller}
