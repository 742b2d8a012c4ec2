"""Helpers of the command line's parsers that import nothing of brdfactor, so that a
parser (``brdfactor --help``, ``brdfactor eval --help``) is built with no numpy loaded:
one-line usage errors, and a subcommand's ``func`` imported when it runs."""
from __future__ import annotations

import importlib


def one_line_errors(parser):
    """Make *parser* report a usage error in one line (``PROG: error: MSG (see PROG
    --help)``, exit 2) instead of the usage block. -> *parser*."""
    def error(message):
        parser.exit(2, f"{parser.prog}: error: {message} (see {parser.prog} --help)\n")

    parser.error = error
    return parser


def runs(target: str):
    """The ``func`` (``set_defaults(func=...)``) of a subcommand whose work lives in
    another module, named ``"package.module:function"``: that module is imported when the
    command runs, not when its parser is built, so that the command's ``--help`` and its
    usage errors load no numpy (``brdfactor eval --help`` in a tenth of a second)."""
    module, _, name = target.partition(":")

    def func(args):
        return getattr(importlib.import_module(module), name)(args)

    func.target = target
    return func
