"""The work of the subcommands whose parsers are declared without it: their modules in
:mod:`brdfactor.cli` declare the arguments (importing argparse only) and name
``brdfactor.cli._commands.NAME:run``, imported when the command runs (:func:`~brdfactor.cli._parser.runs`),
so that ``brdfactor NAME --help`` and a usage error load no numpy."""
