"""The robot arms' commands' shared part: their options, and the robot scenario's FMUs, cost, runs and verdicts.

``arnn-cosim build``, ``run``, ``sweep``, ``export-ssp`` and ``verify`` take ``--robot NAME`` or
``--urdf FILE`` (:func:`add_arm_options`; :mod:`cosim.experiments.robot_scenario` holds the
scenario as data).  Each run is judged by :func:`cosim.studies.verdict.judge`, the project's one
meaning of "stable", at the loop's actuator limits (the URDF's effort limits) and after its
reference blend-in.  Importing this module imports nothing heavy (the commands' ``configure``
uses it).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: the commands' --help imports this module
    from cosim.experiments.scenarios import Scenario

#: The names ``--robot`` takes, as its help lists them (by hand, so that ``--help`` imports no
#: URDF reader; the command-line tests hold it equal to :func:`plant.robot_names`).
ROBOT_NAMES = "ur5, ur10, panda, xarm7 or kinova"


def add_arm_options(parser: argparse.ArgumentParser, purpose: str, repeatable: bool = False) -> None:
    """Add ``--robot NAME`` and ``--urdf FILE``: the arm a command works on instead of the paper's 3-link arm.

    Parameters
    ----------
    parser
        The command's parser.
    purpose
        What the command does with the arm, completing "<purpose> a named arm" in the help
        (``"run the robot scenario on"``, ``"build the FMUs of"``).
    repeatable
        ``False``: at most one of the two, one arm, as ``args.robot`` / ``args.urdf`` (``None``
        when not given).  ``True``: each repeatable and both allowed, every arm, as the lists
        ``args.robots`` / ``args.urdfs`` (``None`` when not given).
    """
    more = "; repeatable" if repeatable else ""
    group = parser if repeatable else parser.add_mutually_exclusive_group()
    kind = {"action": "append", "default": None} if repeatable else {"default": None}
    group.add_argument("--robot", metavar="NAME", dest="robots" if repeatable else "robot", **kind,
                       help=f"{purpose} a named arm: {ROBOT_NAMES} (the URDF files of example-robot-data){more}")
    group.add_argument("--urdf", type=Path, metavar="FILE", dest="urdfs" if repeatable else "urdf", **kind,
                       help=f"{purpose} the arm of this URDF file (its tool frame: the child link of its "
                            f"last joint){more}")


def build(model_specs, folder: Path, log=print, force: bool = False, keep_sources: Path | None = None,
          what: str = "--fmu-dir") -> dict[str, Path]:
    """Build (or reuse, by spec hash) ``model_specs`` into ``folder``; model identifier -> FMU path.

    ``force`` rebuilds FMUs whose spec hash is already there; ``keep_sources`` also keeps each
    FMU's generated sources and binary in ``keep_sources/<identifier>/``; ``what`` is the option
    a refused folder is named by (:func:`cosim.commands.fmu_folder.check_fmu_folder`)."""
    import time

    from cosim.commands.fmu_folder import check_fmu_folder
    from fmu_src import build_fmu

    check_fmu_folder(folder, list(model_specs), what=what)
    t0 = time.perf_counter()
    log(f"building the arm's FMUs (cached by spec hash) into {folder}/ ...", flush=True)
    out = {ident: Path(build_fmu(spec, folder, force=force,
                                 build_dir=None if keep_sources is None else keep_sources / ident))
           for ident, spec in model_specs.items()}
    log(f"  {', '.join(p.name for p in out.values())} ready in {time.perf_counter() - t0:.1f} s", flush=True)
    return out


def run_costs(scen: Scenario, model_specs, overrides) -> list:
    """The :class:`cosim.commands.budget.RunCost` of every loop of ``scen`` (checked before anything runs)."""
    from cosim.commands.budget import RunCost

    costs = []
    for lp in scen.runs:
        params = {inst: {**lp.parameters()[inst], **overrides[lp.key][inst]} for inst in ("plant", "controller")}
        mis = {inst: float(params[inst].get("max_internal_step", model_specs[ident].default_max_internal_step))
               for inst, ident in lp.members().items()}
        n = max(0, round(scen.t_stop / scen.h))
        costs.append(RunCost(f"run {lp.key}", scen.h, n, mis, n + 2, 10 * scen.n_joints + 1))
    return costs


def verdicts(campaign, scen: Scenario, overrides) -> dict[str, object]:
    """Run key -> :class:`cosim.studies.verdict.Verdict` of each completed run: the project's one
    meaning of "stable" (:mod:`cosim.studies.verdict`), at the loop's actuator limits and after its
    blend-in, judged from 1 s on (half a run shorter than 2 s)."""
    from cosim.studies.verdict import Thresholds, actuator_limits, blend_in_time, judge

    th = Thresholds(t_settle=min(Thresholds().t_settle, 0.5 * scen.t_stop))
    out = {}
    for lp in scen.runs:
        if lp.key in campaign.results:
            values = {**lp.parameters()["controller"], **overrides[lp.key]["controller"]}
            out[lp.key] = judge(campaign.results[lp.key], scen.n_joints, th,
                                actuator_limits(values, scen.n_joints), blend_in_time(values))
    return out


def verdict_lines(scen: Scenario, found) -> list[str]:
    """One line per run: its verdict, the criteria's values and the settle time."""
    lines = []
    for lp in scen.runs:
        if lp.key in found:
            v = found[lp.key]
            cols = v.columns()
            worst = "" if cols["error_after"] is None else f", max |e| after {v.t_settle:g} s {cols['error_after']:.3g} rad"
            peak = "" if cols["torque_ratio"] is None else f", peak |tau|/limit {cols['torque_ratio']:.3g}"
            sat = "" if cols["time_at_limit"] is None else f", time at a limit {100 * cols['time_at_limit']:.2g} %"
            lines.append(f"  {lp.key}: {v.label}{worst}{peak}{sat}"
                         + (f" (also failing: {', '.join(v.failed[1:])})" if len(v.failed) > 1 else ""))
    return lines


def run_campaign(scen: Scenario, fmus, out: Path, overrides, scheme: str = "gauss-seidel", stepper: str = "auto",
                 progress=None, figures: bool = True, log=print):
    """Run every loop of ``scen`` once, save each into ``out/runs``; return the campaign and the files.

    ``out`` is an open :class:`cosim.results.output.OutputFolder`'s folder; the caller commits."""
    import json

    from cosim.experiments import robot_scenario
    from cosim.experiments.experiment import ScenarioRuns, run_cosim
    from cosim.experiments.metrics import metrics_json
    from cosim.results import strict_json
    from cosim.results.atomic import atomic_write_text

    campaign = ScenarioRuns([scen])
    written: dict[str, Path] = {}
    for lp in scen.runs:
        log(f"run {lp.key}: {lp.label} on {scen.name}, h = {scen.h:g} s, t_stop = {scen.t_stop:g} s ...", flush=True)
        res = run_cosim(lp, scen, fmus, scheme=scheme, progress=progress, stepper=stepper,
                        extra_parameters=overrides[lp.key])
        campaign.results[lp.key] = res
        paths = res.save(out / "runs", lp.key)
        written.update({f"runs/{lp.key}:{k}": v for k, v in paths.items()})
        if res.diverged:
            log(f"  DIVERGED: {res.divergence.describe()}", flush=True)
    found = verdicts(campaign, scen, overrides)
    table = [{"scenario": scen.name, "title": scen.title, "transient": scen.transient,
              "rows": metrics_json(rows)} for rows in campaign.metrics().values()]
    written["metrics.txt"] = atomic_write_text(out / "metrics.txt", campaign.table() + "\n")
    written["metrics.json"] = atomic_write_text(out / "metrics.json", json.dumps(table, indent=2, allow_nan=False) + "\n")
    written["verdicts.json"] = atomic_write_text(out / "verdicts.json", strict_json.dumps(
        {k: {**v.columns(), "failed": list(v.failed)} for k, v in found.items()}))
    if figures:
        figs = robot_scenario.arm_figures({lp.label: campaign.results[lp.key] for lp in scen.runs}, scen, out / "figures")
        campaign.files["figures"] = figs
        written.update({f"figures/{Path(f).name}": Path(f) for f in figs})
    return campaign, found, written
