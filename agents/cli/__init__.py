"""The ``predef`` command line: one module per subcommand, each thin argument parsing that
calls a library function (no module outside this package imports it).

:mod:`agents.cli._base` holds the conventions every subcommand gets (one-line errors with
exit 2, ``--out``/``--overwrite``, ``--quiet``, the provenance record of each run directory);
:mod:`agents.cli.arguments` the checked argument types. ``python -m agents.cli`` is the same
as ``predef``.
"""

from agents.cli._base import COMMANDS, SUBCOMMAND_MODULES, build_parser, command, main

__all__ = ["main", "build_parser", "command", "COMMANDS", "SUBCOMMAND_MODULES"]
