"""The ``arnn-cosim`` command line.

Each subcommand lives in the package that owns its work; this module only
dispatches.  A subcommand module exposes ``configure(parser)`` (add its
arguments to an :class:`argparse.ArgumentParser`) and ``main(args) -> int``.
Only the chosen subcommand's module is imported, and each keeps its top-level
imports light (CasADi, FMPy and the like inside ``main``), so ``arnn-cosim
--help`` is fast; importing this module has no side effects.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> (module implementing it, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "verify": ("cosim.commands.verify", "check Properties 1-3 of the derived and the printed manipulator models"),
    "build": ("cosim.commands.build", "generate, compile and package the FMUs into build/fmus/"),
    "run": ("cosim.commands.run", "run the paper's scenarios: results, metric table and figures"),
    "sweep": ("cosim.commands.sweep", "step-size sensitivity study: convergence order, stability boundary, tables and plots"),
    "claims": ("cosim.commands.claims", "the paper's claims under every defensible reading: verdicts and what they depend on"),
    "export-ssp": ("cosim.commands.export_ssp", "write the coupled plant and ARNN controller as an SSP 1.0 file"),
}


def version() -> str:
    """The installed package's version: the one number in ``pyproject.toml``, read from its metadata."""
    from importlib import metadata

    try:
        return metadata.version("arnn-cosim")
    except metadata.PackageNotFoundError:
        return "unknown (not installed: run 'bash setup.sh --install-only')"


def _parser(chosen: str | None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arnn-cosim",
        description="ARNN robot controller and manipulator plant as FMI 2.0 co-simulation components.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of an error (errors are one line without it)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        sp.set_defaults(_module=module_name)
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="print the traceback of an error")
        # Only the chosen subcommand's module is imported and asked for its
        # arguments: one subcommand's heavy or broken import never stops another.
        if name == chosen:
            importlib.import_module(module_name).configure(sp)
    return parser


#: Exit statuses: a run diverged, a usage/configuration/input error, an output/environment error,
#: an internal error (a bug), Ctrl-C, the reader of the output went away (``| head``: 128 + SIGPIPE,
#: as a program that SIGPIPE ends).
DIVERGED, USAGE, ENVIRONMENT, INTERNAL, INTERRUPTED, BROKEN_PIPE = 1, 2, 3, 70, 130, 141


def stdout_closed() -> bool:
    """Whether the reader of standard output has gone away (``arnn-cosim run | head -1``)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return False
    try:
        import select

        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(ev & select.POLLERR for _, ev in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll here: assume it was standard output
        return True


def _quiet_stdout() -> None:
    """Point standard output at the null device, so that the interpreter's last flush of what
    could not be written does not print a second broken-pipe message."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (AttributeError, OSError, ValueError):
        pass


def exit_status(exc: BaseException) -> int:
    """The exit status of an exception that ends a command (see :data:`USAGE` and the others)."""
    from fmu_src.errors import ArnnCosimError

    if isinstance(exc, KeyboardInterrupt):
        return INTERRUPTED
    if isinstance(exc, ArnnCosimError):
        return exc.exit_status
    if isinstance(exc, OSError):
        return ENVIRONMENT
    return INTERNAL


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; return its exit status.

    Every error the project raises ends the command with one line on stderr, ``arnn-cosim
    <command>: <what was wrong and what to do>``, and the status of :func:`exit_status`; an
    unexpected exception is reported as a bug (status 70).  ``--debug`` adds the traceback.
    Ctrl-C, wherever it lands, ends with status 130; a reader of the output that goes away
    (``| head -1``) ends the command quietly with status 141.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    prog = f"arnn-cosim {chosen}" if chosen in SUBCOMMANDS else "arnn-cosim"
    try:
        args = _parser(chosen).parse_args(argv)
        module = importlib.import_module(args._module)
        return int(module.main(args) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        if not stdout_closed():
            raise
        _quiet_stdout()  # the reader wanted no more (| head): end quietly, as a SIGPIPE would
        return BROKEN_PIPE
    except Exception as exc:  # noqa: BLE001 - every exception becomes one line and a status
        status = exit_status(exc)
        if debug:
            import traceback

            traceback.print_exc()
        text = str(exc).strip() or type(exc).__name__
        if status == INTERNAL:
            text = (f"internal error {type(exc).__name__}: {text} (this is a bug; rerun with --debug "
                    "for the traceback and report it)")
        elif isinstance(exc, OSError) and not hasattr(exc, "exit_status"):
            text = f"{text} (check the path, its permissions and the free space)"
        print(f"{prog}: {text}", file=sys.stderr)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
