"""``brdfactor bench startup``: the wall time of commands as a shell runs them.

Each command runs in a fresh process (the ``brdfactor`` console script beside this
Python, else ``python -m brdfactor.cli.main``), ``--repeat`` times, best kept; next to
the floor any Python command pays (``python -c pass``) and the one every command that
touches an array pays (``python -c "import numpy"``), as ratios. The commands:
``brdfactor --help``, every ``brdfactor SUBCOMMAND --help`` and ``brdfactor eval
ggx:alpha=0.2 --in dirs.npz -o f.npz`` on ``--pairs`` pairs (made first with ``brdfactor
directions N --seed 1``). ``--compare SRC`` runs the same commands again with another
source tree first on ``PYTHONPATH`` (e.g. a copy of an earlier version's ``src``),
interleaved with ours run by run so that a noisy machine hurts both alike.
Targets (the start-up issue): ``--help`` ≤ 0.3 s, ``eval`` of 100,000 pairs ≤ 1.5 s.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..cli.main import COMMANDS

NAME = "startup"
HELP = "wall time of brdfactor --help, SUBCOMMAND --help and eval in fresh processes, vs python and numpy"
EXAMPLES = """\
examples:
  brdfactor bench startup -o benchmarks/startup.json
  brdfactor bench startup --repeat 9 --compare /tmp/brdfactor-0.2/src
"""
#: the start-up issue's targets, seconds of wall time
HELP_TARGET = 0.3
EVAL_TARGET = 1.5


def add_arguments(p):
    p.add_argument("--repeat", type=int, default=5, help="runs of each command, best kept (default 5)")
    p.add_argument("--pairs", type=int, default=100_000, help="direction pairs of the eval (default 100000)")
    p.add_argument("--compare", metavar="SRC", default=None,
                   help="also time the commands with the source tree SRC first on PYTHONPATH")
    p.add_argument("--label", default="compare", help="name of the --compare column (default compare)")


def _program() -> list:
    script = Path(sys.executable).with_name("brdfactor")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "brdfactor.cli.main"]


def _env(src: str | None) -> dict:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = os.pathsep.join([str(Path(src).resolve())] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def _wall(argv: list, env: dict) -> float:
    t = time.perf_counter()
    done = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed with status {done.returncode}: {done.stderr.strip()[-300:]}")
    return wall


def _commands(tmp: Path, pairs: int, subcommands: list) -> dict:
    """label -> (argv, target seconds or None): the baselines (Python itself), then ours."""
    py = [sys.executable]
    cmds = {"python -c pass": (py + ["-c", "pass"], None), 'python -c "import numpy"': (py + ["-c", "import numpy"], None),
            "brdfactor --help": (_program() + ["--help"], HELP_TARGET)}
    cmds.update({f"brdfactor {name} --help": (_program() + [name, "--help"], HELP_TARGET) for name in subcommands})
    cmds[f"brdfactor eval ggx:alpha=0.2 ({pairs:,} pairs)"] = (
        _program() + ["eval", "ggx:alpha=0.2", "--in", str(tmp / "dirs.npz"), "-o", str(tmp / "f.npz")], EVAL_TARGET)
    return cmds


def _time_all(cmds: dict, repeat: int, envs: dict) -> dict:
    """label -> column -> wall seconds of each run, the columns run in turn for each repetition."""
    runs = {label: {col: [] for col in envs} for label in cmds}
    for _ in range(max(1, repeat)):
        for label, (argv, _target) in cmds.items():
            for col, env in envs.items():
                runs[label][col].append(_wall(argv, env))
    return runs


def _print(rows: dict, cols: list, repeat: int) -> None:
    width = max(len(label) for label in rows) + 2
    head = "".join(f"{c + ' s':>12}" for c in cols)
    print(f"wall time in a fresh process, best of {repeat} ({', '.join(cols)})")
    print(f"{'command':<{width}}{head}{'x python':>10}{'x numpy':>9}{'target s':>10}  ok")
    for label, r in rows.items():
        cells = "".join(f"{r['best_s'][c]:>12.3f}" for c in cols)
        target = f"{r['target_s']:>10.2f}  {'yes' if r['pass'] else 'NO'}" if r["target_s"] else ""
        print(f"{label:<{width}}{cells}{r['ratio_python']:>10.2f}{r['ratio_numpy']:>9.2f}{target}")


def run(args) -> dict:
    envs = {"ours": _env(None)}
    if args.compare:
        envs[args.label] = _env(args.compare)
    with tempfile.TemporaryDirectory(prefix="brdfactor-bench-startup-") as tmp:
        tmp = Path(tmp)
        _wall(_program() + ["directions", str(args.pairs), "--seed", "1", "-o", str(tmp / "dirs.npz")], envs["ours"])
        cmds = _commands(tmp, args.pairs, sorted(COMMANDS))
        runs = _time_all(cmds, args.repeat, envs)
    best = {label: {col: min(v) for col, v in cols.items()} for label, cols in runs.items()}
    py, npy = best["python -c pass"]["ours"], best['python -c "import numpy"']["ours"]
    rows = {}
    for label, (argv, target) in cmds.items():
        ours = best[label]["ours"]
        rows[label] = {"argv": argv, "best_s": best[label],
                       "runs_s": runs[label], "ratio_python": ours / py, "ratio_numpy": ours / npy,
                       "target_s": target, "pass": None if target is None else bool(ours <= target)}
    _print(rows, list(envs), args.repeat)
    targets = [r["pass"] for r in rows.values() if r["pass"] is not None]
    print(f"targets met: {sum(targets)} of {len(targets)}")
    return {"program": _program(), "python": sys.version.split()[0], "cpus": os.cpu_count(), "repeat": args.repeat,
            "pairs": args.pairs, "compare": {"label": args.label, "src": args.compare} if args.compare else None,
            "results": rows,
            "targets": {"help_s": HELP_TARGET, "eval_s": EVAL_TARGET}, "all_pass": all(targets)}
