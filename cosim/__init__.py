"""cosim: the FMPy co-simulation master, the paper's scenarios, references, metrics, plots.

Public API
----------
``CoSimulation(fmus, connections, parameters)``
    Load FMI 2.0 Co-Simulation FMUs, check the connections, ``.run(h, t_stop, scheme=...)``
    (:mod:`cosim.master.cosimulation`).
``SimulationResult``
    Time plus named signals with units; ``.save(folder, stem)`` / ``.load`` (:mod:`cosim.results.result`).
``Connection``, ``connect_vectors``
    Declared connections (:mod:`cosim.master.connections`).
``SampledReference``, ``ContinuousReference``
    The same loop without co-simulation (:mod:`cosim.master.reference`).
``SCENARIOS``, ``get_scenario``
    The paper's cases as data (:mod:`cosim.experiments.scenarios`); :mod:`cosim.experiments.experiment` wires them up.

Importing the package imports nothing heavy (no FMPy, CasADi or matplotlib).
"""

from __future__ import annotations

__all__ = [
    "CoSimulation",
    "Connection",
    "ContinuousReference",
    "SCENARIOS",
    "SampledReference",
    "SimulationResult",
    "connect_vectors",
    "get_scenario",
]

_WHERE = {
    "CoSimulation": "cosim.master.cosimulation",
    "Connection": "cosim.master.connections",
    "connect_vectors": "cosim.master.connections",
    "SimulationResult": "cosim.results.result",
    "SampledReference": "cosim.master.reference",
    "ContinuousReference": "cosim.master.reference",
    "SCENARIOS": "cosim.experiments.scenarios",
    "get_scenario": "cosim.experiments.scenarios",
}


def __getattr__(name: str):
    """Import the public names lazily, so ``import cosim`` (and ``arnn-cosim --help``) stays light."""
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")
