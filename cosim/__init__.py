"""cosim: the FMPy co-simulation master, the paper's scenarios, references, metrics, plots.

Public API
----------
``CoSimulation(fmus, connections, parameters)``
    Load FMI 2.0 Co-Simulation FMUs, check the connections, ``.run(h, t_stop, scheme=...)``
    (:mod:`cosim.master`).
``SimulationResult``
    Time plus named signals with units; ``.save(folder, stem)`` / ``.load`` (:mod:`cosim.result`).
``Connection``, ``connect_vectors``
    Declared connections (:mod:`cosim.connections`).
``SampledReference``, ``ContinuousReference``
    The same loop without co-simulation (:mod:`cosim.reference`).
``SCENARIOS``, ``get_scenario``
    The paper's cases as data (:mod:`cosim.scenarios`); :mod:`cosim.experiment` wires them up.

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
    "CoSimulation": "cosim.master",
    "Connection": "cosim.connections",
    "connect_vectors": "cosim.connections",
    "SimulationResult": "cosim.result",
    "SampledReference": "cosim.reference",
    "ContinuousReference": "cosim.reference",
    "SCENARIOS": "cosim.scenarios",
    "get_scenario": "cosim.scenarios",
}


def __getattr__(name: str):
    """Import the public names lazily, so ``import cosim`` (and ``arnn-cosim --help``) stays light."""
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")
