"""Wall time of the step-size study on this tree beside an earlier commit's, measured side by side.

Usage::

    python benchmarks/sweep_versus_baseline.py [--baseline 5d66484] [--repeat 3] [--workers 2]
                                               [--full]
    python benchmarks/sweep_versus_baseline.py --smoke   # PD only, two steps of 0.04 s runs, once (CI)

``--smoke`` runs every part once on a study of two 0.04 s PD runs per scheme with one worker
(the baseline's FMUs are built in its worktree first, about half a minute); when the baseline
revision is not in the repository (a shallow clone) it compares ``HEAD`` with itself and says so.

The earlier commit is checked out into a temporary git worktree (detached) and run from there
with this environment's Python (``PYTHONPATH`` puts its packages first; the script checks that
they are imported from the worktree).  Both trees build their own FMUs into their own folders
first (not timed).  Then, ``--repeat`` times, alternately (baseline first in odd rounds, this
tree first in even ones, so a drift of the machine's load hits both alike), each tree runs
``arnn-cosim sweep`` with the same arguments, ``--no-cache --no-figures --workers W``, into its
own output folder, timed by the wall clock around the process.

The compared study is the default one's grid (``--no-bisect``): the four paper controllers
(``arnn backstepping pd rbfnn``), both schemes, the default steps (4 ms 2^-k down to 15.6 us,
3.9 us for the ARNN), 2 s runs.  Both commits run the same runs there (checked: the same number
of rows in ``table.csv``), so the ratio measures the cost of the same work.  The RBFNN's law
changed in between (it learns now: 375 weights), so this tree does more work in its runs;
``--controllers arnn backstepping pd`` compares the laws that did not change.  With
``--full`` the two default studies (with their bisections) are timed too; they differ in what
they do (this tree's boundary search runs 10 s, to a tighter bracket, and its verdict checks the
torque), so that ratio is printed for information only; so is a third, with this tree's boundary
search set to 5d66484's (``--boundary-t-stop 2 --rtol 0.02``), where what still differs is the
verdict (the torque and growth criteria) and with it a few bisection runs.

Python compiles every module again in every process when ``PYTHONDONTWRITEBYTECODE`` is set
(as on the machine these figures come from); ``--bytecode`` unsets it for both trees, so that
the warm-up run writes the caches the timed runs then read, as an ordinary installation does.

The last line is::

    grid study: baseline X s, this tree Y s (medians of R), ratio Y / X = Z
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("arnn", "backstepping", "pd", "rbfnn")
#: Whether the timed processes may write byte-code caches (``--bytecode``).
BYTECODE = False
#: 5d66484's boundary search (2 s runs, a 2 % bracket), given to this tree for the like-for-like
#: full study; its verdict still checks the torque and the growth, so the run counts differ a little.
BASELINE_BOUNDARY = ("--boundary-t-stop", "2", "--rtol", "0.02")
#: The CLI entry point of a tree: ``cosim.commands.cli`` since the layout change, ``cosim.cli``
#: before it (chosen by the files, not by trying imports: an import missing from the old tree
#: would be found in this tree's editable install).
_MAIN = ("import importlib, sys\n"
         "main = importlib.import_module(sys.argv[1]).main\n"
         "raise SystemExit(main(sys.argv[2:]))\n")


def _cli_module(tree: Path) -> str:
    return "cosim.commands.cli" if (tree / "cosim" / "commands" / "cli.py").exists() else "cosim.cli"


def _run(tree: Path, args: list[str], out: Path) -> tuple[float, int]:
    """``arnn-cosim sweep args`` in ``tree``; (wall seconds, rows of table.csv)."""
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    if BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    cmd = [sys.executable, "-c", _MAIN, _cli_module(tree), "sweep", *args, "--out", str(out),
           "--fmu-dir", str(tree / "build" / "fmus")]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"sweep in {tree} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    with open(out / "table.csv", newline="") as fh:
        rows = sum(1 for _ in csv.DictReader(fh))
    return wall, rows


def _check_imports(tree: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(tree))
    code = "import cosim, fmu_src, plant, controller; print(cosim.__file__)"
    where = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                           capture_output=True, text=True).stdout.strip()
    if not Path(where).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"{tree}: cosim was imported from {where}, not from the tree")


def _measure(trees: dict[str, Path], args: list[str], repeat: int, tmp: Path, label: str,
             tree_only: tuple[str, ...] = ()) -> dict[str, float]:
    """Median wall times of ``args`` on both trees, alternately; ``tree_only`` is added for this
    tree alone."""
    walls: dict[str, list[float]] = {name: [] for name in trees}
    rows: dict[str, int] = {}
    for r in range(repeat):
        order = list(trees) if r % 2 == 0 else list(reversed(trees))
        for name in order:
            out = tmp / f"{label}-{name}-{r}"
            wall, n = _run(trees[name], [*args, *(tree_only if name == "this tree" else ())], out)
            shutil.rmtree(out, ignore_errors=True)
            walls[name].append(wall)
            rows[name] = n
            print(f"  {label} round {r + 1}: {name:9s} {wall:8.2f} s, {n} runs", flush=True)
    med = {name: statistics.median(w) for name, w in walls.items()}
    med["rows_baseline"], med["rows_tree"] = rows["baseline"], rows["this tree"]
    return med


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="5d66484", help="git revision to compare with")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="also time both default studies")
    ap.add_argument("--bytecode", action="store_true",
                    help="let both trees cache their byte code (Python's default; this unsets "
                         "PYTHONDONTWRITEBYTECODE, which some machines set, for the timed runs)")
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS,
                    help="the study's controllers (default: the four paper controllers)")
    ap.add_argument("--smoke", action="store_true",
                    help="PD only, two steps of 0.04 s runs per scheme, one worker, once: every part in seconds "
                         "(figures not meaningful)")
    args = ap.parse_args(argv)
    global BYTECODE
    BYTECODE = args.bytecode
    if args.repeat < 1 or args.workers < 1:
        ap.error("--repeat and --workers must be >= 1")
    grid_steps = ["--no-bisect"]
    if args.smoke:
        args.controllers, args.repeat, args.workers, args.full = ["pd"], 1, 1, False
        grid_steps = ["--no-bisect", "--h", "4e-3", "2e-3", "--t-stop", "0.04"]
        known = subprocess.run(["git", "cat-file", "-e", f"{args.baseline}^{{commit}}"], cwd=ROOT,
                               capture_output=True).returncode == 0
        if not known:
            print(f"smoke: revision {args.baseline} is not in this repository (a shallow clone?); "
                  "comparing HEAD with itself")
            args.baseline = "HEAD"
    print("load average:", " ".join(f"{x:.2f}" for x in os.getloadavg()), f"({os.cpu_count()} cores)")
    with tempfile.TemporaryDirectory(prefix="sweep-baseline-") as tmp_name:
        tmp = Path(tmp_name)
        base = tmp / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base), args.baseline],
                       cwd=ROOT, check=True)
        try:
            trees = {"baseline": base, "this tree": ROOT}
            for tree in trees.values():
                _check_imports(tree)
            common = ["--no-cache", "--no-figures", "--no-progress", "--workers", str(args.workers)]
            grid = ["--controllers", *args.controllers, *grid_steps, *common]
            warm = ["--controllers", *args.controllers, "--no-bisect", "--h", "4e-3", "--t-stop",
                    "0.04", *common]
            for name, tree in trees.items():  # builds the FMUs (not timed)
                _run(tree, warm, tmp / f"warm-{name}")
            results = {"grid study": _measure(trees, grid, args.repeat, tmp, "grid")}
            if args.full:
                full = ["--controllers", *args.controllers, *common]
                results["full default studies (different work)"] = _measure(
                    trees, full, args.repeat, tmp, "full")
                results["full studies, this tree at the baseline's boundary search"] = _measure(
                    trees, full, args.repeat, tmp, "full-same", BASELINE_BOUNDARY)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           check=False)
    keys = {"grid study": "grid", "full default studies (different work)": "full",
            "full studies, this tree at the baseline's boundary search": "full_same"}
    for label in reversed(list(results)):
        m = results[label]
        if label == "grid study" and m["rows_baseline"] != m["rows_tree"]:
            raise SystemExit(f"the grid studies ran {m['rows_baseline']} and {m['rows_tree']} runs")
        k = keys[label]
        print(f"figures: {k}_baseline_s = {m['baseline']:.2f}, {k}_tree_s = {m['this tree']:.2f}, "
              f"{k}_ratio = {m['this tree'] / m['baseline']:.2f}, {k}_runs_baseline = {m['rows_baseline']}, "
              f"{k}_runs_tree = {m['rows_tree']}, repeat = {args.repeat}, workers = {args.workers}")
        print(f"{label}: baseline {m['baseline']:.2f} s, this tree {m['this tree']:.2f} s "
              f"(medians of {args.repeat}; {m['rows_baseline']} / {m['rows_tree']} runs), "
              f"ratio {m['this tree'] / m['baseline']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
