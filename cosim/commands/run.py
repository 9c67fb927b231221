"""``arnn-cosim run``: build the FMUs if needed, run the paper's scenarios, write results, table, figures.

What it writes into ``--out`` (default ``results/``)::

    runs/<run>.npz, .json, .plant.csv, .controller.csv, .manifest.json    each run's result set
    metrics.txt, metrics.json          the table printed at the end, per scenario, run and joint
    claims.txt, claims.json            the paper's claims, the metric testing each, values, verdicts
    figures/<scenario>_{tracking,errors,torques,robust,yhat}.png
    experiment.toml                    what ran: rerun it with --experiment
    manifest.json                      every file above with its SHA-256, written last
    .arnn-cosim.journal                which files arnn-cosim wrote here (signed; cosim.results.ownership)

The folder is the command's own: it is refused if it lies among the project's sources, in a
package, in the FMU folder or in another command's results, and when it holds files arnn-cosim
did not write (unless ``--force``, which keeps them); a rerun removes only the files the previous
run provably wrote.  An FMU in ``--fmu-dir`` that arnn-cosim did not build there is never
overwritten.

A robot arm instead of the paper's 3-link arm, ``--robot NAME`` (ur5, ur10, panda, xarm7, kinova)
or ``--urdf FILE``: the robot scenario of :mod:`cosim.experiments.robot_scenario` (the arm
tracking a reference inside its joint limits at h = 1 ms, within the URDF's effort limits, a
payload step at the tool), with the servo ARNN, re-tuned PD and re-tuned exact-model
backstepping (``--controllers`` chooses among ``arnn-servo pd-servo backstepping-servo``); it
writes ``runs/``, ``metrics.txt``, ``metrics.json``, ``verdicts.json`` (each run's verdict,
:mod:`cosim.studies.verdict`), ``figures/`` and ``manifest.json``::

    arnn-cosim run --robot ur5
    arnn-cosim run --urdf my_arm.urdf --t-stop 2 --controllers arnn-servo pd-servo

Building the UR5's FMUs takes minutes once (the servo ARNN's RK4 step for 6 joints), then they
are reused from ``<fmu-dir>/ur5/``.

Parameters use the FMU variable names (:mod:`cosim.experiments.parameters`)::

    arnn-cosim run --scenarios fig4 -p plant.m[3]=3.2 -p controller.L2=40 -p arnn.k_M=10

An experiment file (:mod:`cosim.experiments.experiment_file`) holds the same settings; options
given on the command line win over it.  Each run is simulated once even when several scenarios
show it.  Exit status: 0 when every run completed, 1 when a run diverged (its partial result is
saved and flagged in the table), 2 for a usage, configuration or input error and 3 for an output
or environment error (one line on stderr, before any run), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.commands.arguments import add_force_option, add_progress_options, positive_seconds
from cosim.commands.budget import MAX_INTERNAL_STEPS, count
from cosim.commands.robot import add_arm_options


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` arguments (no heavy imports here)."""
    parser.add_argument("--experiment", type=Path, default=None, metavar="FILE",
                        help="an experiment file (TOML: scenarios, h, t_stop, scheme, out, fmu_dir, "
                             "[parameters]); options given here win over it")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="scenarios to run (default: all: fig4 fig5 baselines payload mismatch servo matched "
                             "one_fmu)")
    add_arm_options(parser, "run the robot scenario on")
    parser.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                        help="with --robot or --urdf: the controllers to run (default: all three: arnn-servo "
                             "pd-servo backstepping-servo)")
    parser.add_argument("-p", "--param", action="append", default=None, metavar="INSTANCE.NAME=VALUE",
                        help="a parameter value, e.g. plant.m[3]=3.2, controller.L2=40 (every joint), "
                             "controller.L2=40,60,60 (each joint), arnn.k_M=10 (only the ARNN's runs); "
                             "repeatable")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default: results/)")
    add_force_option(parser)
    parser.add_argument("--fmu-dir", type=Path, default=None,
                        help="where the FMUs are built and cached (default: build/fmus/)")
    parser.add_argument("--h", type=positive_seconds, default=None,
                        help="communication step in s (default: the scenarios' measured default, 1e-5)")
    parser.add_argument("--t-stop", type=positive_seconds, default=None,
                        help="stop time in s, a whole number of steps (default: the scenarios', 10)")
    parser.add_argument("--max-internal-steps", type=count, default=MAX_INTERNAL_STEPS, metavar="N",
                        help="refuse a command that needs more internal RK4 steps than this, all runs and FMUs "
                             "together (default: %(default)g, about eight minutes; checked before anything runs)")
    parser.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default=None,
                        help="master ordering (default: gauss-seidel, sampled-data control with a zero-order hold)")
    parser.add_argument("--stepper", choices=("auto", "python", "fast"), default="auto",
                        help="stepping implementation: the compiled one (fast), the Python one, or auto "
                             "(default: the compiled one when gcc can build it; both give bit-identical results)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--wide", action="store_true",
                        help="print the tables one line per run and joint, however wide (the layout of "
                             "metrics.txt), instead of fitting them to the terminal")
    add_progress_options(parser, "progress bars")


def prepare(exp, out: Path, fmu_dir: Path, force: bool, max_internal: float) -> None:
    """What is checked before anything is built or run: the output folder (where it is, what it
    holds), every run's cost (:mod:`cosim.commands.budget`) and the FMU folder (no FMU there
    that arnn-cosim did not build)."""
    from cosim.commands.budget import RunCost, check
    from cosim.commands.fmu_folder import check_fmu_folder
    from cosim.experiments.experiment import identifiers_of, model_spec, record_for, run_step, specs_for
    from cosim.experiments.parameters import merged, parse_all, resolve
    from cosim.experiments.scenarios import SCENARIOS, get_scenario
    from cosim.results.output import OutputFolder

    from cosim.errors import ScenarioError

    names = list(exp.scenarios or SCENARIOS)
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ScenarioError(f"scenario {name!r} is given twice; give each once (its runs would be run and "
                                "tabled twice)")
    OutputFolder(out, "run", force=force, fmu_dir=fmu_dir).check()
    scenarios = [get_scenario(n) for n in names]
    runs = {r.key: (r, sc) for sc in scenarios for r in sc.runs}
    overrides, _ = resolve(parse_all(exp.parameters), [r for r, _ in runs.values()])
    costs = []
    for key, (r, sc) in runs.items():
        h = run_step(r, sc, exp.h)
        t_stop = sc.t_stop if exp.t_stop is None else exp.t_stop
        n = max(0, round(t_stop / h))
        every = max(1, round(sc.record_every * sc.h / h))
        params = merged(r.parameters(), overrides[key])
        idents = r.members()
        mis = {inst: float(params.get(inst, {}).get("max_internal_step",
                                                      model_spec(ident).default_max_internal_step))
               for inst, ident in idents.items()}
        costs.append(RunCost(f"run {key}", h, n, mis, n // every + 2,
                             len(record_for(specs_for(r), sc.n_joints)) + 1))
    check(costs, max_internal)
    check_fmu_folder(fmu_dir, identifiers_of(scenarios))


def main(args: argparse.Namespace) -> int:
    """Run the scenarios; return 0 when every run completed, 1 when one diverged, 130 on Ctrl-C."""
    from cosim.experiments.experiment import FMU_DIR, run_scenarios
    from cosim.experiments.experiment_file import Experiment, load

    if args.robot is not None or args.urdf is not None:
        return robot_main(args)
    if args.controllers:
        from cosim.errors import ScenarioError

        raise ScenarioError("--controllers chooses the robot scenario's controllers; give --robot NAME or "
                            "--urdf FILE with it, or choose the paper arm's runs with --scenarios")
    base = load(args.experiment) if args.experiment is not None else Experiment()
    exp = base.overridden(
        scenarios=tuple(args.scenarios) if args.scenarios else None, h=args.h, t_stop=args.t_stop,
        scheme=args.scheme, out=None if args.out is None else str(args.out),
        fmu_dir=None if args.fmu_dir is None else str(args.fmu_dir),
        parameters=tuple(args.param) if args.param else None,
    )
    out = Path(exp.out or "results")
    fmu_dir = Path(exp.fmu_dir or FMU_DIR)
    progress = False if args.no_progress else (True if args.progress else None)
    prepare(exp, out, fmu_dir, args.force, args.max_internal_steps)
    campaign = run_scenarios(
        exp.scenarios, out=out, fmu_dir=fmu_dir, h=exp.h, t_stop=exp.t_stop,
        scheme=exp.scheme or "gauss-seidel", stepper=args.stepper, figures=not args.no_figures,
        progress=progress, parameters=exp.parameters, experiment=exp, force=args.force,
    )
    from cosim.experiments.text import terminal_width, wrap

    width = None if args.wide else terminal_width()
    print(campaign.report(out, figures=not args.no_figures, width=width))
    if campaign.diverged:
        print(wrap(f"diverged: {', '.join(campaign.diverged)} (see the table; partial results saved)", width),
              file=sys.stderr)
    return campaign.status


def robot_main(args: argparse.Namespace) -> int:
    """``run --robot NAME`` / ``--urdf FILE``: the robot scenario (:mod:`cosim.experiments.robot_scenario`)
    on that arm, checked before anything is built; the metric table and each run's verdict."""
    from cosim.commands import robot
    from cosim.commands.budget import check
    from cosim.errors import ScenarioError
    from cosim.experiments import robot_scenario as rs
    from cosim.experiments.experiment import FMU_DIR
    from cosim.experiments.parameters import parse_all, resolve
    from cosim.experiments.text import terminal_width, wrap
    from cosim.results.output import OutputFolder

    if args.scenarios or args.experiment is not None:
        raise ScenarioError("--robot and --urdf run the robot scenario on that arm; give --scenarios and "
                            "--experiment only for the paper's 3-link arm")
    out, fmu_dir = args.out or Path("results"), args.fmu_dir or FMU_DIR
    OutputFolder(out, "run", force=args.force, fmu_dir=fmu_dir).check()
    chain = rs.arm_of(args.robot, args.urdf)
    sc = rs.tracking(chain, args.h, args.t_stop, rs.controller_identifiers(args.controllers))
    scen, model_specs = rs.scenario(sc), rs.specs(sc)
    overrides, notes = resolve(parse_all(args.param or []), scen.runs,
                               rs.catalogue_of(model_specs, rs.plant_identifier(chain)))
    for note in notes:
        print(note)
    check(robot.run_costs(scen, model_specs, overrides), args.max_internal_steps)
    width = None if args.wide else terminal_width()
    say = lambda *a, **k: print(*(wrap(str(x), width) for x in a), **k)  # noqa: E731 - lines fit the terminal
    progress = False if args.no_progress else (True if args.progress else None)
    with OutputFolder(out, "run", say, force=args.force, fmu_dir=fmu_dir) as folder:
        fmus = robot.build(model_specs, rs.fmu_folder(fmu_dir, chain), say)
        campaign, found, written = robot.run_campaign(
            scen, fmus, out, overrides, scheme=args.scheme or "gauss-seidel", stepper=args.stepper,
            progress=progress, figures=not args.no_figures, log=say)
        folder.commit(written, {"status": campaign.status})
    say("\n" + campaign.table(width))
    say("verdicts (cosim.studies.verdict; verdicts.json):", *robot.verdict_lines(scen, found), sep="\n")
    say(f"results: {out}/runs/, {out}/metrics.txt, {out}/metrics.json, {out}/verdicts.json, {out}/manifest.json"
        + (f", {out}/figures/" if not args.no_figures else ""))
    if campaign.diverged:
        print(wrap(f"diverged: {', '.join(campaign.diverged)} (see the table; partial results saved)", width),
              file=sys.stderr)
    return campaign.status
