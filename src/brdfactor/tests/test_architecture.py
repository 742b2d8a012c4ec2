"""The code's structure keeps its promises (the architecture issue's "done when"):
short functions, few parameters, no import cycles, imports at module top except the
optional heavy extras. Measured from the source with :mod:`ast`, so a regression fails here."""
from __future__ import annotations

import ast
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]  # src/brdfactor
#: the longest a function may be (lines, docstring included)
MAX_FUNCTION_LINES = 100
#: the most parameters a public function may take (self/cls not counted; a config object is one)
MAX_PUBLIC_PARAMS = 10
#: optional heavy extras (and test-only tools): the only imports allowed inside functions,
#: so that `import brdfactor` and the CLI work without them
LAZY_OK = {"wgpu", "trimesh", "matplotlib", "h5py", "dask", "distributed", "flip_evaluator", "glfw",
           "rendercanvas", "mitsuba", "drjit", "pytest", "PIL", "imageio", "OpenEXR"}
#: required dependencies that are slow to import and used by few runs, also imported where
#: used (the start-up issue: each is paid by every command otherwise). tqdm: ``import
#: tqdm.auto`` takes 0.1-0.2 s (importlib.metadata, asyncio) and only a long step draws a bar
LAZY_SLOW = {"tqdm", "scipy.spatial"}  # scipy.spatial: 0.15 s, only to interpolate scattered data


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent)
        if "tests" in rel.parts:
            continue
        parts = list(rel.with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path, ast.parse(path.read_text("utf-8"))


MODULES = list(_modules())


def _functions(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


KNOWN = {m for m, _, _ in MODULES}


def _imports(module, path, tree, *, inner: bool):
    """(target, lineno) of the imports of *module*: inside functions only, or all of them.
    ``from PKG import name`` depends on the module ``PKG.name`` when there is one, else on PKG."""
    nodes = [n for f in _functions(tree) for n in ast.walk(f)] if inner else list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, path.name == "__init__.py", node)
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in KNOWN]
            yield from ((s, node.lineno) for s in subs)
            if len(subs) < len(node.names):
                yield target, node.lineno


def test_no_function_is_longer_than_the_limit():
    long = [f"{path.relative_to(ROOT.parent)}:{fn.lineno} {fn.name} ({fn.end_lineno - fn.lineno + 1} lines)"
            for _, path, tree in MODULES for fn in _functions(tree)
            if fn.end_lineno - fn.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, "functions longer than %d lines:\n" % MAX_FUNCTION_LINES + "\n".join(long)


def test_no_public_function_takes_too_many_parameters():
    many = []
    for _, path, tree in MODULES:
        for fn in _functions(tree):
            if fn.name.startswith("_"):
                continue
            a = fn.args
            names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
            n = len(names) - (1 if names and names[0] in ("self", "cls") else 0)
            if n > MAX_PUBLIC_PARAMS:
                many.append(f"{path.relative_to(ROOT.parent)}:{fn.lineno} {fn.name} ({n} parameters)")
    assert not many, "\n".join(many)


def test_imports_inside_functions_are_only_the_optional_extras():
    inner = []
    for module, path, tree in MODULES:
        for target, line in _imports(module, path, tree, inner=True):
            if target.split(".")[0] not in LAZY_OK and not any(target == m or target.startswith(m + ".")
                                                                for m in LAZY_SLOW):
                inner.append(f"{path.relative_to(ROOT.parent)}:{line} {target}")
    inner = sorted(set(inner))
    assert not inner, f"{len(inner)} imports inside functions:\n" + "\n".join(inner)


def _graph():
    graph = defaultdict(set)
    for module, path, tree in MODULES:
        for target, _ in _imports(module, path, tree, inner=False):
            if target in KNOWN and target != module:
                graph[module].add(target)
    return KNOWN, graph


def test_no_import_cycle_between_modules():
    """Every import counts, at module level or inside a function; a package's __init__
    importing its own submodules is not a cycle with them unless they import it back."""
    known, graph = _graph()
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(known):
        if v not in index:
            visit(v)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("statement", ["import brdfactor", "from brdfactor.cli.main import build_parser; build_parser()",
                                       "import brdfactor; brdfactor.fit"])
def test_core_imports_need_no_optional_extra(statement):
    """`import brdfactor` and building the whole command line load no heavy extra."""
    code = (f"import sys; {statement}; heavy = sorted(m for m in {sorted(LAZY_OK - {'PIL', 'pytest'})!r} "
            "if m in sys.modules); print(heavy); sys.exit(1 if heavy else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_command_imports_only_what_it_needs():
    """`brdfactor eval` builds its own subparser only, and `import brdfactor` leaves the
    fit (scipy's solvers) to first use (PEP 562 attributes of the package root), so a
    command starts in a fraction of a second."""
    code = ("import sys; from brdfactor.cli.main import build_parser; build_parser('eval'); "
            "bad = [m for m in ('brdfactor.factor.fit', 'brdfactor.render.renderer', 'brdfactor.evaluation') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
