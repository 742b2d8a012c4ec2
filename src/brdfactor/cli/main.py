"""Entry point of the ``brdfactor`` command.

Subcommands are discovered from the modules of :mod:`brdfactor.cli`; each defines
``register(subparsers)``. A command imports its own module only (``brdfactor eval ...``
never loads the fit or the renderer), and the overview (``brdfactor``, ``brdfactor
--help``) imports none: it lists :data:`COMMANDS`, so that it starts in a few hundredths
of a second (the modules import numpy, most of them scipy, the fit or the renderer).

User errors (:class:`~brdfactor.errors.BRDFactorError`, ``OSError`` such as a missing
file or a full disk, ``MemoryError``) print one line and exit with status 2; there is
never a traceback for them.
"""
from __future__ import annotations

import argparse
import atexit
import importlib
import os
import pkgutil
import sys
import threading

from .._version import __version__
from ..errors import BRDFactorError
from ._parser import one_line_errors

#: the subcommands (the module ``brdfactor.cli.NAME`` of each) and their one-line help in
#: the overview (``brdfactor --help``), which imports none of them; each module's
#: ``register`` gives its parser the same help text (src/brdfactor/cli/tests/test_startup.py
#: checks that this table and the modules agree: a new subcommand is added to both)
COMMANDS = {
    "batch": "evaluate methods at equal storage over whole databases (parallel, resumable)",
    "bench": "run a benchmark and write its figures as JSON",
    "demo": "fit the default material, render it, write out/demo/",
    "directions": "write direction pairs (random or the MERL grid) to an .npz",
    "eval": "evaluate a source (or factor file) at given or drawn directions",
    "export": "export a factor file as a WGSL or GLSL shader with its textures",
    "fit": "factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001)",
    "info": "describe a source or factor file",
    "render": "render a factor file or any BRDF source on a mesh (PNG)",
    "report": "fit, compare and write an HTML results report",
    "sources": "list file formats, analytic models and presets",
    "view": "interactive real-time viewer of factor files (and other sources)",
}


def commands() -> list:
    """The subcommand modules of :mod:`brdfactor.cli` (each defines ``register``), by name."""
    pkg = importlib.import_module("brdfactor.cli")
    return [info.name for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name)
            if info.name != "main" and not info.name.startswith("_") and info.name != "tests"]


def _root_parser():
    """The ``brdfactor`` parser without its subcommands, and the subparsers action."""
    parser = one_line_errors(argparse.ArgumentParser(
        prog="brdfactor",
        description="Homomorphic factorization of BRDFs into small positive texture maps "
                    "(McCool, Ang & Ahmad 2001), with real-time rendering and evaluation."))
    parser.add_argument("--version", action="version", version=f"brdfactor {__version__}")
    return parser, parser.add_subparsers(dest="command", metavar="COMMAND")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``brdfactor`` parser with every subcommand, or with *only* one of them (a
    command's run needs only its own module: the others are not even imported)."""
    parser, sub = _root_parser()
    for name in ([only] if only else commands()):
        mod = importlib.import_module(f"brdfactor.cli.{name}")
        if hasattr(mod, "register"):
            mod.register(sub)
    for p in sub.choices.values():  # usage errors of every subcommand: one line too
        one_line_errors(p)
    return parser


def overview_parser() -> argparse.ArgumentParser:
    """The parser of ``brdfactor`` without a command (its ``--help``, ``--version``, a
    usage error): every subcommand listed with its :data:`COMMANDS` help, none imported.
    Its help is :func:`build_parser`'s, in a fraction of the time."""
    parser, sub = _root_parser()
    for name, text in COMMANDS.items():
        one_line_errors(sub.add_parser(name, help=text))
    return parser


def _command(argv) -> str | None:
    """The subcommand named in *argv*, when it is one (else None: the overview parser)."""
    words = [a for a in argv if not a.startswith("-")]
    return words[0] if words and words[0] in COMMANDS else None


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = _command(argv)
    parser = build_parser(command) if command else overview_parser()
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


def fast_exit(rc: int) -> None:
    """End the process with status *rc* without the interpreter's teardown.

    Finalising the modules of the scientific stack at exit costs 60–90 ms here (numpy,
    SciPy and brdfactor's own: measured 80 ms after ``import brdfactor.api`` against 6 ms
    without), on every command. Everything the command wrote is closed by then (outputs
    are written atomically and closed before the command returns), so the exit handlers
    are run, stdout and stderr flushed, and the process ends with :func:`os._exit`. While
    a non-daemon thread still runs, the ordinary exit (which waits for it) is taken.
    """
    others = [t for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon]
    if any(t.is_alive() for t in others):
        sys.exit(rc)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can be written
            pass
    os._exit(rc)


def entry() -> None:
    """The ``brdfactor`` console command: :func:`main`, then :func:`fast_exit`. Usage
    errors, ``--help`` and ``--version`` (argparse's ``SystemExit``) exit as usual."""
    fast_exit(main())


if __name__ == "__main__":  # pragma: no cover
    entry()
