"""Write the scenario trajectories of one git commit to a small ``.npz`` file, the fixture of
``test_runtime_scenarios.py``.

Usage::

    python tests/fmu_src/make_scenario_reference.py [--commit 5d66484] [--out FILE]

The commit's tree is exported with ``git archive`` into a temporary folder and a Python child
process runs there (``PYTHONPATH`` = that tree, the current interpreter and its installed
packages), so the FMUs are generated, compiled and co-simulated by that commit's code alone.
Every run of the paper's scenarios (``fig4``, ``fig5``, ``baselines``: ARNN with and without the
disturbance, RBFNN, backstepping, PD) is co-simulated for the scenario's full ``t_stop`` at its
``h`` and ``record_every`` with the scenario record list; every 100th recorded row (every
0.1 s at the defaults) and the last one are kept.  The file holds, per run key, ``<key>.time``
and ``<key>.<signal>`` arrays, and ``commit`` / ``settings`` strings.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "data" / "scenario_reference.npz"
#: Keep every KEEP-th recorded row (and the last).
KEEP = 100

_CHILD = r"""
import json, sys
import numpy as np
from cosim.experiment import build_fmus, identifiers_of, run_cosim
from cosim.scenarios import SCENARIOS

out, commit, keep, fmu_dir = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
scenarios = [SCENARIOS[name] for name in ("fig4", "fig5", "baselines")]
fmus = build_fmus(identifiers_of(scenarios), fmu_dir)
data, settings, done = {}, {}, set()
for sc in scenarios:
    for run in sc.runs:
        if run.key in done:
            continue
        done.add(run.key)
        res = run_cosim(run, sc, fmus, stepper="fast", progress=False)
        assert res.complete, (run.key, res.divergence)
        rows = sorted(set(range(0, len(res), keep)) | {len(res) - 1})
        data[f"{run.key}.time"] = res.time[rows]
        for name in res.names:
            data[f"{run.key}.{name}"] = np.asarray(res[name])[rows]
        settings[run.key] = {"scenario": sc.name, "h": sc.h, "t_stop": sc.t_stop,
                             "record_every": sc.record_every, "keep": keep,
                             "signals": list(res.names)}
        print(run.key, "done", flush=True)
np.savez_compressed(out, commit=np.array(commit), settings=np.array(json.dumps(settings)), **data)
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", default="5d66484")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    repo = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=HERE, check=True,
                          capture_output=True, text=True).stdout.strip()
    full = subprocess.run(["git", "rev-parse", args.commit], cwd=repo, check=True,
                          capture_output=True, text=True).stdout.strip()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="scenario-reference-") as tmp:
        tree = Path(tmp) / "tree"
        tree.mkdir()
        archive = Path(tmp) / "tree.tar"
        subprocess.run(["git", "archive", "--format=tar", "-o", str(archive), full], cwd=repo, check=True)
        with tarfile.open(archive) as tf:
            tf.extractall(tree)
        subprocess.run([sys.executable, "-c", _CHILD, str(args.out.resolve()), full, str(KEEP),
                        str(Path(tmp) / "fmus")], cwd=tree, check=True,
                       env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"})
    print(json.dumps({"commit": full, "out": str(args.out)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
