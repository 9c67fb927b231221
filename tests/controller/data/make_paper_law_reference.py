"""Compute the paper-law reference values with the controller code of commit 5d66484.

The file ``paper_law_5d66484.npz`` beside this script holds the outputs of the
ARNN, PD and exact-model backstepping laws of commit 5d66484 (before the
servo-rate parameters existed) on seeded random inputs, and a short closed loop
of each against the plant.  ``tests/controller/test_controller_servo.py``
checks that today's laws with their default parameters give the same values,
bit for bit.  Regenerate (from the repository root) with

    .venv/bin/python tests/controller/data/make_paper_law_reference.py

which extracts the tree of 5d66484 into a temporary folder with ``git archive``
and runs :func:`compute` there, in a fresh interpreter that imports only that tree.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

COMMIT = "5d66484"
HERE = Path(__file__).resolve().parent
OUT = HERE / f"paper_law_{COMMIT}.npz"
SEED = 20260512
N_SAMPLES = 40
LOOP_H = 1e-5
LOOP_STEPS = 3000
RECORD_EVERY = 50
CONTROLLERS = ("ARNNController", "PDController", "BacksteppingController")


def samples(n_weights: int):
    """Seeded (t, x, q, qd) samples; weights of the size the paper's run reaches (|W| <= 2)."""
    rng = np.random.default_rng(SEED)
    t = rng.uniform(0.0, 10.0, N_SAMPLES)
    x = rng.uniform(-2.0, 2.0, (N_SAMPLES, n_weights))
    q = rng.uniform(-1.5, 1.5, (N_SAMPLES, 3))
    qd = rng.uniform(-2.0, 2.0, (N_SAMPLES, 3))
    return t, x, q, qd


def compute(weights_of) -> dict[str, np.ndarray]:
    """The values the test compares: ``weights_of(n_states)`` says how many states are weights."""
    import controller
    from controller.fmu_spec import arnn_spec, backstepping_spec, pd_spec
    try:
        from cosim.master.reference import SampledReference
    except ImportError:  # the tree of 5d66484, before cosim was grouped into subpackages
        from cosim.reference import SampledReference
    from plant.fmu_spec import manipulator_spec

    specs = {"ARNNController": arnn_spec(), "PDController": pd_spec(),
             "BacksteppingController": backstepping_spec()}
    out = {"source_is_tree": np.array(Path(controller.__file__).resolve().parent.parent == Path.cwd().resolve())}
    for name, spec in specs.items():
        p = np.array([v.start for v in spec.parameters if v.name in _paper_names(name)])
        n_x = len(spec.states)
        nw = weights_of(n_x) if name == "ARNNController" else 0
        t, x, q, qd = samples(max(nw, 1))
        ys, xds = [], []
        for k in range(N_SAMPLES):
            xk = np.zeros(n_x)
            xk[:nw] = x[k, :nw]
            xk[nw:] = np.asarray(spec.initial_state(_full_p(spec, p))).ravel()[nw:]
            u = np.concatenate([q[k], qd[k]])
            ys.append(np.asarray(spec.output(t[k], xk, u, _full_p(spec, p))).ravel())
            xds.append(np.asarray(spec.ode(t[k], xk, u, _full_p(spec, p))).ravel()[:nw])
        out[f"{name}/y"] = np.array(ys)
        out[f"{name}/xdot"] = np.array(xds)
        ref = SampledReference({"plant": manipulator_spec(), "controller": spec},
                               [f"controller.tau[{i}] -> plant.tau[{i}]" for i in (1, 2, 3)]
                               + [f"plant.q[{i}] -> controller.q[{i}]" for i in (1, 2, 3)]
                               + [f"plant.qd[{i}] -> controller.qd[{i}]" for i in (1, 2, 3)],
                               jit=False, chunk=LOOP_STEPS)
        record = [f"plant.{v}[{i}]" for v in ("q", "qd") for i in (1, 2, 3)] + [
            f"controller.tau[{i}]" for i in (1, 2, 3)]
        if name == "ARNNController":
            record += [f"controller.W_norm_{b}" for b in "MCGF"]
        res = ref.run(h=LOOP_H, t_stop=LOOP_H * LOOP_STEPS, record=record, record_every=RECORD_EVERY)
        out[f"{name}/loop"] = np.array([res[r] for r in record])
    return out


def _paper_names(controller: str) -> set[str]:
    """FMU names of the parameters commit 5d66484 had (the servo parameters came later)."""
    from controller.parameters import table

    servo = {"command_filter", "filter_omega", "filter_zeta", "projection", "W_max_M", "W_max_C",
             "W_max_G", "W_max_F", "projection_tolerance", "saturation", "tau_max"}
    n, m = 3, (5 if controller == "ARNNController" else 1)
    return {name for d in table(controller) if d.name not in servo for name in d.fmu_names(n, m)}


def _full_p(spec, p_paper: np.ndarray) -> np.ndarray:
    """The spec's parameter vector: the paper's values, the servo parameters at their defaults."""
    names = _paper_names(spec.model_identifier)
    it = iter(p_paper)
    return np.array([next(it) if v.name in names else v.start for v in spec.parameters])


def main() -> None:
    root = Path(subprocess.check_output(["git", "rev-parse", "--show-toplevel"], cwd=HERE, text=True).strip())
    with tempfile.TemporaryDirectory(prefix="paper_law_") as tmp:
        archive = Path(tmp) / "tree.tar"
        subprocess.run(["git", "archive", "--format=tar", "-o", str(archive), COMMIT], cwd=root, check=True)
        with tarfile.open(archive) as tf:
            tf.extractall(Path(tmp) / "tree", filter="data")
        code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import numpy as np; "
                "import make_paper_law_reference as g; "
                f"np.savez_compressed({str(OUT)!r}, **g.compute(lambda n_x: n_x))")
        env = dict(os.environ, PYTHONPATH=str(Path(tmp) / "tree"))
        subprocess.run([sys.executable, "-c", code], cwd=Path(tmp) / "tree", env=env, check=True)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
