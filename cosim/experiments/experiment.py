"""Glue between the scenarios (data) and the machinery: specs, FMUs, co-simulations, references.

:func:`model_spec` builds (once per process) the :class:`fmu_src.spec.ModelSpec`
of the plant or a controller; :func:`build_fmus` turns specs into FMU files
with ``fmu_src.build_fmu`` (cached by spec hash, so a second call is cheap);
:func:`cosimulation_for` wires a :class:`~cosim.experiments.scenarios.Run` into a
:class:`~cosim.master.cosimulation.CoSimulation`; :func:`reference_for` gives the same loop
as a :class:`~cosim.master.reference.SampledReference`; :func:`run_scenarios` is
``arnn-cosim run`` as a function (results, metric table, figures).
"""

from __future__ import annotations

import dataclasses

import functools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from cosim.master.cosimulation import CoSimulation
from cosim.master.reference import ContinuousReference, SampledReference
from cosim.results.result import SimulationResult
from cosim import registry
from cosim.experiments.scenarios import Run, Scenario, loop_connections, record_names

#: Where the FMUs are built by default (relative to the working directory).
FMU_DIR = Path("build") / "fmus"


@functools.lru_cache(maxsize=None)
def model_spec(identifier: str):
    """The ModelSpec of the model ``identifier`` of :mod:`cosim.registry`, built once per process."""
    return registry.model(identifier).spec()


def specs_for(run: Run) -> dict[str, object]:
    """``{"plant": plant spec, "controller": controller spec}`` of ``run``."""
    return {"plant": model_spec(registry.PLANT.identifier), "controller": model_spec(run.controller)}


def build_fmus(identifiers: Iterable[str], out_dir: str | Path = FMU_DIR) -> dict[str, Path]:
    """Build (or reuse, by spec hash) the FMUs of ``identifiers`` into ``out_dir``."""
    from fmu_src import build_fmu

    out_dir = Path(out_dir)
    return {ident: Path(build_fmu(model_spec(ident), out_dir)) for ident in dict.fromkeys(identifiers)}


def identifiers_of(scenarios: Iterable[Scenario]) -> list[str]:
    """The plant and every controller the scenarios use, each once."""
    ids = [registry.PLANT.identifier]
    for sc in scenarios:
        ids += [r.controller for r in sc.runs]
    return list(dict.fromkeys(ids))


def cosimulation_for(run: Run, fmus: Mapping[str, Path], debug_logging: bool = False,
                     loop: str = "auto") -> CoSimulation:
    """The co-simulation of ``run``: instances ``plant`` and ``controller``, the loop connections, the run's parameters."""
    return CoSimulation(
        {"plant": fmus[registry.PLANT.identifier], "controller": fmus[run.controller]},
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
    """The continuous-time reference of ``run`` (set ``boundary_layer`` there, see :mod:`cosim.master.reference`)."""
    params = run.parameters()
    for inst, values in (extra_parameters or {}).items():
        params.setdefault(inst, {}).update(values)
    return ContinuousReference(specs_for(run), loop_connections(), params)


@dataclass
class ScenarioRuns:
    """What :func:`run_scenarios` produced: each run's result, once, and the per-scenario metrics.

    Attributes
    ----------
    scenarios
        The scenarios, in the order they were asked for.
    results
        Run key -> :class:`~cosim.results.result.SimulationResult` (a run shared by two
        scenarios is simulated once).
    interrupted
        Whether Ctrl-C stopped the campaign (the run in progress is kept).
    files
        What was written: ``"metrics.txt"``, ``"metrics.json"``, ``"figures"`` (list), runs.
    """

    scenarios: list[Scenario]
    results: dict[str, SimulationResult] = field(default_factory=dict)
    interrupted: bool = False
    files: dict[str, object] = field(default_factory=dict)

    @property
    def diverged(self) -> list[str]:
        """Keys of the runs that diverged."""
        return [k for k, r in self.results.items() if r.diverged]

    @property
    def status(self) -> int:
        """0: every run complete; 1: a run diverged; 130: interrupted (the command's exit status)."""
        return 130 if self.interrupted else (1 if self.diverged else 0)

    def metrics(self) -> dict[str, list]:
        """Scenario name -> :class:`~cosim.experiments.metrics.JointMetrics` rows of its runs."""
        from cosim.experiments.metrics import run_metrics

        out = {}
        for sc in self.scenarios:
            rows = []
            for run in sc.runs:
                if run.key in self.results:
                    rows += run_metrics(self.results[run.key], run.label, sc.n_joints, sc.transient)
            if rows:
                out[sc.name] = rows
        return out

    def table(self) -> str:
        """The metric tables as text, one block per scenario."""
        from cosim.experiments.metrics import format_table

        by = {sc.name: sc for sc in self.scenarios}
        lines = []
        for name, rows in self.metrics().items():
            sc = by[name]
            lines += [f"== {sc.name}: {sc.title} (transient T_tr = {sc.transient:g} s) ==", format_table(rows), ""]
        return "\n".join(lines)


def _fit_transient(sc: Scenario, t_stop: float | None, log) -> Scenario:
    """``sc`` with its metric window kept inside a shortened run.

    The "after the transient" metrics use ``t >= T_tr``; a run stopped at or
    before ``2 T_tr`` would leave that window empty or a single sample, so the
    window then starts at ``t_stop / 2`` instead, and the table says so.
    """
    if t_stop is None or t_stop >= 2 * sc.transient:
        return sc
    log(f"note: t_stop = {t_stop:g} s is short for {sc.name}'s transient of {sc.transient:g} s; "
        f"metrics after the transient use t >= {t_stop / 2:g} s", flush=True)
    return replace(sc, transient=t_stop / 2)


def run_scenarios(
    names: Iterable[str] | None = None,
    out: str | Path | None = "results",
    fmu_dir: str | Path = FMU_DIR,
    h: float | None = None,
    t_stop: float | None = None,
    scheme: str = "gauss-seidel",
    loop: str = "auto",
    figures: bool = True,
    progress: bool | None = None,
    log=print,
) -> ScenarioRuns:
    """``arnn-cosim run`` as a function: build the FMUs, run the scenarios, write results, table, figures.

    Parameters
    ----------
    names
        Scenario names (default: all of :data:`cosim.experiments.scenarios.SCENARIOS`).
    out
        Results folder (``runs/``, ``metrics.txt``, ``metrics.json``, ``figures/``);
        ``None`` writes nothing.
    fmu_dir
        Where the FMUs are built and cached.
    h, t_stop
        Override the scenarios' communication step and stop time.
    scheme, loop
        As for :meth:`cosim.master.cosimulation.CoSimulation.run` and :class:`~cosim.master.cosimulation.CoSimulation`.
    figures
        Write the PNG figures (into ``out/figures``).
    progress
        Progress bars (``None``: on runs longer than about two seconds).
    log
        Where progress lines go (``print``; pass ``lambda *a, **k: None`` for silence).
    """
    import json
    import time

    from cosim.results.atomic import atomic_write_text
    from cosim.experiments.metrics import metrics_json
    from cosim.experiments.scenarios import SCENARIOS, get_scenario

    scenarios = [_fit_transient(get_scenario(n), t_stop, log) for n in (names or list(SCENARIOS))]
    campaign = ScenarioRuns(scenarios)
    out = None if out is None else Path(out)
    t_build = time.perf_counter()
    log(f"building the FMUs (cached by spec hash) into {fmu_dir}/ ...", flush=True)
    fmus = build_fmus(identifiers_of(scenarios), fmu_dir)
    log(f"  {', '.join(p.name for p in fmus.values())} ready in {time.perf_counter() - t_build:.1f} s", flush=True)
    for sc in scenarios:
        for run in sc.runs:
            if run.key in campaign.results or campaign.interrupted:
                continue
            h_run, t_run = h or sc.h, t_stop or sc.t_stop
            log(f"run {run.key}: {run.label} against the plant, h = {h_run:g} s, t_stop = {t_run:g} s, "
                f"{scheme} ...", flush=True)
            res = run_cosim(run, sc, fmus, h=h_run, t_stop=t_run, scheme=scheme, progress=progress, loop=loop)
            if out is not None:
                campaign.files[f"runs/{run.key}"] = res.save(out / "runs", run.key)
            campaign.results[run.key] = res
            wall = res.metadata["wall_time_s"]
            if res.diverged:
                log(f"  DIVERGED: {res.divergence.describe()}", flush=True)
            elif res.interrupted:
                log(f"  interrupted at t = {res.time[-1]:.6g} s; partial result saved", flush=True)
                campaign.interrupted = True
            else:
                log(f"  done in {wall:.1f} s ({wall / res.metadata['n_steps'] * 1e6:.1f} us per step, "
                    f"{res.metadata['loop']} loop)", flush=True)
    if out is not None:
        by_name = {sc.name: sc for sc in scenarios}
        table = [{"scenario": name, "title": by_name[name].title, "transient": by_name[name].transient,
                  "rows": metrics_json(rows)} for name, rows in campaign.metrics().items()]
        campaign.files["metrics.txt"] = atomic_write_text(out / "metrics.txt", campaign.table() + "\n")
        campaign.files["metrics.json"] = atomic_write_text(out / "metrics.json", json.dumps(table, indent=2) + "\n")
        if figures:
            from cosim.experiments.plots import scenario_figures

            written = []
            for sc in scenarios:
                rs = {run.label: campaign.results[run.key] for run in sc.runs if run.key in campaign.results}
                if rs:
                    written += scenario_figures(rs, sc.name, sc.title, sc.n_joints, out / "figures",
                                                t_max=t_stop or sc.t_stop)
            campaign.files["figures"] = written
    return campaign
