"""The ``arnn-cosim`` command line: one module per subcommand, :mod:`.cli` dispatches.

Every subcommand module exposes ``configure(parser)`` and ``main(args) -> int`` and keeps its
top-level imports light, so ``arnn-cosim --help`` loads no CasADi or FMPy.
"""
