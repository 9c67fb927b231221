"""``arnn-cosim build``: generate, compile and package every FMU of the project.

The FMUs are the models of :mod:`cosim.registry` (the plant and the four controllers), each
built from its spec builder with the paper's values.  An FMU whose spec hash matches the one
already in the output folder is not rebuilt (``--force`` rebuilds).  Exit status 0 when every
FMU was built, 1 otherwise.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``build`` arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=Path("build") / "fmus",
                        help="folder for the .fmu files (default: build/fmus)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even when an FMU with the same spec hash is already there")
    parser.add_argument("--keep-sources", type=Path, default=None, metavar="DIR",
                        help="also keep each FMU's generated sources and binary in DIR/<id>/")


def main(args: argparse.Namespace) -> int:
    """Build every FMU into ``args.out``; print one line per FMU; 0 if all were built."""
    from cosim.registry import MODELS
    from fmu_src.package import build_fmu

    missing: list[str] = []
    for entry in MODELS.values():
        t0 = time.perf_counter()
        try:
            spec = entry.spec()
        except (ImportError, AttributeError) as exc:
            missing.append(f"{entry.label} ({entry.builder}: {exc})")
            continue
        keep = None if args.keep_sources is None else args.keep_sources / spec.model_identifier
        path = build_fmu(spec, args.out, build_dir=keep, force=args.force)
        print(f"{spec.model_identifier:24s} {path}  ({time.perf_counter() - t0:.1f} s)")
    if missing:
        print("not built, their spec is not available:")
        for m in missing:
            print(f"  {m}")
        return 1
    return 0
