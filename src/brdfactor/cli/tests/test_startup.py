"""The command line starts fast: the overview (``brdfactor``, ``brdfactor --help``) imports
no subcommand module, the light subcommands build their parsers without numpy, and
``brdfactor eval`` of a model spec never loads scipy. Each check runs in a fresh
interpreter (this one has imported everything already)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from brdfactor.cli.main import COMMANDS, build_parser, commands, overview_parser

#: subcommands whose parser (``--help``, usage errors) is built from argparse alone: their
#: work is in :mod:`brdfactor.cli._commands`, imported when they run
LIGHT = ("directions", "eval", "export", "info", "sources")


def _subcommand_helps(parser) -> dict:
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return {a.dest: a.help for a in sub._choices_actions}


def _loaded(statement: str, modules) -> list:
    code = (f"import json, sys\n{statement}\n"
            f"print(json.dumps(sorted(m for m in {list(modules)!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_overview_table_is_each_modules_own_help():
    """COMMANDS lists every subcommand module with the help its ``register`` gives (change both)."""
    assert sorted(COMMANDS) == commands()
    assert _subcommand_helps(build_parser()) == COMMANDS


def test_the_overview_prints_what_the_whole_parser_prints():
    assert overview_parser().format_help() == build_parser().format_help()
    assert overview_parser().format_usage() == build_parser().format_usage()


def test_brdfactor_help_imports_no_subcommand_and_no_numpy():
    statement = ("from brdfactor.cli.main import main\n"
                 "try:\n    main(['--help'])\nexcept SystemExit:\n    pass")
    heavy = ["numpy", "scipy", "tqdm"] + [f"brdfactor.cli.{name}" for name in COMMANDS]
    assert _loaded(statement, heavy) == []


@pytest.mark.parametrize("name", LIGHT)
def test_a_light_subcommands_parser_imports_no_numpy(name):
    statement = f"from brdfactor.cli.main import build_parser\nbuild_parser({name!r})"
    assert _loaded(statement, ["numpy", "scipy", "brdfactor.cli._commands"]) == []


def test_import_brdfactor_imports_no_numpy():
    assert _loaded("import brdfactor", ["numpy", "scipy", "tqdm", "brdfactor.registry"]) == []


def test_eval_of_a_model_spec_loads_no_scipy(tmp_path):
    """The models need no scipy (their erfc is numpy's), so `brdfactor eval MODEL` (every
    model module discovered) leaves scipy out: a third of a second of its start."""
    out = tmp_path / "f.npz"
    statement = ("from brdfactor.cli.main import main\n"
                 f"assert main(['eval', 'beckmann:alpha=0.2', '--pairs', '100', '-o', {str(out)!r}]) == 0")
    assert _loaded(statement, ["scipy", "brdfactor.factor.fit", "brdfactor.evaluation"]) == []
    assert out.is_file()


def test_a_light_subcommand_runs_its_work_module():
    args = build_parser("sources").parse_args(["sources"])
    assert args.func.target == "brdfactor.cli._commands.sources:run"


def _run_exit(body: str):
    code = "import atexit, sys, threading, time\nfrom brdfactor.cli.main import fast_exit\n" + body
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_the_fast_exit_flushes_everything_and_runs_the_exit_handlers():
    """fast_exit skips the interpreter's teardown, not the output: buffered stdout and
    stderr arrive whole, atexit handlers run (last registered first), the status is kept."""
    out = _run_exit("atexit.register(lambda: print('first registered'))\n"
                    "atexit.register(lambda: print('last registered'))\n"
                    "print('x' * 200000, end='')\nprint('to stderr', file=sys.stderr, end='')\nfast_exit(3)\n")
    assert out.returncode == 3
    assert out.stdout == "x" * 200000 + "last registered\nfirst registered\n"
    assert out.stderr == "to stderr"


def test_the_fast_exit_waits_for_a_running_thread():
    """With a non-daemon thread still at work the ordinary exit is taken, which waits for it."""
    out = _run_exit("t = threading.Thread(target=lambda: (time.sleep(0.5), print('thread done', flush=True)))\n"
                    "t.start()\nfast_exit(4)\n")
    assert out.returncode == 4
    assert out.stdout == "thread done\n"


def test_the_console_command_exits_through_fast_exit_with_the_commands_status():
    """``python -m brdfactor.cli.main`` (the console script's ``entry``): a usage error is
    status 2 with its one-line message, a user error 2, a good command 0 with its output."""
    run = lambda *a: subprocess.run([sys.executable, "-m", "brdfactor.cli.main", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=120)
    ok, bad, usage = run("info", "satin"), run("info", "no-such-source"), run("fit", "--no-such-option")
    assert ok.returncode == 0 and "satin" in ok.stdout
    assert bad.returncode == 2 and "error" in bad.stderr and "Traceback" not in bad.stderr
    assert usage.returncode == 2 and "Traceback" not in usage.stderr
