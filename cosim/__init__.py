"""cosim: the FMI 2.0 and 3.0 co-simulation master on FMPy, the paper's scenarios, step-size studies.

Every name a program needs is importable from here (``from cosim import CoSimulation``); the
API reference lists them on one page, each with the module that defines it.

================================  ==============================================================
names                             what they are
================================  ==============================================================
``CoSimulation``                  load FMUs, check the connections, ``.run(h, t_stop, scheme=...)``
``ParameterEvent``                a tunable parameter the master sets during a run
``SimulationResult``,             time plus named signals with units, ``.save``/``.load``; why a
``Divergence``                    run stopped
``Connection``,                   declared connections; the plant/controller wiring of ``n``
``connect_vectors``,              joints
``loop_connections``
``ExchangePlan``                  what a run exchanges and records (``CoSimulation.plan``)
``SampledReference``,             the same closed loop without FMUs (monolithic, continuous)
``ContinuousReference``
``ClosedLoop``                    one closed loop as data: plant, controller, parameters, events
``SCENARIOS``, ``Scenario``,      the paper's cases as data
``get_scenario``
``run_scenarios``,                ``arnn-cosim run`` as a function, and what it returns
``ScenarioRuns``
``build_fmus``,                   the FMUs of the registry's models; a loop as a co-simulation
``cosimulation_for``,             or a monolithic reference
``reference_for``
``run_sweep``, ``SweepResult``,   ``arnn-cosim sweep`` as a function: a step-size study, its
``StudyRow``, ``default_loops``,  rows, the default loops, what is varied and how runs are
``Variation``, ``Recording``      recorded and judged
``registry``, ``MODELS``,         the table of the eight models (plant, four controllers, three
``CONTROLLERS``, ``PLANT``,       servo variants)
``Model``
``ArnnCosimError`` and the        every error the project raises derives from
other ``*Error`` classes          ``ArnnCosimError``; a bad value is the one ``ParameterError``
================================  ==============================================================

Importing the package imports none of them (no FMPy, CasADi, NumPy or matplotlib): each is
imported on first use, so ``arnn-cosim --help`` starts fast; ``dir(cosim)`` and editors (through
the ``TYPE_CHECKING`` imports below) see them all.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Public name -> the module that defines it (imported on first use of the name).
_WHERE = {
    "CoSimulation": "cosim.master.cosimulation",
    "ParameterEvent": "cosim.master.events",
    "ExchangePlan": "cosim.master.plan",
    "Connection": "cosim.master.connections",
    "connect_vectors": "cosim.master.connections",
    "SampledReference": "cosim.master.reference",
    "ContinuousReference": "cosim.master.reference",
    "SimulationResult": "cosim.results.result",
    "Divergence": "cosim.results.result",
    "ClosedLoop": "cosim.experiments.closed_loop",
    "loop_connections": "cosim.experiments.closed_loop",
    "SCENARIOS": "cosim.experiments.scenarios",
    "Scenario": "cosim.experiments.scenarios",
    "get_scenario": "cosim.experiments.scenarios",
    "run_scenarios": "cosim.experiments.experiment",
    "ScenarioRuns": "cosim.experiments.experiment",
    "build_fmus": "cosim.experiments.experiment",
    "cosimulation_for": "cosim.experiments.experiment",
    "reference_for": "cosim.experiments.experiment",
    "run_sweep": "cosim.studies.sweep",
    "SweepResult": "cosim.studies.sweep",
    "default_loops": "cosim.studies.sweep",
    "StudyRow": "cosim.studies.row",
    "Variation": "cosim.studies.plan",
    "Recording": "cosim.studies.plan",
    "SweepError": "cosim.studies.plan",
    "MODELS": "cosim.registry",
    "CONTROLLERS": "cosim.registry",
    "PLANT": "cosim.registry",
    "Model": "cosim.registry",
    "ArnnCosimError": "cosim.errors",
    "CosimError": "cosim.errors",
    "ConnectionConfigError": "cosim.errors",
    "FMULoadError": "cosim.errors",
    "FMUCallError": "cosim.errors",
    "OutputError": "cosim.errors",
    "ParameterError": "cosim.errors",
    "ResultFileError": "cosim.errors",
    "ScenarioError": "cosim.errors",
    "FastLoopUnavailable": "cosim.master.fastloop.errors",
}
#: Public submodules (``cosim.registry``: the models' table).
_MODULES = {"registry": "cosim.registry"}

__all__ = sorted([*_WHERE, *_MODULES])

if TYPE_CHECKING:  # what editors and type checkers see; at run time the names come from __getattr__
    from cosim import registry
    from cosim.errors import (
        ArnnCosimError, ConnectionConfigError, CosimError, FMUCallError, FMULoadError, OutputError, ParameterError,
        ResultFileError, ScenarioError,
    )
    from cosim.experiments.closed_loop import ClosedLoop, loop_connections
    from cosim.experiments.experiment import (
        ScenarioRuns, build_fmus, cosimulation_for, reference_for, run_scenarios,
    )
    from cosim.experiments.scenarios import SCENARIOS, Scenario, get_scenario
    from cosim.master.connections import Connection, connect_vectors
    from cosim.master.cosimulation import CoSimulation
    from cosim.master.events import ParameterEvent
    from cosim.master.fastloop.errors import FastLoopUnavailable
    from cosim.master.plan import ExchangePlan
    from cosim.master.reference import ContinuousReference, SampledReference
    from cosim.registry import CONTROLLERS, MODELS, PLANT, Model
    from cosim.results.result import Divergence, SimulationResult
    from cosim.studies.plan import Recording, SweepError, Variation
    from cosim.studies.row import StudyRow
    from cosim.studies.sweep import SweepResult, default_loops, run_sweep


def __getattr__(name: str):
    """A public name, imported from its module on first use (and kept here after)."""
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(_MODULES[name])
    else:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
