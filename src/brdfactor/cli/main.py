"""Entry point of the ``brdfactor`` command.

Subcommands are discovered from the modules of :mod:`brdfactor.cli`; each defines
``register(subparsers)``. User errors (:class:`~brdfactor.errors.BRDFactorError`,
``OSError`` such as a missing file or a full disk, ``MemoryError``) print one line and
exit with status 2; there is never a traceback for them.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from .._version import __version__
from ..errors import BRDFactorError
from ._options import one_line_errors


def commands() -> list:
    """The subcommand modules of :mod:`brdfactor.cli` (each defines ``register``), by name."""
    pkg = importlib.import_module("brdfactor.cli")
    return [info.name for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name)
            if info.name != "main" and not info.name.startswith("_") and info.name != "tests"]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``brdfactor`` parser with every subcommand, or with *only* one of them (a
    command's run needs only its own module: the others are not even imported)."""
    parser = one_line_errors(argparse.ArgumentParser(
        prog="brdfactor",
        description="Homomorphic factorization of BRDFs into small positive texture maps "
                    "(McCool, Ang & Ahmad 2001), with real-time rendering and evaluation."))
    parser.add_argument("--version", action="version", version=f"brdfactor {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in ([only] if only else commands()):
        mod = importlib.import_module(f"brdfactor.cli.{name}")
        if hasattr(mod, "register"):
            mod.register(sub)
    for p in sub.choices.values():  # usage errors of every subcommand: one line too
        one_line_errors(p)
    return parser


def _command(argv) -> str | None:
    """The subcommand named in *argv*, when it is one (else None: build the whole parser)."""
    words = [a for a in argv if not a.startswith("-")]
    return words[0] if words and words[0] in commands() else None


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        rc = args.func(args)
        return int(rc or 0)
    except BRDFactorError as exc:
        print(f"brdfactor {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `brdfactor info X | head`: not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:  # the environment (missing file, full disk, permissions), not a bug
        name = f"{exc.filename}: " if exc.filename else ""
        print(f"brdfactor {args.command}: error: {name}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"brdfactor {args.command}: error: out of memory; try smaller inputs or options",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"brdfactor {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
