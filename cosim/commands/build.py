"""``arnn-cosim build``: generate, compile and package every FMU of the project.

The FMUs (model identifier: where its :class:`~fmu_src.spec.ModelSpec` comes from):

* ``ManipulatorPlant``: ``plant.fmu_spec.manipulator_spec(plant.paper_arm())``
* ``ARNNController``, ``RBFNNController``, ``BacksteppingController``, ``PDController``:
  ``controller.fmu_spec.arnn_spec()``, ``rbfnn_spec()``, ``backstepping_spec()``, ``pd_spec()``

An FMU whose spec hash matches the one already in the output folder is not rebuilt
(``--force`` rebuilds).  Exit status 0 when every FMU was built, 1 otherwise.
"""

from __future__ import annotations

import argparse
import importlib
import time
from collections.abc import Callable
from pathlib import Path

#: (label, module, function name, how to call it) of every FMU the project builds.
TARGETS: tuple[tuple[str, str, str], ...] = (
    ("plant", "plant.fmu_spec", "manipulator_spec"),
    ("ARNN controller", "controller.fmu_spec", "arnn_spec"),
    ("RBFNN controller", "controller.fmu_spec", "rbfnn_spec"),
    ("backstepping controller", "controller.fmu_spec", "backstepping_spec"),
    ("PD controller", "controller.fmu_spec", "pd_spec"),
)


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``build`` arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=Path("build") / "fmus",
                        help="folder for the .fmu files (default: build/fmus)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even when an FMU with the same spec hash is already there")
    parser.add_argument("--keep-sources", type=Path, default=None, metavar="DIR",
                        help="also keep each FMU's generated sources and binary in DIR/<id>/")


def _spec_factory(module_name: str, function_name: str) -> Callable[[], object]:
    module = importlib.import_module(module_name)
    factory = getattr(module, function_name)
    if module_name == "plant.fmu_spec":
        import plant

        return lambda: factory(plant.paper_arm())
    return factory


def main(args: argparse.Namespace) -> int:
    """Build every FMU into ``args.out``; print one line per FMU; 0 if all were built."""
    from fmu_src.package import build_fmu

    missing: list[str] = []
    for label, module_name, function_name in TARGETS:
        try:
            factory = _spec_factory(module_name, function_name)
        except (ImportError, AttributeError) as exc:
            missing.append(f"{label} ({module_name}.{function_name}: {exc})")
            continue
        t0 = time.perf_counter()
        spec = factory()
        keep = None if args.keep_sources is None else args.keep_sources / spec.model_identifier
        path = build_fmu(spec, args.out, build_dir=keep, force=args.force)
        print(f"{spec.model_identifier:24s} {path}  ({time.perf_counter() - t0:.1f} s)")
    if missing:
        print("not built, their spec is not available:")
        for m in missing:
            print(f"  {m}")
        return 1
    return 0
