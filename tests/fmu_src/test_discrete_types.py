"""Discrete choices are FMI discrete types in every FMU of both versions, and a hostile reset
sequence passes on every FMU.

* ``integrator`` is an Enumeration (``rk4`` = 0, ``euler`` = 1) and the servo techniques' switches
  (``command_filter``, ``projection``, ``saturation``) are Booleans; no parameter that only takes
  a few values is a Real (a tool then offers the values, not a slider).
* The sequence an FMU test harness runs on reset: every parameter perturbed within its accepted
  values (a Real moved by 1 %, a Boolean flipped, an Enumeration to its next item), initialise,
  step, reset; the FMU accepts every value, the reset restores every start value, and a run after
  it equals a run of a fresh instance bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

import fmpy
from fmi3_harness import built, unzipped
from harness import OK, Instance

#: Every model of the registry: the plant, the four controllers and the three servo variants.
MODELS = ("ManipulatorPlant", "ARNNController", "RBFNNController", "BacksteppingController", "PDController",
          "ARNNServoController", "BacksteppingServoController", "PDServoController")
SWITCHES = ("command_filter", "projection", "saturation")


def test_every_model_of_the_registry_is_covered():
    from cosim.registry import MODELS as REGISTRY

    assert set(MODELS) == set(REGISTRY)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", MODELS)
def test_no_discrete_choice_is_a_real(tmp_path_factory, identifier, version):
    md = fmpy.read_model_description(str(built(tmp_path_factory, identifier, version)))
    by_name = {v.name: v for v in md.modelVariables}
    integrator = by_name["integrator"]
    assert integrator.type == "Enumeration" and integrator.causality == "parameter"
    assert [(i.name, int(i.value)) for i in integrator.declaredType.items] == [("rk4", 0), ("euler", 1)]
    for name in SWITCHES:
        if name in by_name:
            assert by_name[name].type == "Boolean", name
    # a Real parameter with a range of [0, 1] that only takes 0 and 1 would be a switch in disguise
    for v in md.modelVariables:
        if v.causality == "parameter" and v.type in ("Real", "Float64") and v.min in ("0.0", "0") \
                and v.max in ("1.0", "1"):
            assert "Switch" not in (v.description or ""), v.name


def _perturbed(inst: Instance, md) -> dict:
    """Every parameter moved within its accepted values (module docstring)."""
    out = {}
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        for name, e in ((n, e) for n, e in inst._elements.items() if e.vr == v.valueReference and e.offset >= 0):
            if e.type == "Boolean":
                out[name] = 0.0 if e.start else 1.0
            elif e.type == "Enumeration":
                items = sorted(int(i.value) for i in v.declaredType.items)
                out[name] = float(items[(items.index(int(e.start)) + 1) % len(items)])
            else:  # 1 % up (down at an upper bound), a zero moved to 1e-3
                hi = float(v.max) if v.max not in (None, "") else np.inf
                x = e.start * 1.01 if e.start != 0 else 1e-3
                out[name] = x if x <= hi else e.start * 0.99
    return out


def _run(inst: Instance, h: float, n: int, names: list[str]) -> np.ndarray:
    rows = []
    for k in range(n):
        assert inst.step(k * h, h) == OK, inst.last_error()
        rows.append(inst.get(*names))
    return np.array(rows)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", MODELS)
def test_reset_after_every_parameter_perturbed(tmp_path_factory, identifier, version):
    fmu = built(tmp_path_factory, identifier, version)
    where = unzipped(tmp_path_factory, fmu)
    md = fmpy.read_model_description(str(fmu))
    h = 1e-4
    a = Instance(where, version, "cs", name="perturbed")
    observed = [n for n, e in a._elements.items() if e.offset >= 0 and e.type == "Real"
                and any(v.valueReference == e.vr and v.causality in ("output", "local") for v in md.modelVariables)]
    params = [n for n, e in a._elements.items() if e.offset >= 0
              and any(v.valueReference == e.vr and v.causality == "parameter" for v in md.modelVariables)]
    perturbed = _perturbed(a, md)
    assert a.set_status(perturbed) == OK, a.last_error()
    a.initialize()
    assert np.array_equal(a.get(*perturbed), np.array(list(perturbed.values())))
    _run(a, h, 5, observed)
    assert a.terminate() == OK and a.reset() == OK, a.last_error()
    a.initialize()
    expected_starts = np.array([a.element(n).start for n in params])
    assert np.array_equal(a.get(*params), expected_starts)
    after_reset = _run(a, h, 20, observed)
    fresh = Instance(where, version, "cs", name="fresh")
    fresh.initialize()
    assert np.array_equal(after_reset, _run(fresh, h, 20, observed))
    a.free()
    fresh.free()


@pytest.mark.parametrize("version", [2, 3])
def test_discrete_values_outside_their_choices_are_refused(tmp_path_factory, version):
    """An Enumeration value that is no item is refused with the items named; a Boolean takes any
    fmi*Boolean (true or false): there is no third value to refuse."""
    where = unzipped(tmp_path_factory, built(tmp_path_factory, "ARNNServoController", version))
    s = Instance(where, version, "cs")
    assert s.set_status({"integrator": 2}) != OK
    assert "integrator" in s.last_error() and "rk4 (0) or euler (1)" in s.last_error()
    s.reset()
    assert s.set_status({"projection": 1.0, "integrator": 1}) == OK
    s.initialize()
    assert s.get("projection", "integrator").tolist() == [1.0, 1.0]
    s.free()


@pytest.mark.parametrize("version", [2, 3])
def test_the_master_takes_discrete_values_by_name(tmp_path_factory, version):
    """controller.integrator=euler and arnn-servo.projection=false through the parameter vocabulary
    and the master: the FMU has the values, the run completes."""
    from cosim.experiments.experiment import model_spec
    from cosim.experiments.parameters import Catalogue, parse_all
    from cosim.master.connections import connect_vectors
    from cosim.master.cosimulation import CoSimulation

    cat = Catalogue.of_spec(model_spec("ARNNServoController"))
    values = {}
    for a in parse_all(["controller.integrator=euler", "arnn-servo.projection=false", "controller.saturation=true"]):
        values.update(cat.expand(a))
    assert values == {"integrator": 1, "projection": False, "saturation": True}
    fmus = {"plant": built(tmp_path_factory, "ManipulatorPlant", version),
            "controller": built(tmp_path_factory, "ARNNServoController", version)}
    conns = connect_vectors("plant", "controller", ("q", "qd"), 3) + connect_vectors("controller", "plant", ("tau",), 3)
    with CoSimulation(fmus, conns, {"controller": values}) as sim:
        result = sim.run(h=1e-5, t_stop=1e-3, record=["plant.q[1]"])
    assert result.divergence is None
    # the model description an importer reads declares the same items the vocabulary took
    integrator = next(v for v in sim.descriptions["controller"].modelVariables if v.name == "integrator")
    assert integrator.type == "Enumeration"
    assert [(i.name, int(i.value)) for i in integrator.declaredType.items] == [("rk4", 0), ("euler", 1)]
