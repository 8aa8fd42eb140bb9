"""One module per ``graspbridge`` subcommand, found by ``bridge.cli`` at start-up.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``configure(parser)`` to add its
arguments, and ``run(args) -> int``. A module imports heavy things (SDKs, the simulation) inside
``run`` so that ``graspbridge --help`` stays fast and works without the SDKs.
"""
