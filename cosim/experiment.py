"""Glue between the scenarios (data) and the machinery: specs, FMUs, co-simulations, references.

:func:`model_spec` builds (once per process) the :class:`fmu_src.spec.ModelSpec`
of the plant or a controller; :func:`build_fmus` turns specs into FMU files
with ``fmu_src.build_fmu`` (cached by spec hash, so a second call is cheap);
:func:`cosimulation_for` wires a :class:`~cosim.scenarios.Run` into a
:class:`~cosim.master.CoSimulation`; :func:`reference_for` gives the same loop
as a :class:`~cosim.reference.SampledReference`.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Iterable, Mapping
from pathlib import Path

from cosim.errors import ScenarioError
from cosim.master import CoSimulation
from cosim.reference import ContinuousReference, SampledReference
from cosim.result import SimulationResult
from cosim.scenarios import CONTROLLERS, PLANT, Run, Scenario, loop_connections, record_names

#: Where the FMUs are built by default (relative to the working directory).
FMU_DIR = Path("build") / "fmus"


@functools.lru_cache(maxsize=None)
def model_spec(identifier: str):
    """The ModelSpec of ``identifier`` (``"ManipulatorPlant"`` or a controller of :data:`CONTROLLERS`)."""
    if identifier == PLANT[0]:
        module, fn = PLANT[1], PLANT[2]
    elif identifier in CONTROLLERS:
        module, fn = CONTROLLERS[identifier]
    else:
        raise ScenarioError(f"unknown model {identifier!r}; known: {[PLANT[0], *CONTROLLERS]}")
    return getattr(importlib.import_module(module), fn)()


def specs_for(run: Run) -> dict[str, object]:
    """``{"plant": plant spec, "controller": controller spec}`` of ``run``."""
    return {"plant": model_spec(PLANT[0]), "controller": model_spec(run.controller)}


def build_fmus(identifiers: Iterable[str], out_dir: str | Path = FMU_DIR) -> dict[str, Path]:
    """Build (or reuse, by spec hash) the FMUs of ``identifiers`` into ``out_dir``."""
    from fmu_src import build_fmu

    out_dir = Path(out_dir)
    return {ident: Path(build_fmu(model_spec(ident), out_dir)) for ident in dict.fromkeys(identifiers)}


def identifiers_of(scenarios: Iterable[Scenario]) -> list[str]:
    """The plant and every controller the scenarios use, each once."""
    ids = [PLANT[0]]
    for sc in scenarios:
        ids += [r.controller for r in sc.runs]
    return list(dict.fromkeys(ids))


def cosimulation_for(run: Run, fmus: Mapping[str, Path], debug_logging: bool = False,
                     loop: str = "auto") -> CoSimulation:
    """The co-simulation of ``run``: instances ``plant`` and ``controller``, the loop connections, the run's parameters."""
    return CoSimulation(
        {"plant": fmus[PLANT[0]], "controller": fmus[run.controller]},
        loop_connections(),
        run.parameters(),
        debug_logging=debug_logging,
        loop=loop,
    )


def record_for(sim_or_specs, n: int = 3) -> list[str]:
    """The scenario record list, restricted to variables the controller has (PD has no y_hat)."""
    if isinstance(sim_or_specs, CoSimulation):
        have = {f"{inst}.{v}" for inst in sim_or_specs.files for v in sim_or_specs.variables(inst)}
    else:
        have = {f"{inst}.{v.name}" for inst, s in sim_or_specs.items()
                for v in (*s.outputs, *s.states, *s.inputs)}
    return [r for r in record_names(n) if r in have]


def run_cosim(
    run: Run,
    scenario: Scenario,
    fmus: Mapping[str, Path],
    h: float | None = None,
    t_stop: float | None = None,
    scheme: str = "gauss-seidel",
    progress: bool | None = None,
    loop: str = "auto",
) -> SimulationResult:
    """Co-simulate ``run`` with the scenario's settings (``h``/``t_stop`` override them)."""
    with cosimulation_for(run, fmus, loop=loop) as sim:
        res = sim.run(
            h=h or scenario.h, t_stop=t_stop or scenario.t_stop, scheme=scheme,
            record=record_for(sim, scenario.n_joints), record_every=scenario.record_every,
            bound=scenario.bound, progress=progress,
        )
    res.metadata.update({"run": run.key, "label": run.label, "scenario": scenario.name})
    return res


def reference_for(run: Run, jit: bool = True, extra_parameters: Mapping[str, Mapping[str, float]] | None = None,
                  chunk: int = 2000) -> SampledReference:
    """The monolithic sampled reference of ``run``."""
    params = run.parameters()
    for inst, values in (extra_parameters or {}).items():
        params.setdefault(inst, {}).update(values)
    return SampledReference(specs_for(run), loop_connections(), params, jit=jit, chunk=chunk)


def continuous_reference_for(run: Run, extra_parameters: Mapping[str, Mapping[str, float]] | None = None
                             ) -> ContinuousReference:
    """The continuous-time reference of ``run`` (set ``boundary_layer`` there, see :mod:`cosim.reference`)."""
    params = run.parameters()
    for inst, values in (extra_parameters or {}).items():
        params.setdefault(inst, {}).update(values)
    return ContinuousReference(specs_for(run), loop_connections(), params)
