"""The ``brdfactor`` command line: one module per subcommand, each defining
``register(subparsers)`` that adds its parser and sets ``func``, and listed with its
one-line help in :data:`brdfactor.cli.main.COMMANDS` (the overview imports no module).
The light subcommands' modules import argparse only; their work is in
:mod:`brdfactor.cli._commands`, imported when they run."""
