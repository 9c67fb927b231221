"""The scenario runs against trajectories computed by an earlier commit's FMUs.

``data/scenario_reference.npz`` is written by ``make_scenario_reference.py`` (run it to
regenerate; it records the commit it used): the paper's scenario runs (ARNN with and without the
disturbance, RBFNN, backstepping, PD) co-simulated for the full 10 s at the scenario ``h`` by the
FMUs that commit generated, one recorded row in 100 kept.  The FMUs of this tree, in their default
configuration (RK4), must reproduce every kept value to 1e-9 of the signal's largest magnitude:
the runtime's internal evaluation order may change (one function per RK4 step, inputs-only
subexpressions computed once per step, outputs only when read), its results may not.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim.experiments.experiment import build_fmus, identifiers_of, run_cosim
from cosim.experiments.scenarios import SCENARIOS

pytestmark = pytest.mark.slow

DATA = Path(__file__).resolve().parent / "data" / "scenario_reference.npz"
CACHE = Path(__file__).resolve().parents[2] / "build" / "test-fmus"
RTOL = 1e-9


def _reference():
    data = np.load(DATA)
    return data, json.loads(str(data["settings"]))


#: Runs whose controller's law was changed on purpose after the reference commit (the RBFNN
#: baseline now learns: a lattice network over the scaled positions), so they are not compared.
CHANGED_LAW = {"rbfnn_dist": "the RBFNN baseline's law changed (it learns now)"}


def _runs():
    _, settings = _reference()
    return sorted(k for k in settings if k not in CHANGED_LAW)


@pytest.fixture(scope="module")
def scenario_fmus():
    scenarios = [SCENARIOS[name] for name in ("fig4", "fig5", "baselines")]
    return build_fmus([i for i in identifiers_of(scenarios) if i != "RBFNNController"], CACHE)


@pytest.mark.parametrize("key", _runs())
def test_scenario_run_reproduces_the_reference_commit(scenario_fmus, key):
    data, settings = _reference()
    info = settings[key]
    scenario = SCENARIOS[info["scenario"]]
    run = next(r for r in scenario.runs if r.key == key)
    assert (scenario.h, scenario.t_stop, scenario.record_every) == (info["h"], info["t_stop"],
                                                                     info["record_every"])
    res = run_cosim(run, scenario, scenario_fmus, stepper="fast", progress=False)
    assert res.complete
    rows = sorted(set(range(0, len(res), info["keep"])) | {len(res) - 1})
    np.testing.assert_array_equal(res.time[rows], data[f"{key}.time"])
    # the reference's signals, in its order; the record now also holds the plant's inputs, the
    # torques it was applied, which are the controller's recorded outputs (recorded = applied)
    assert [n for n in res.names if n in set(info["signals"])] == info["signals"]
    extra = [n for n in res.names if n not in set(info["signals"])]
    assert extra and all(n.startswith("plant.tau[") for n in extra), extra
    for name in extra:
        np.testing.assert_array_equal(res[name], res["controller." + name.split(".", 1)[1]])
    for name in info["signals"]:
        ref = data[f"{key}.{name}"]
        scale = max(float(np.max(np.abs(ref))), 1e-300)
        err = float(np.max(np.abs(np.asarray(res[name])[rows] - ref)))
        assert err <= RTOL * scale, f"{key} {name}: {err:.3g} > {RTOL:g} * {scale:.3g}"
