"""Glue between the closed loops and scenarios (data) and the machinery: specs, FMUs, co-simulations, references.

:func:`model_spec` builds (once per process) the :class:`fmu_src.spec.ModelSpec`
of the plant or a controller; :func:`build_fmus` turns specs into FMU files
with ``fmu_src.build_fmu`` (cached by spec hash, so a second call is cheap);
:func:`cosimulation_for` wires a :class:`~cosim.experiments.closed_loop.ClosedLoop` into a
:class:`~cosim.master.cosimulation.CoSimulation`; :func:`reference_for` gives the same loop
as a :class:`~cosim.master.reference.SampledReference`; :func:`run_scenarios` is
``arnn-cosim run`` as a function (results, metric table, claims, figures).
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from cosim import registry
from cosim.errors import ScenarioError
from cosim.experiments.claims import evaluate, format_claims
from cosim.experiments.closed_loop import ClosedLoop
from cosim.experiments.experiment_file import Experiment
from cosim.experiments.metrics import format_table, metrics_json, run_metrics
from cosim.experiments.parameters import merged, parse_all, resolve
from cosim.experiments.plots import scenario_figures
from cosim.experiments.scenarios import SCENARIOS, Scenario, get_scenario, record_names
from cosim.experiments.text import terminal_width, wrap
from cosim.master.cosimulation import CoSimulation
from cosim.master.options import RunOptions
from cosim.master.reference import ContinuousReference, SampledReference
from cosim.results import strict_json
from cosim.results.atomic import atomic_write_text
from cosim.results.output import OutputFolder
from cosim.results.result import SimulationResult

#: Where the FMUs are built by default (relative to the working directory).
FMU_DIR = Path("build") / "fmus"

#: Parameter values per instance, ``{"plant": {...}, "controller": {...}}`` (FMU variable names).
Overrides = Mapping[str, Mapping[str, float]]


def model_spec(identifier: str):
    """The ModelSpec of the model ``identifier`` of :mod:`cosim.registry`, built once per process."""
    return registry.spec(identifier)


def specs_for(loop: ClosedLoop) -> dict[str, object]:
    """Instance name -> the spec of its model: ``{"plant": ..., "controller": ...}`` of ``loop``."""
    return {inst: model_spec(ident) for inst, ident in loop.members().items()}


def build_fmus(identifiers: Iterable[str], out_dir: str | Path = FMU_DIR) -> dict[str, Path]:
    """Build (or reuse, by spec hash) the FMUs of ``identifiers`` into ``out_dir``."""
    from fmu_src import build_fmu  # the packager (a compiler run), only when FMUs are built

    out_dir = Path(out_dir)
    return {ident: Path(build_fmu(model_spec(ident), out_dir)) for ident in dict.fromkeys(identifiers)}


def identifiers_of(scenarios: Iterable[Scenario]) -> list[str]:
    """Every model the scenarios' loops use, each once, plants first."""
    loops = [r for sc in scenarios for r in sc.runs]
    two, one = [r for r in loops if not r.one_fmu], [r for r in loops if r.one_fmu]
    return list(dict.fromkeys([*(r.plant for r in two), *(r.controller for r in two),
                               *(ident for r in one for ident in r.members().values())]))


def cosimulation_for(loop: ClosedLoop, fmus: Mapping[str, Path], debug_logging: bool = False,
                     stepper: str = "auto", extra_parameters: Overrides | None = None,
                     h: float | None = None) -> CoSimulation:
    """The co-simulation of ``loop`` (``fmus``: model identifier -> file): its members as instances,
    its connections, its parameters with ``extra_parameters`` on top (for a one-FMU loop under
    the closed-loop FMU's names, its ``h_control = h``:
    :meth:`~cosim.experiments.closed_loop.ClosedLoop.member_parameters`)."""
    if loop.one_fmu and h is None:
        raise ScenarioError(f"closed loop {loop.key!r} runs as one FMU: give its step h (its h_control)")
    return CoSimulation(
        {inst: fmus[ident] for inst, ident in loop.members().items()},
        loop.connections(),
        loop.member_parameters(merged(loop.parameters(), extra_parameters or {}), h),
        debug_logging=debug_logging,
        stepper=stepper,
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
    run: ClosedLoop,
    scenario: Scenario,
    fmus: Mapping[str, Path],
    h: float | None = None,
    t_stop: float | None = None,
    scheme: str = "gauss-seidel",
    progress: bool | None = None,
    stepper: str = "auto",
    extra_parameters: Overrides | None = None,
) -> SimulationResult:
    """Co-simulate ``run`` with the scenario's settings (``h``/``t_stop``, when given, override them)."""
    t_run = scenario.t_stop if t_stop is None else t_stop
    h_run = run_step(run, scenario, h)
    every = max(1, round(scenario.record_every * scenario.h / h_run))  # the scenario's recording interval
    with cosimulation_for(run, fmus, stepper=stepper, extra_parameters=extra_parameters, h=h_run) as sim:
        if run.one_fmu:  # what the two FMUs' run records, by the closed-loop FMU's names
            have = {f"{inst}.{v}" for inst in sim.files for v in sim.variables(inst)}
            names = {r: run.member_signal(r) for r in record_names(scenario.n_joints) if run.member_signal(r) in have}
            record = list(dict.fromkeys(names.values()))
        else:
            record = record_for(sim, scenario.n_joints)
        res = sim.run(
            h=h_run, t_stop=t_run, scheme=scheme,
            record=record, record_every=every,
            bound=scenario.bound, progress=progress, stats_from=scenario.transient,
            events=run.events_until(t_run),
        )
    if run.one_fmu:
        res = _as_two_fmus(res, names)
    res.metadata.update({"run": run.key, "label": run.label, "scenario": scenario.name})
    return res


def _as_two_fmus(res: SimulationResult, names: Mapping[str, str]) -> SimulationResult:
    """A one-FMU run's result under the two FMUs' names: ``names`` maps each recorded signal's
    two-FMU name to the closed-loop FMU's, and the parameters in effect split into the plant's
    and the controller's (``plant.m[3]`` -> ``plant``'s ``m[3]``; the loop's own ``h_control``
    stays under its instance)."""
    meta = dict(res.metadata)
    split: dict[str, dict[str, float]] = {}
    for inst, values in (meta.get("parameters_in_effect") or {}).items():
        for name, value in values.items():
            head, dot, rest = name.partition(".")
            if dot and head in ("plant", "controller"):
                split.setdefault(head, {})[rest] = value
            else:
                split.setdefault(inst, {})[name] = value
    if split:
        meta["parameters_in_effect"] = split
    return SimulationResult(res.time, {r: res.signals[m] for r, m in names.items()},
                            {r: res.units.get(m, "") for r, m in names.items()}, res.divergence,
                            res.interrupted, meta)


def run_step(run: ClosedLoop, scenario: Scenario, h: float | None = None) -> float:
    """The communication step of ``run``: its own, else ``h`` (the command line's), else the scenario's."""
    if run.h is not None:
        return run.h
    return scenario.h if h is None else h


def reference_for(run: ClosedLoop, jit: bool = True, extra_parameters: Overrides | None = None,
                  chunk: int = 2000) -> SampledReference:
    """The monolithic sampled reference of ``run``.

    A ``one_fmu`` loop has the reference of its two FMUs (the closed-loop FMU runs that loop bit
    for bit), so it is built from the same loop as two members.
    """
    if run.one_fmu:
        run = replace(run, one_fmu=False)
    params = merged(run.parameters(), extra_parameters or {})
    return SampledReference(specs_for(run), run.connections(), params, jit=jit, chunk=chunk)


def continuous_reference_for(run: ClosedLoop, extra_parameters: Overrides | None = None) -> ContinuousReference:
    """The continuous-time reference of ``run`` (set ``boundary_layer`` there, see :mod:`cosim.master.reference`)."""
    params = merged(run.parameters(), extra_parameters or {})
    return ContinuousReference(specs_for(run), run.connections(), params)


@dataclass
class ScenarioRuns:
    """What :func:`~cosim.experiments.experiment.run_scenarios` produced: each run's result, once, and the per-scenario metrics.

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
        return evaluate(self.results, {sc.name: sc for sc in self.scenarios})

    def claims_context(self):
        """The reading these runs used and what the sensitivity record says of each claim
        (:func:`cosim.experiments.sensitivity_record.reading_context`)."""
        from cosim.experiments.sensitivity_record import reading_context

        return reading_context(self.results)

    def table(self, width: int | None = None) -> str:
        """The metric tables as text, one block per scenario, laid out for ``width`` characters
        (:func:`~cosim.experiments.metrics.format_table`; ``None``: the layout of ``metrics.txt``)."""
        by = {sc.name: sc for sc in self.scenarios}
        lines = []
        for name, rows in self.metrics().items():
            sc = by[name]
            lines += [wrap(f"== {sc.name}: {sc.title} (transient T_tr = {sc.transient:g} s) ==", width),
                      format_table(rows, width), ""]
        return "\n".join(lines)

    def report(self, out: Path, figures: bool, width: int | None = None) -> str:
        """What ``arnn-cosim run`` prints at the end: the metric tables, the claims, the files."""
        lines = ["", self.table(width), "== the paper's claims, tested (claims.txt, claims.json) ==",
                 format_claims(self.claims(), width, self.claims_context()), ""]
        if figures:
            lines.append(f"figures: {len(self.files.get('figures', []))} PNG files in {out / 'figures'}/")
        lines.append(f"results: {out}/runs/ (npz, json, csv per run), {out}/metrics.txt, {out}/metrics.json, "
                     f"{out}/experiment.toml, {out}/manifest.json")
        return wrap("\n".join(lines), width)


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



def _check_step_settings(h: float | None, t_stop: float | None, scheme: str, names: Iterable[str] | None,
                         log) -> list[Scenario]:
    """The scenarios asked for (default all), each run's ``h`` and ``t_stop`` checked."""
    for what, value in (("h", h), ("t_stop", t_stop)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ScenarioError(f"{what} = {value!r} must be a finite number of seconds > 0")
    scenarios = [_fit_transient(get_scenario(n), t_stop, log) for n in (list(names) if names else list(SCENARIOS))]
    for sc in scenarios:
        for r in sc.runs:
            RunOptions(h=run_step(r, sc, h), t_stop=sc.t_stop if t_stop is None else t_stop, scheme=scheme).check()
    return scenarios


def run_scenarios(
    names: Iterable[str] | None = None,
    out: str | Path | None = "results",
    fmu_dir: str | Path = FMU_DIR,
    h: float | None = None,
    t_stop: float | None = None,
    scheme: str = "gauss-seidel",
    stepper: str = "auto",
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
        Results folder (``runs/``, ``metrics.txt``, ``metrics.json``, ``claims.txt``,
        ``claims.json``, ``figures/``, ``experiment.toml``, ``manifest.json``); ``None`` writes
        nothing.
    fmu_dir
        Where the FMUs are built and cached.  Parameters never change these FMUs: they are set
        on each instance at instantiation.
    h, t_stop
        Override the scenarios' communication step and stop time.
    scheme, stepper
        As for :meth:`cosim.master.cosimulation.CoSimulation.run` and :class:`~cosim.master.cosimulation.CoSimulation`.
    figures
        Write the PNG figures (into ``out/figures``).
    progress
        Progress bars (``None``: on a terminal, on runs longer than about two seconds).
    log
        Where progress lines go (``print``; pass ``lambda *a, **k: None`` for silence), each
        wrapped to the terminal's width (:func:`cosim.experiments.text.terminal_width`).
    parameters
        Parameter assignments in the vocabulary of :mod:`cosim.experiments.parameters`
        (``"plant.m[3]=3.2"``, ``"controller.L2=40"``), applied to every run that has them.
    experiment
        The experiment these settings came from, written to ``out/experiment.toml`` (default:
        one made of the arguments), so the run can be reproduced with ``--experiment``.
    force
        Write into ``out`` although it holds files arnn-cosim did not write (they are kept;
        :class:`cosim.results.output.OutputFolder`).
    """
    log = _wrapped(log, terminal_width())
    scenarios = _check_step_settings(h, t_stop, scheme, names, log)
    runs = list({r.key: r for sc in scenarios for r in sc.runs}.values())
    assignments = parse_all(parameters)
    overrides, notes = resolve(assignments, runs)
    for note in notes:
        log(note, flush=True)
    if experiment is None:
        experiment = Experiment(scenarios=tuple(names) if names else tuple(SCENARIOS), h=h, t_stop=t_stop,
                                scheme=scheme, out=None if out is None else str(out), fmu_dir=str(fmu_dir),
                                parameters=tuple(a.text for a in assignments))
    campaign = ScenarioRuns(scenarios)
    out = None if out is None else Path(out)
    with (OutputFolder(out, "run", log, force=force, fmu_dir=fmu_dir) if out is not None
          else contextlib.nullcontext()) as folder:
        t_build = time.perf_counter()
        log(f"building the FMUs (cached by spec hash) into {fmu_dir}/ ...", flush=True)
        fmus = build_fmus(identifiers_of(scenarios), fmu_dir)
        log(f"  {', '.join(p.name for p in fmus.values())} ready in {time.perf_counter() - t_build:.1f} s",
            flush=True)
        written = _simulate(campaign, fmus, out, h, t_stop, scheme, stepper, progress, overrides, log)
        if out is not None:
            written.update(_write_tables(campaign, out, experiment))
            if figures:
                written.update(_write_figures(campaign, out, t_stop))
            campaign.files["manifest.json"] = folder.commit(written, {"status": campaign.status})
    return campaign


def _wrapped(log: Callable, width: int | None) -> Callable:
    """``log`` with every line it is given wrapped to ``width``."""
    def say(*args, **kwargs):
        log(*(wrap(str(a), width) for a in args), **kwargs)

    return say


def _simulate(campaign: ScenarioRuns, fmus: Mapping[str, Path], out: Path | None, h: float | None,
              t_stop: float | None, scheme: str, stepper: str, progress: bool | None,
              overrides: Mapping[str, Overrides], log: Callable) -> dict[str, Path]:
    """Each run of the campaign once, in scenario order, saved into ``out/runs``; the files written."""
    written: dict[str, Path] = {}
    for sc in campaign.scenarios:
        for run in sc.runs:
            if run.key in campaign.results or campaign.interrupted:
                continue
            h_run = run_step(run, sc, h)
            t_run = sc.t_stop if t_stop is None else t_stop
            log(f"run {run.key}: {run.label} against the plant, h = {h_run:g} s, t_stop = {t_run:g} s, "
                f"{scheme} ...", flush=True)
            res = run_cosim(run, sc, fmus, h=h_run, t_stop=t_run, scheme=scheme, progress=progress,
                            stepper=stepper, extra_parameters=overrides[run.key])
            if out is not None:
                paths = res.save(out / "runs", run.key)
                campaign.files[f"runs/{run.key}"] = paths
                written.update({f"runs/{run.key}:{k}": v for k, v in paths.items()})
            campaign.results[run.key] = res
            _log_outcome(res, campaign, log)
    return written


def _log_outcome(res: SimulationResult, campaign: ScenarioRuns, log: Callable) -> None:
    wall = res.metadata["wall_time_s"]
    if res.diverged:
        log(f"  DIVERGED: {res.divergence.describe()}", flush=True)
    elif res.interrupted:
        log(f"  interrupted at t = {res.time[-1]:.6g} s; partial result saved", flush=True)
        campaign.interrupted = True
    else:
        log(f"  done in {wall:.1f} s ({wall / res.metadata['n_steps'] * 1e6:.1f} us per step, "
            f"{res.metadata['stepper']} stepper)", flush=True)


def _write_tables(campaign: ScenarioRuns, out: Path, experiment: Experiment) -> dict[str, Path]:
    """``metrics.txt``/``.json``, ``claims.txt``/``.json`` and ``experiment.toml`` into ``out``."""
    by_name = {sc.name: sc for sc in campaign.scenarios}
    table = [{"scenario": name, "title": by_name[name].title, "transient": by_name[name].transient,
              "rows": metrics_json(rows)} for name, rows in campaign.metrics().items()]
    claims, context = campaign.claims(), campaign.claims_context()
    written = {}
    for key, text in (("metrics.txt", campaign.table() + "\n"),
                      ("metrics.json", json.dumps(table, indent=2, allow_nan=False) + "\n"),
                      ("claims.txt", format_claims(claims, None, context) + "\n"),
                      ("claims.json", strict_json.dumps({"context": context.to_json(),
                                                         "claims": [c.to_json() for c in claims]})),
                      ("experiment.toml", experiment.to_toml())):
        campaign.files[key] = written[key] = atomic_write_text(out / key, text)
    return written


def _write_figures(campaign: ScenarioRuns, out: Path, t_stop: float | None) -> dict[str, Path]:
    """Each scenario's figures into ``out/figures``."""
    figs = []
    for sc in campaign.scenarios:
        rs = {run.label: campaign.results[run.key] for run in sc.runs if run.key in campaign.results}
        if rs:
            figs += scenario_figures(rs, sc.name, sc.title, sc.n_joints, out / "figures",
                                     t_max=sc.t_stop if t_stop is None else t_stop)
    campaign.files["figures"] = figs
    return {f"figures/{Path(f).name}": Path(f) for f in figs}
