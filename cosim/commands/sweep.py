"""``arnn-cosim sweep``: step-size sensitivity study (convergence order, stability boundary, table, plots).

What it writes into ``--out`` (default ``results/sweep/``)::

    table.csv, table.json        one row per run (grid, dense sampling, bisection), derived results per group in the JSON
    summary.txt                  the text summary printed at the end
    timing.json                  how it ran: back end, wall times, runs made and read from the cache
    figures/sweep_error_vs_h.png, figures/sweep_stability_map.png
    cache/<key>.json, .npz       completed runs (cache/predictions/: the predictions); a restart with the same inputs skips them
    .arnn-cosim.journal          which files arnn-cosim wrote here (signed; cosim.results.ownership)

The folder is the command's own, as for ``arnn-cosim run``: refused among sources, in a package,
in the FMU folder, when it is another command's results, and when it holds files arnn-cosim did
not write (unless ``--force``, which keeps them); a rerun removes only the previous study's own
files, and keeps its cache.

Parameter variations use the vocabulary of :mod:`cosim.experiments.parameters`; each ``--vary`` is
one axis, crossed with the others, with ``--payload`` and with ``--disturbance``::

    arnn-cosim sweep --controllers pd --vary controller.L2 40 60 --vary plant.m[3] 1.6 3.2

Every value is checked (name, count, range) before any run, as are the steps, the stop time, the
tolerances and the output folder.  Exit status 0 when the study completed (diverged runs are
results, not failures), 1 when some runs failed with an error (they are rows of the table), 2 for
a usage or configuration error, 3 for an output or environment error (an unwritable folder, an
unreachable scheduler), 130 on Ctrl-C.

``--robot NAME`` or ``--urdf FILE`` studies the robot scenario's loops on that arm instead
(:mod:`cosim.experiments.robot_scenario`: the designs for 1 ms run at every step; without its
payload step, whose time a bisected step rarely makes a communication point: ``--payload KG``
adds a mass to the last link from the start instead), on the grid 8 ms 2^-k down to
0.25 ms unless the steps are given, its FMUs in ``<fmu-dir>/<arm>/``::

    arnn-cosim sweep --robot ur5 --controllers arnn-servo pd-servo --schemes gauss-seidel

The Python API is :func:`cosim.studies.sweep.run_sweep`.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from pathlib import Path

from cosim.commands.arguments import add_force_option, add_progress_options, positive_seconds, whole_number
from cosim.commands.budget import MAX_INTERNAL_STEPS, count

from cosim.commands.robot import add_arm_options
from cosim.registry import CONTROLLERS, PLANT

#: ``--controllers`` names of a robot arm's study (``--robot``, ``--urdf``): the designs of
#: :mod:`cosim.experiments.robot_scenario`.
ROBOT_CONTROLLERS = ("arnn-servo", "backstepping-servo", "pd-servo")
#: The default grid of a robot arm (s): 8 ms 2^-k down to 0.25 ms, from past the servo ARNN's
#: limit on the UR5 (2.8 ms at its 1 ms design) to four times finer than the design step.
ROBOT_STEPS = (8e-3, 2.5e-4)
#: ``--controllers`` names -> the loop keys of :func:`cosim.studies.sweep.default_loops`.
LOOP_KEYS = {**{m.cli_name: f"{m.cli_name}_dist" for m in CONTROLLERS.values()
                if not m.identifier.endswith("ServoController")}, "arnn-servo": "arnn_servo"}


def _number(text: str, what: str, lower: float, strict: bool, upper: float | None = None) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    ok = math.isfinite(x) and (x > lower if strict else x >= lower) and (upper is None or x < upper)
    if not ok:
        bound = f"{'>' if strict else '>='} {lower:g}" + (f" and < {upper:g}" if upper is not None else "")
        raise argparse.ArgumentTypeError(f"{text!r}: {what} must be a finite number {bound}")
    return x


def _rtol(text: str) -> float:
    return _number(text, "the relative bracket width", 0.0, True, 1.0)


def _tolerance(text: str) -> float:
    return _number(text, "the tracking-error tolerance (rad)", 0.0, True)


def _torque(text: str) -> float:
    return _number(text, "the torque criterion (N m)", 0.0, True)


def _settle(text: str) -> float:
    return _number(text, "the settling time (s)", 0.0, False)


def _fraction(text: str) -> float:
    return _number(text, "the fraction of the time at an actuator limit", 0.0, False, 1.0)


def _mass(text: str) -> float:
    return _number(text, "a payload mass (kg)", 0.0, False)


#: A Dask scheduler address: ``[tcp|tls|ws|wss|ucx]://HOST:PORT`` or ``HOST:PORT``.
_SCHEDULER = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


def _scheduler(text: str) -> str:
    m = _SCHEDULER.match(text)
    if not m or not 1 <= int(m.group(2)) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a Dask scheduler address: give tcp://HOST:PORT, such as "
                                         "tcp://127.0.0.1:8786 (the address dask-scheduler prints)")
    return text


class LogRange(argparse.Action):
    """``--log-range H_MAX H_MIN COUNT``: two step sizes (s, > 0) and a whole number >= 2."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            h_max, h_min = (positive_seconds(v) for v in values[:2])
            count = whole_number(values[2])
            if count < 2:
                raise argparse.ArgumentTypeError(f"COUNT {values[2]!r} must be >= 2")
        except argparse.ArgumentTypeError as e:
            parser.error(f"argument {option_string}: {e}")
        setattr(namespace, self.dest, (h_max, h_min, count))


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` arguments (no heavy imports here)."""
    add_arm_options(parser, "sweep the robot scenario on")
    parser.add_argument("--controllers", nargs="+", choices=sorted({*LOOP_KEYS, *ROBOT_CONTROLLERS}), default=None,
                        help="controllers to study (default: all four with the disturbance, and arnn-servo, "
                             "the ARNN's servo-rate design for 1 ms; with --robot or --urdf: "
                             "arnn-servo, pd-servo and backstepping-servo designed for the arm)")
    g = parser.add_argument_group("steps (one of these)").add_mutually_exclusive_group()
    g.add_argument("--h", type=positive_seconds, nargs="+", default=None, metavar="H",
                   help="explicit list of communication steps in s (default: 4 ms 2^-k down to 15.6 us, 3.9 us for the ARNN)")
    g.add_argument("--h-range", type=positive_seconds, nargs=2, default=None, metavar=("H_MAX", "H_MIN"),
                   help="steps 4 ms 2^-k within [H_MIN, H_MAX] (successive halvings)")
    g.add_argument("--log-range", nargs=3, action=LogRange, default=None, metavar=("H_MAX", "H_MIN", "COUNT"),
                   help="COUNT log-spaced steps from H_MAX to H_MIN (no halvings: no order estimate)")
    parser.add_argument("--t-stop", type=positive_seconds, default=None,
                        help="stop time of the grid runs in s (default: 2)")
    parser.add_argument("--boundary-t-stop", type=positive_seconds, default=None,
                        help="stop time of the boundary search's runs in s (default: 10)")
    parser.add_argument("--schemes", nargs="+", choices=("gauss-seidel", "jacobi"),
                        default=["gauss-seidel", "jacobi"], help="master orderings (default: both)")
    parser.add_argument("--rtol", type=_rtol, default=None,
                        help="relative width of the bisected stability bracket, in (0, 1) (default: 0.01)")
    parser.add_argument("--no-bisect", action="store_true", help="grid only, no dense sampling of the stable set")
    parser.add_argument("--density", type=whole_number, default=None,
                        help="samples per octave of h where the verdict changes (default: 8, a 9 %% spacing)")
    parser.add_argument("--predict", action="store_true",
                        help="also predict each limit from the linearised communication step (minutes on two cores; "
                             "cached in --out/cache/predictions/)")
    v = parser.add_argument_group("parameter variations (crossed with every controller)")
    v.add_argument("--payload", type=_mass, nargs="+", default=[0.0], metavar="KG",
                   help="payload masses added to the last link (default: 0)")
    v.add_argument("--disturbance", nargs="+", choices=("on", "off"), default=None,
                   help="plant disturbance tau_d = 2 sin t on/off (default: on)")
    v.add_argument("--vary", nargs="+", action="append", default=[], metavar=("INSTANCE.NAME", "VALUE"),
                   help="one axis of values of a parameter, e.g. --vary controller.L2 40 60 (every joint), "
                        "--vary controller.L2 40,60,60 80,60,60 (each joint), --vary arnn.rbf_width 0.8 1.2, "
                        "--vary plant.m[3] 1.6 3.2; repeatable, the axes are crossed")
    parser.add_argument("--e-tol", type=_tolerance, default=None,
                        help="tracking-error tolerance of the 'stable' verdict in rad, > 0 (default: 0.05)")
    parser.add_argument("--tau-max", type=_torque, default=None,
                        help="torque criterion of the 'stable' verdict for a loop without actuator limits: |tau| "
                             "after --t-settle in N m, > 0 (default: 1000)")
    parser.add_argument("--saturation-tolerance", type=_fraction, default=None,
                        help="largest fraction of the steps after --t-settle at an actuator limit of a 'stable' "
                             "saturated loop, in [0, 1) (default: 0.01)")
    parser.add_argument("--t-settle", type=_settle, default=None,
                        help="start of everything the verdict judges in s, >= 0 (default: 1)")
    parser.add_argument("--workers", type=whole_number, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", type=_scheduler, default=None, metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler instead of local processes")
    parser.add_argument("--out", type=Path, default=Path("results") / "sweep", help="output folder (default: results/sweep/)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are built and cached (default: build/fmus/)")
    add_force_option(parser)
    parser.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")
    parser.add_argument("--max-internal-steps", type=count, default=MAX_INTERNAL_STEPS, metavar="N",
                        help="refuse a study whose grid needs more internal RK4 steps than this, all runs and "
                             "FMUs together (default: %(default)g; the boundary search comes on top)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--wide", action="store_true",
                        help="print the summary one line per group, however wide (the layout of summary.txt), "
                             "instead of fitting it to the terminal")
    add_progress_options(parser)


def _no_repeats(what: str, values) -> None:
    from cosim.studies.plan import SweepError

    seen = set()
    for v in values or ():
        if v in seen:
            raise SweepError(f"{what} gives {v!r} twice; give each once (a repeated value would run the same "
                             "runs again)")
        seen.add(v)


def check_options(args, t_stop: float, boundary_t_stop: float, t_settle: float) -> None:
    """The options against each other, before anything runs: no value given twice, and the
    verdict's criteria inside the runs (``--t-settle`` before ``--t-stop`` and, with the boundary
    search, before ``--boundary-t-stop``).

    Raises
    ------
    SweepError
        A usage error (exit status 2) that says which options clash and what to give.
    """
    from cosim.studies.plan import SweepError

    if args.workers is not None and args.workers > 4 * (os.cpu_count() or 1):
        raise SweepError(f"--workers {args.workers} is more than 4 per core ({os.cpu_count()} cores here): the runs "
                         "would only compete for the cores, and each worker holds its own interpreter and FMUs in "
                         "memory; give at most " + str(4 * (os.cpu_count() or 1)))
    _no_repeats("--controllers", args.controllers)
    _no_repeats("--schemes", args.schemes)
    _no_repeats("--payload", args.payload)
    _no_repeats("--disturbance", args.disturbance)
    _no_repeats("--h", args.h)
    for item in args.vary:
        _no_repeats(f"--vary {item[0]}", item[1:])
    stops = [("--t-stop", t_stop)] + ([] if args.no_bisect else [("--boundary-t-stop", boundary_t_stop)])
    for option, value in stops:
        if t_settle >= value:
            raise SweepError(f"--t-settle {t_settle:g} s (the start of everything the verdict judges) "
                             f"is not before {option} {value:g} s: the runs would end before the criterion starts "
                             f"and a run with any torque would count as stable; give a --t-settle below {value:g} s "
                             f"or a longer {option}")


def settle_default(default: float, t_stop: float, boundary_t_stop: float | None) -> float:
    """The default ``--t-settle`` kept inside shortened runs: half the shortest run when that is
    before the default (1 s), with a note; the criterion then still applies (an explicit
    ``--t-settle`` at or after a run's end is refused by :func:`check_options`)."""
    shortest = min(t for t in (t_stop, boundary_t_stop) if t is not None)
    if default < shortest:
        return default
    from cosim.experiments.text import terminal_width, wrap

    print(wrap(f"note: runs of {shortest:g} s end before the default --t-settle of {default:g} s; the verdict "
               f"judges from {shortest / 2:g} s on (or from the end of a loop's reference blend-in)", terminal_width()),
          flush=True)
    return shortest / 2


def check_steps(steps, t_stop: float, boundary_t_stop: float, t_settle: float, bisect: bool) -> None:
    """Each grid step leaves at least 4 steps after ``t_settle`` in the runs (the verdict's growth
    criterion compares the second quarter of that window with the last)."""
    from cosim.studies.plan import SweepError

    all_steps = [h for hs in steps.values() for h in hs] if isinstance(steps, dict) else list(steps)
    h_max = max(all_steps)
    for option, value in [("--t-stop", t_stop)] + ([("--boundary-t-stop", boundary_t_stop)] if bisect else []):
        if value - t_settle < 4 * h_max:
            raise SweepError(f"{option} {value:g} s leaves {value - t_settle:g} s after --t-settle {t_settle:g} s, less "
                             f"than 4 steps of the largest h = {h_max:g} s: the verdict would rest on one or two "
                             f"samples; give a {option} of at least {t_settle + 4 * h_max:g} s or smaller steps")


def check_budget(loops, steps, variations, schemes, t_stop: float, recording, max_internal: float,
                 model_spec=None) -> None:
    """The grid's memory and internal steps (:mod:`cosim.commands.budget`), before anything runs;
    ``model_spec``: model identifier -> its spec (default the registry's)."""
    from cosim.commands.budget import RunCost, check
    from cosim.studies.plan import steps_for

    if model_spec is None:
        from cosim.experiments.experiment import model_spec

    costs = []
    for lp in loops:
        hs = steps[lp.key] if isinstance(steps, dict) else steps
        for var in variations:
            params = {"plant": {**dict(lp.plant_parameters), **dict(var.plant_parameters)},
                      "controller": {**dict(lp.controller_parameters), **dict(var.controller_parameters)}}
            mis = {inst: float(params[inst].get("max_internal_step", model_spec(ident).default_max_internal_step))
                   for inst, ident in (("plant", lp.plant), ("controller", lp.controller))}
            for h in hs:
                n = round(steps_for(h, t_stop) / h)
                every = max(1, round(recording.sample / h))
                for scheme in schemes:
                    costs.append(RunCost(f"the {lp.key} run at h = {h:g} s ({var.label}, {scheme})", h, n, mis,
                                         n // every + 2, lp.n_joints + 1))
    check(costs, max_internal)


def studied_controllers(names: list[str] | None) -> list[str]:
    """The controller FMUs (model identifiers) of the ``--controllers`` names (default: every loop)."""
    from cosim import registry

    return [registry.controller(n).identifier for n in (names or LOOP_KEYS)]


def variation_axes(vary: list[list[str]], loops, catalogue=None) -> tuple[dict, list[str]]:
    """The ``--vary`` axes resolved on the studied loops: ``{axis: [(label, values), ...]}`` and notes.

    Raises
    ------
    ParameterError
        A bad name, count or value (with the closest known names), or an axis without values.
    """
    from cosim.errors import ParameterError
    from cosim.experiments.parameters import parse, resolve

    axes: dict[str, list] = {}
    notes: list[str] = []
    for item in vary:
        target, values = item[0], item[1:]
        if not values:
            raise ParameterError(f"--vary {target}: give the values after the name, e.g. --vary controller.L2 40 60")
        if "=" in target:
            raise ParameterError(f"--vary {target!r}: write the name and its values apart, e.g. "
                                 "--vary controller.L2 40 60")
        if target in axes:
            raise ParameterError(f"--vary {target} is given twice; give all its values in one --vary")
        axis = []
        for value in values:
            resolved, axis_notes = resolve([parse(f"{target}={value}")], loops,
                                           *([catalogue] if catalogue is not None else []))
            merged_values: dict[str, dict[str, float]] = {"plant": {}, "controller": {}}
            for per_loop in resolved.values():
                for inst in merged_values:
                    merged_values[inst].update(per_loop[inst])
            axis.append((value, merged_values))
            notes += [n for n in axis_notes if n not in notes]
        axes[target] = axis
    return axes, notes


def settings(args) -> tuple[float, float, object]:
    """The grid's and the boundary search's stop times, and the recording with the verdict's
    thresholds, from the options (their defaults kept inside shortened runs)."""
    from cosim.studies.plan import Recording
    from cosim.studies.sweep import DEFAULT_BOUNDARY_T_STOP, DEFAULT_T_STOP
    from cosim.studies.verdict import Thresholds

    t_stop = DEFAULT_T_STOP if args.t_stop is None else args.t_stop
    boundary_t_stop = DEFAULT_BOUNDARY_T_STOP if args.boundary_t_stop is None else args.boundary_t_stop
    t_settle = args.t_settle
    if t_settle is None:
        t_settle = settle_default(Thresholds().t_settle, t_stop, None if args.no_bisect else boundary_t_stop)
    rec = Recording(thresholds=Thresholds(**{k: v for k, v in (
        ("e_tol", args.e_tol), ("tau_max", args.tau_max), ("t_settle", t_settle),
        ("saturation_tolerance", args.saturation_tolerance)) if v is not None}))
    return t_stop, boundary_t_stop, rec


class Arm:
    """What the study runs on: the paper's 3-link arm, or the robot scenario of ``--robot`` /
    ``--urdf`` (:mod:`cosim.experiments.robot_scenario`), its loops, specs and FMU folder."""

    def __init__(self, args, t_stop: float) -> None:
        self.robot = args.robot is not None or args.urdf is not None
        self.fmu_dir = args.fmu_dir
        if not self.robot:
            bad = [c for c in args.controllers or () if c not in LOOP_KEYS]
            if bad:
                from cosim.studies.plan import SweepError

                raise SweepError(f"--controllers {' '.join(bad)}: designed for a robot arm; give --robot NAME or "
                                 f"--urdf FILE with it, or choose from {', '.join(sorted(LOOP_KEYS))}")
            from cosim.studies.sweep import default_loops

            self.loops = default_loops({LOOP_KEYS[c] for c in args.controllers} if args.controllers else None)
            self.identifiers = [PLANT.identifier, *studied_controllers(args.controllers)]
            self.specs, self.catalogue, self.n = None, None, 3
            return
        import dataclasses

        from cosim.experiments import robot_scenario as rs

        chain = rs.arm_of(args.robot, args.urdf)
        sc = rs.tracking(chain, None, t_stop, rs.controller_identifiers(args.controllers))
        # no payload event: a bisected step rarely has the event's time as a communication point
        self.loops = [dataclasses.replace(lp, events=()) for lp in rs.loops(sc)]
        self.specs, self.n = rs.specs(sc), sc.n
        self.identifiers = list(self.specs)
        self.catalogue = rs.catalogue_of(self.specs, rs.plant_identifier(chain))
        self.fmu_dir = rs.fmu_folder(args.fmu_dir, chain)

    def spec(self, identifier: str):
        """The spec of one of the study's models."""
        from cosim.experiments.experiment import model_spec

        return self.specs[identifier] if self.specs is not None else model_spec(identifier)

    def steps(self):
        """The default grid: :func:`cosim.studies.sweep.default_steps`; for an arm, 8 ms 2^-k down to
        0.25 ms (:data:`ROBOT_STEPS`) for every controller."""
        from cosim.studies.plan import halving_grid
        from cosim.studies.sweep import default_steps

        return halving_grid(*ROBOT_STEPS) if self.robot else default_steps(self.loops)

    def build(self, say):
        """Build (or reuse) the study's FMUs; model identifier -> path."""
        if self.robot:
            from cosim.commands.robot import build

            return build(self.specs, self.fmu_dir, say)
        from cosim.experiments.experiment import build_fmus

        say(f"building the FMUs (cached by spec hash) into {self.fmu_dir}/ ...")
        return build_fmus(self.identifiers, self.fmu_dir)


def grid_steps(args, arm: Arm):
    """The grid of ``--h``, ``--h-range`` or ``--log-range``, else the arm's default."""
    from cosim.studies.plan import halving_grid, log_grid

    if args.h:
        return list(args.h)
    if args.h_range:
        return halving_grid(*args.h_range)
    if args.log_range:
        return log_grid(*args.log_range)
    return arm.steps()


def main(args: argparse.Namespace) -> int:
    """Run the study; see the module docstring for the exit status."""
    import time

    from cosim.commands.fmu_folder import check_fmu_folder
    from cosim.experiments.text import terminal_width, wrap
    from cosim.results.output import OutputFolder
    from cosim.studies.plan import crossed_variations
    from cosim.studies.runner import start_workers

    t_stop, boundary_t_stop, rec = settings(args)
    check_options(args, t_stop, boundary_t_stop, rec.thresholds.t_settle)
    folder = OutputFolder(args.out, "sweep", force=args.force, fmu_dir=args.fmu_dir, keep=("cache/",))
    folder.check()  # before anything starts: a folder the study cannot use is refused now
    arm = Arm(args, max(t_stop, boundary_t_stop))
    check_fmu_folder(arm.fmu_dir, arm.identifiers)
    if args.scheduler is None and (args.workers or os.cpu_count() or 1) > 1:
        start_workers()  # the workers' imports run beside this process's imports and set-up below
    steps = grid_steps(args, arm)
    width = None if args.wide else terminal_width()
    say = lambda text, **_: print(wrap(text, width), flush=True)  # noqa: E731 - every line fits the terminal
    axes, notes = variation_axes(args.vary, arm.loops, arm.catalogue)
    for note in notes:
        say(note)
    dist = [d == "on" for d in args.disturbance] if args.disturbance else [None]
    variations = crossed_variations(args.payload, dist, axes, n_joints=arm.n)
    check_steps(steps, t_stop, boundary_t_stop, rec.thresholds.t_settle, not args.no_bisect)
    check_budget(arm.loops, steps, variations, args.schemes, t_stop, rec, args.max_internal_steps, arm.spec)
    with folder:
        t0 = time.perf_counter()
        fmus = arm.build(say)
        say(f"  ready in {time.perf_counter() - t0:.1f} s")
        study = study_of(args, arm, fmus, steps, variations, rec, t_stop, boundary_t_stop, say)
        if study is None:
            return 130
        written = study.save(args.out, figures=not args.no_figures)
        folder.commit({str(p.relative_to(args.out)): p for p in _flat(written)})
    say("\n" + study.summary(width))
    say(study.timing() + "\n")
    say("written: " + ", ".join(str(p) for p in _flat(written)))
    return 1 if any(not r.ok for r in study.rows) else 0


def study_of(args, arm: Arm, fmus, steps, variations, rec, t_stop: float, boundary_t_stop: float, say):
    """:func:`cosim.studies.sweep.run_sweep` of the options; ``None`` on Ctrl-C (runs kept in the cache)."""
    from cosim.studies.stable_set import DEFAULT_DENSITY
    from cosim.studies.sweep import DEFAULT_RTOL, run_sweep

    n_steps = sum(len(v) for v in steps.values()) if isinstance(steps, dict) else len(steps) * len(arm.loops)
    n_grid = len(variations) * len(args.schemes) * n_steps
    say(f"sweep: {len(arm.loops)} controllers x {len(variations)} variations x {len(args.schemes)} schemes, "
        f"{n_steps} (controller, h) pairs = {n_grid} grid runs, t_stop = {t_stop:g} s, then the stable sets"
        + (" and the predictions" if args.predict else ""))
    try:
        return run_sweep(arm.loops, fmus, steps=steps, t_stop=t_stop, schemes=args.schemes, variations=variations,
                         recording=rec, rtol=DEFAULT_RTOL if args.rtol is None else args.rtol,
                         bisect=not args.no_bisect, predict=args.predict,
                         density=DEFAULT_DENSITY if args.density is None else args.density,
                         boundary_t_stop=boundary_t_stop, workers=args.workers, scheduler=args.scheduler,
                         cache_dir=None if args.no_cache else args.out / "cache",
                         progress=False if args.no_progress else (True if args.progress else None),
                         specs=arm.specs)
    except KeyboardInterrupt:
        say("interrupted; completed runs are in the cache, run the same command again to continue")
        return None


def _flat(written) -> list[Path]:
    out = []
    for v in written.values():
        out += [Path(x) for x in v] if isinstance(v, (list, tuple)) else [Path(v)]
    return out

