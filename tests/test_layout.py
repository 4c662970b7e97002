"""The house stays drawable: imports only go down, modules and functions stay readable."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rrcc"
MODULES = sorted(p for p in PACKAGE.rglob("*.py") if "_bundled" not in p.parts)


def _name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _rrcc_imports(tree: ast.AST, module: str) -> set[str]:
    """The rrcc modules a module's top level imports (``from rrcc import x`` counts x when
    x is a module)."""
    names = {_name(p) for p in MODULES}
    package = (
        module if any(_name(p) == module and p.name == "__init__.py" for p in MODULES) else module.rpartition(".")[0]
    )
    found = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("rrcc")}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                )
            if not base.startswith("rrcc"):
                continue
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in names else base)
    return {m for m in found if m in names and m != module}


def _graph() -> dict[str, set[str]]:
    return {_name(p): _rrcc_imports(ast.parse(p.read_text()), _name(p)) for p in MODULES}


def test_no_import_loop():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for dep in graph[node]:
            if dep.startswith(node + "."):  # a package's __init__ re-exporting its own modules
                continue
            if state.get(dep) == 1:
                pytest.fail("import loop: " + " -> ".join([*trail, node, dep]))
            if dep not in state:
                visit(dep, [*trail, node])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [])


# What each side of the house may import (besides the base modules and itself): the
# agent and the environment never see each other; the views see the environment;
# runs join them all; the command line sits on top.
SIDES = {
    "rrcc.agent": set(),
    "rrcc.env": set(),
    "rrcc.view": {"rrcc.env"},
    "rrcc.runs": {"rrcc.agent", "rrcc.env", "rrcc.view"},
    "rrcc.cli": {"rrcc.agent", "rrcc.env", "rrcc.view", "rrcc.runs"},
}
BASE = {"rrcc.config", "rrcc.schema", "rrcc.spaces", "rrcc.storage", "rrcc.resources", "rrcc.interrupts"}
BASE |= {"rrcc.versions"}  # what MuJoCo rrcc needs, and the line to say when it cannot load
BASE |= {"rrcc.inputs"}  # values handed in checked before a compiled kernel or MuJoCo sees them


def _side(module: str) -> str | None:
    return next((s for s in SIDES if module == s or module.startswith(s + ".")), None)


def test_each_side_imports_only_what_is_below_it():
    wrong = []
    for module, deps in _graph().items():
        side = _side(module)
        for dep in deps:
            dep_side = _side(dep)
            if side is None and module in BASE:
                if dep not in BASE:
                    wrong.append(f"base module {module} imports {dep}")
            elif side is not None and dep_side not in (side, *SIDES[side]) and dep not in BASE:
                wrong.append(f"{module} ({side}) imports {dep}")
    assert wrong == []
    assert {_side(m) for m in _graph()} - {None} == set(SIDES)  # every side is there
    assert {m for m in _graph() if _side(m) is None} <= BASE | {"rrcc", "rrcc.__main__"}


def test_no_rrcc_import_hides_inside_a_function():
    """Function-local imports of rrcc modules hide the dependency graph. The one exception:
    ``rrcc.Agent``, which the package resolves on first use so that ``import rrcc`` does not
    compile numba kernels."""
    hidden = []
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and (_name(path), node.name) != (
                "rrcc",
                "__getattr__",
            ):
                for inner in ast.walk(node):
                    if isinstance(inner, ast.ImportFrom) and (inner.module or "").startswith("rrcc"):
                        hidden.append(f"{_name(path)}.{node.name} imports {inner.module}")
    assert hidden == []


MAX_LINES = 60
"""Lines of a function, compiled or not: a long kernel is split into helpers numba inlines or calls."""
MAX_PARAMETERS = 12
"""Parameters of a function, compiled or not (self and cls aside): more go in a record
(a kernel takes typed records, as rrcc.agent.kernel's do)."""


def _functions(tree: ast.AST):
    return (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    args = node.args
    names = [a.arg for a in (*args.posonlyargs, *args.args, *args.kwonlyargs)]
    names += [a.arg for a in (args.vararg, args.kwarg) if a is not None]
    return names[1:] if names[:1] in (["self"], ["cls"]) else names


@pytest.mark.parametrize("path", MODULES, ids=_name)
def test_module_and_functions_stay_readable(path):
    source = path.read_text()
    assert len(source.splitlines()) <= 620, f"{_name(path)} has {len(source.splitlines())} lines"
    long = [
        f"{node.name}: {node.end_lineno - node.lineno + 1} lines"
        for node in _functions(ast.parse(source))
        if node.end_lineno - node.lineno + 1 > MAX_LINES
    ]
    assert long == []


@pytest.mark.parametrize("path", MODULES, ids=_name)
def test_functions_take_few_parameters(path):
    many = [
        f"{node.name}: {len(_parameters(node))} parameters"
        for node in _functions(ast.parse(path.read_text()))
        if len(_parameters(node)) > MAX_PARAMETERS
    ]
    assert many == []


def test_the_parameter_count_is_the_signatures():
    tree = ast.parse("def f(a, /, b, *c, d, **e): pass\nclass K:\n    def m(self, x): pass\n    def n(cls): pass")
    assert [_parameters(node) for node in _functions(tree)] == [["a", "b", "d", "c", "e"], ["x"], []]
