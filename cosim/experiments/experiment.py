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

import contextlib
import dataclasses
import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from cosim.master.cosimulation import CoSimulation
from cosim.master.reference import ContinuousReference, SampledReference
from cosim.results.result import SimulationResult
from cosim import registry
from cosim.errors import ScenarioError
from cosim.experiments.experiment_file import Experiment
from cosim.experiments.parameters import merged, resolve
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
                     loop: str = "auto",
                     extra_parameters: Mapping[str, Mapping[str, float]] | None = None) -> CoSimulation:
    """The co-simulation of ``run``: instances ``plant`` and ``controller``, the loop connections,
    the run's parameters with ``extra_parameters`` (``{"plant": {...}, "controller": {...}}``) on top."""
    return CoSimulation(
        {"plant": fmus[registry.PLANT.identifier], "controller": fmus[run.controller]},
        loop_connections(),
        merged(run.parameters(), extra_parameters or {}),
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
    extra_parameters: Mapping[str, Mapping[str, float]] | None = None,
) -> SimulationResult:
    """Co-simulate ``run`` with the scenario's settings (``h``/``t_stop``, when given, override them)."""
    from cosim.master.cosimulation import ParameterEvent

    t_run = scenario.t_stop if t_stop is None else t_stop
    events = [ParameterEvent(*e) for e in run.events if e[0] <= t_run]  # a shortened run stops before some
    h_run = run_step(run, scenario, h)
    every = max(1, round(scenario.record_every * scenario.h / h_run))  # the scenario's recording interval
    with cosimulation_for(run, fmus, loop=loop, extra_parameters=extra_parameters) as sim:
        res = sim.run(
            h=h_run, t_stop=t_run, scheme=scheme,
            record=record_for(sim, scenario.n_joints), record_every=every,
            bound=scenario.bound, progress=progress, stats_from=scenario.transient, events=events,
        )
    res.metadata.update({"run": run.key, "label": run.label, "scenario": scenario.name})
    return res


def run_step(run: Run, scenario: Scenario, h: float | None = None) -> float:
    """The communication step of ``run``: its own, else ``h`` (the command line's), else the scenario's."""
    if run.h is not None:
        return run.h
    return scenario.h if h is None else h


def reference_for(run: Run, jit: bool = True, extra_parameters: Mapping[str, Mapping[str, float]] | None = None,
                  chunk: int = 2000) -> SampledReference:
    """The monolithic sampled reference of ``run``."""
    params = merged(run.parameters(), extra_parameters or {})
    return SampledReference(specs_for(run), loop_connections(), params, jit=jit, chunk=chunk)


def continuous_reference_for(run: Run, extra_parameters: Mapping[str, Mapping[str, float]] | None = None
                             ) -> ContinuousReference:
    """The continuous-time reference of ``run`` (set ``boundary_layer`` there, see :mod:`cosim.master.reference`)."""
    params = merged(run.parameters(), extra_parameters or {})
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
                    rows += run_metrics(self.results[run.key], run.label, sc.n_joints, sc.transient,
                                        e_band=sc.e_band)
            if rows:
                out[sc.name] = rows
        return out

    def claims(self) -> list:
        """The paper's claims tested on these runs (:func:`cosim.experiments.claims.evaluate`)."""
        from cosim.experiments.claims import evaluate

        return evaluate(self.results, {sc.name: sc for sc in self.scenarios})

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
    parameters: Sequence[str] = (),
    experiment: Experiment | None = None,
    force: bool = False,
) -> ScenarioRuns:
    """``arnn-cosim run`` as a function: build the FMUs, run the scenarios, write results, table, figures.

    Everything is checked before anything runs: the scenario names, ``h`` and ``t_stop``
    (finite, > 0, a whole number of steps), every parameter assignment (name, count, range), and
    the output folder (writable, not in use by another invocation).

    Parameters
    ----------
    names
        Scenario names (default: all of ``cosim.experiments.scenarios.SCENARIOS``).
    out
        Results folder (``runs/``, ``metrics.txt``, ``metrics.json``, ``figures/``,
        ``experiment.toml``, ``manifest.json``); ``None`` writes nothing.
    fmu_dir
        Where the FMUs are built and cached.  Parameters never change these FMUs: they are set
        on each instance at instantiation.
    h, t_stop
        Override the scenarios' communication step and stop time.
    scheme, loop
        As for :meth:`cosim.master.cosimulation.CoSimulation.run` and :class:`~cosim.master.cosimulation.CoSimulation`.
    figures
        Write the PNG figures (into ``out/figures``).
    progress
        Progress bars (``None``: on a terminal, on runs longer than about two seconds).
    log
        Where progress lines go (``print``; pass ``lambda *a, **k: None`` for silence).
    parameters
        Parameter assignments in the vocabulary of :mod:`cosim.master.assignments`
        (``"plant.m[3]=3.2"``, ``"controller.L2=40"``), applied to every run that has them.
    experiment
        The experiment these settings came from, written to ``out/experiment.toml`` (default:
        one made of the arguments), so the run can be reproduced with ``--experiment``.
    force
        Write into ``out`` although it holds files arnn-cosim did not write (they are kept;
        :class:`cosim.results.output.OutputFolder`).
    """
    import json
    import time

    from cosim.experiments.metrics import metrics_json
    from cosim.experiments.scenarios import SCENARIOS, get_scenario
    from cosim.master.assignments import Catalogue, parse_all
    from cosim.master.cosimulation import RunOptions
    from cosim.results.atomic import atomic_write_text
    from cosim.results.output import OutputFolder

    for what, value in (("h", h), ("t_stop", t_stop)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ScenarioError(f"{what} = {value!r} must be a finite number of seconds > 0")
    chosen = list(names) if names else list(SCENARIOS)
    scenarios = [_fit_transient(get_scenario(n), t_stop, log) for n in chosen]
    for sc in scenarios:
        for r in sc.runs:
            RunOptions(h=run_step(r, sc, h), t_stop=sc.t_stop if t_stop is None else t_stop, scheme=scheme).check()
    runs = list({r.key: r for sc in scenarios for r in sc.runs}.values())
    assignments = parse_all(parameters)
    overrides, notes = resolve(assignments, runs, lambda ident: Catalogue.of_spec(model_spec(ident)))
    for note in notes:
        log(note, flush=True)
    if experiment is None:
        experiment = Experiment(scenarios=tuple(chosen), h=h, t_stop=t_stop, scheme=scheme,
                                out=None if out is None else str(out), fmu_dir=str(fmu_dir),
                                parameters=tuple(a.text for a in assignments))
    campaign = ScenarioRuns(scenarios)
    out = None if out is None else Path(out)
    with (OutputFolder(out, "run", log, force=force, fmu_dir=fmu_dir) if out is not None
          else contextlib.nullcontext()) as folder:
        written: dict[str, Path] = {}
        t_build = time.perf_counter()
        log(f"building the FMUs (cached by spec hash) into {fmu_dir}/ ...", flush=True)
        fmus = build_fmus(identifiers_of(scenarios), fmu_dir)
        log(f"  {', '.join(p.name for p in fmus.values())} ready in {time.perf_counter() - t_build:.1f} s",
            flush=True)
        for sc in scenarios:
            for run in sc.runs:
                if run.key in campaign.results or campaign.interrupted:
                    continue
                h_run = run_step(run, sc, h)
                t_run = sc.t_stop if t_stop is None else t_stop
                log(f"run {run.key}: {run.label} against the plant, h = {h_run:g} s, t_stop = {t_run:g} s, "
                    f"{scheme} ...", flush=True)
                res = run_cosim(run, sc, fmus, h=h_run, t_stop=t_run, scheme=scheme, progress=progress,
                                loop=loop, extra_parameters=overrides[run.key])
                if out is not None:
                    paths = res.save(out / "runs", run.key)
                    campaign.files[f"runs/{run.key}"] = paths
                    written.update({f"runs/{run.key}:{k}": v for k, v in paths.items()})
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
            from cosim.experiments.claims import format_claims
            from cosim.results import strict_json

            claims = campaign.claims()
            for key, text in (("metrics.txt", campaign.table() + "\n"),
                              ("metrics.json", json.dumps(table, indent=2, allow_nan=False) + "\n"),
                              ("claims.txt", format_claims(claims) + "\n"),
                              ("claims.json", strict_json.dumps([c.to_json() for c in claims])),
                              ("experiment.toml", experiment.to_toml())):
                campaign.files[key] = written[key] = atomic_write_text(out / key, text)
            if figures:
                from cosim.experiments.plots import scenario_figures

                figs = []
                for sc in scenarios:
                    rs = {run.label: campaign.results[run.key] for run in sc.runs if run.key in campaign.results}
                    if rs:
                        figs += scenario_figures(rs, sc.name, sc.title, sc.n_joints, out / "figures",
                                                 t_max=sc.t_stop if t_stop is None else t_stop)
                campaign.files["figures"] = figs
                written.update({f"figures/{Path(f).name}": Path(f) for f in figs})
            campaign.files["manifest.json"] = folder.commit(written, {"status": campaign.status})
    return campaign
